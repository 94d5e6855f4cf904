"""Training runs, kept tiny: resume after a crash, the config file, and the 2-process DDP path.

The text-token caches (train and val) are written up front with random embeddings for exactly
the dataset's texts, so these tests never load MiniLM (that path is covered where a real prompt
is encoded).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

import bb_usd  # noqa: F401
from bb_usd.dataset.build import build_dataset, load_split
from bb_usd.errors import InputError
from bb_usd.model import data as data_module
from bb_usd.model import resume_state
from bb_usd.model.checkpoint import load_checkpoint
from bb_usd.model.resume_state import load_resume_state
from bb_usd.model.text import TEXT_DIM, token_cache_key
from bb_usd.model.train import train
from bb_usd.model.train_config import load_config, resumable_fields

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

BB_USD = Path(sys.executable).parent / "bb-usd"


@pytest.fixture(scope="module")
def blocks(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("blocks") / "data"
    build_dataset(folder, buildings=20, seed=5, progress=False)
    return folder


def _write_token_cache(blocks: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    g = torch.Generator().manual_seed(0)
    for split, name in (("train", "text_tokens.pt"), ("val", "val_text_tokens.pt")):
        texts = sorted({t for r in load_split(blocks, split) for t in r.texts})
        tokens = [torch.randn(6, TEXT_DIM, generator=g).half() for _ in texts]
        torch.save({"key": token_cache_key(texts), "tokens": tokens}, out / name)


def _config(tmp_path: Path, blocks: Path, family: str = "transformer", **extra) -> Path:
    tmp_path.mkdir(parents=True, exist_ok=True)
    network = {"transformer": "{ width = 32, depth = 1, heads = 4, attributes = true }"}[family]
    values = {
        "data": json.dumps(str(blocks)),
        "out": json.dumps(str(tmp_path / "run")),
        "family": json.dumps(family),
        "network": network,
        "steps": 12,
        "batch": 4,
        "n_slots": 64,
        "log_every": 2,
        "checkpoint_every": 4,
        "precision": '"fp32"',
        "threads": 1,
    }
    values.update({k: json.dumps(v) for k, v in extra.items()})
    lines = [f"{k} = {v}" for k, v in values.items()]
    path = tmp_path / "config.toml"
    path.write_text("\n".join(lines) + "\n")
    _write_token_cache(blocks, tmp_path / "run")
    return path


def test_training_resumes_after_a_crash(tmp_path, blocks, monkeypatch):
    config = load_config(_config(tmp_path, blocks))
    real_next = data_module.LayoutBatches.next
    calls = {"n": 0}

    def crashing_next(self, batch_size):
        calls["n"] += 1
        if calls["n"] == 7:
            raise RuntimeError("simulated crash")
        return real_next(self, batch_size)

    monkeypatch.setattr(data_module.LayoutBatches, "next", crashing_next)
    with pytest.raises(RuntimeError, match="simulated crash"):
        train(config, progress=False)
    state = load_resume_state(config.out, "cpu")
    assert state["step"] == 4  # the last checkpoint before the crash
    monkeypatch.setattr(data_module.LayoutBatches, "next", real_next)
    final = train(config, progress=False)
    model = load_checkpoint(final)
    assert model.step == 12 and model.meta["steps"] == 12
    logged = [json.loads(line)["step"] for line in (config.out / "train.jsonl").read_text().splitlines()]
    assert logged[-1] == 12 and 6 in logged


def test_the_resume_state_is_written_in_parts_that_each_fit_under_the_tracked_file_limit(tmp_path, blocks, monkeypatch):
    monkeypatch.setattr(resume_state, "STATE_PART_BYTES", 64 * 1024)
    config = load_config(_config(tmp_path, blocks, steps=8))
    train(config, progress=False)
    manifest = json.loads((config.out / "last.json").read_text())
    parts = sorted(config.out.glob("last-*.part*"))
    assert manifest["step"] == 8 and len(manifest["parts"]) > 1
    assert [p.name for p in parts] == sorted(manifest["parts"])  # the step-4 state's parts are gone
    assert all(p.stat().st_size <= 64 * 1024 for p in parts)
    assert load_resume_state(config.out, "cpu")["step"] == 8


def test_a_damaged_resume_state_is_one_error_naming_its_file(tmp_path, blocks):
    config = load_config(_config(tmp_path, blocks, steps=4))
    train(config, progress=False)
    manifest = json.loads((config.out / "last.json").read_text())
    part = config.out / manifest["parts"][0]
    part.write_bytes(part.read_bytes()[:-10])
    with pytest.raises(InputError, match="last.json: its parts do not match its sha256"):
        load_resume_state(config.out, "cpu")
    part.unlink()
    with pytest.raises(InputError, match=f"{part.name}: part of the resume state is missing"):
        train(config, progress=False)


def _losses(folder: Path) -> list[dict]:
    lines = [json.loads(line) for line in (folder / "train.jsonl").read_text().splitlines()]
    return [e for e in lines if "total" in e]


def test_a_resumed_run_continues_its_loss_curve(tmp_path, blocks, monkeypatch):
    """Killed after its step-4 checkpoint and resumed, a run logs the same losses, val losses
    and sampled val structure as the same run left alone."""
    extra = {"val_every": 4, "structure_every": 8, "log_every": 2, "attach_weight": 0.01, "prediction": "v"}
    straight = load_config(_config(tmp_path / "a", blocks, **extra))
    train(straight, progress=False)
    resumed = load_config(_config(tmp_path / "b", blocks, **extra))
    real_next, calls = data_module.LayoutBatches.next, {"n": 0}

    def killed_at_step_6(self, batch_size):
        calls["n"] += 1
        if calls["n"] == 7:
            raise KeyboardInterrupt
        return real_next(self, batch_size)

    monkeypatch.setattr(data_module.LayoutBatches, "next", killed_at_step_6)
    with pytest.raises(KeyboardInterrupt):
        train(resumed, progress=False)
    monkeypatch.setattr(data_module.LayoutBatches, "next", real_next)
    train(resumed, progress=False)
    a, b = _losses(straight.out), _losses(resumed.out)
    assert [e["step"] for e in a] == list(range(2, 13, 2))
    # Step 6 was logged before the kill and again after the resume: the later line is the curve.
    b = sorted({e["step"]: e for e in b}.values(), key=lambda e: e["step"])
    assert [e["step"] for e in b] == list(range(2, 13, 2))
    for x, y in zip(a, b):
        for key in ("box", "class", "iou", "attach", "total"):
            assert x[key] == pytest.approx(y[key], rel=1e-4, abs=1e-6), (x["step"], key)
    assert "val_total" in a[1] and a[1]["val_total"] == pytest.approx(b[1]["val_total"], rel=1e-4)

    def structure(folder):
        return [
            json.loads(line) for line in (folder / "train.jsonl").read_text().splitlines() if "val_structure" in line
        ]

    assert [e["step"] for e in structure(straight.out)] == [0, 8]
    assert [e["step"] for e in structure(resumed.out)] == [0, 4, 8]  # and once at each sitting's start
    assert structure(straight.out)[1] == structure(resumed.out)[2]


def test_precision_is_measured_unless_the_config_forces_it(tmp_path, blocks, capsys):
    config = load_config(_config(tmp_path, blocks, steps=2, precision="auto"))
    final = train(config, progress=False)
    meta = load_checkpoint(final).meta
    assert meta["precision"] in ("fp32", "bf16")
    assert "measured" in meta["precision_reason"]
    assert f"train: precision {'fp32' if meta['precision'] == 'fp32' else 'bf16 autocast'}" in capsys.readouterr().out
    forced = load_config(_config(tmp_path / "forced", blocks, steps=2, precision="bf16"))
    assert load_checkpoint(train(forced, progress=False)).meta["precision"] == "bf16"


def test_a_run_folder_with_another_config_is_refused(tmp_path, blocks):
    config = load_config(_config(tmp_path, blocks))
    train(config, progress=False)
    changed = config.model_copy(update={"lr": 1e-2})
    with pytest.raises(InputError, match="a run with another config is in this folder"):
        train(changed, progress=False)


def test_a_moved_run_folder_still_resumes(tmp_path, blocks):
    config = load_config(_config(tmp_path, blocks, steps=4))
    train(config, progress=False)
    moved = tmp_path / "moved"
    config.out.rename(moved)
    final = train(config.model_copy(update={"out": moved, "steps": 6}), progress=False)
    assert load_checkpoint(final).step == 6


def test_an_oriented_run_trains_loads_and_samples_axis_aligned_layouts(tmp_path, blocks):
    from bb_usd.model.sample import SamplerSettings, sample_layouts

    config = load_config(
        _config(
            tmp_path, blocks, steps=4, oriented=True, prediction="v", attach_weight=0.05, val_every=2, structure_every=4
        )
    )
    model = load_checkpoint(train(config, progress=False))
    assert model.diffusion.oriented and model.network.oriented
    (layouts,) = sample_layouts(model, ["a small house"], settings=SamplerSettings(steps=3))
    assert all(len(box.size) == 3 for box in layouts[0].boxes)


def test_a_run_saved_before_a_config_field_existed_still_resumes(tmp_path, blocks):
    config = load_config(_config(tmp_path, blocks, steps=4))
    train(config, progress=False)
    state = load_resume_state(config.out, "cpu")
    assert resumable_fields({k: v for k, v in state["config"].items() if k != "oriented"}) == resumable_fields(
        config.model_dump(mode="json")
    )


@pytest.mark.parametrize(
    "text, message",
    [
        ("steps = 0\n", "steps: Input should be greater than or equal to 1"),
        (
            "family = 'diffuscene'\noriented = true\n",
            "oriented: Value error, only the transformer family samples oriented",
        ),
        ("family = 'gan'\n", "family: Input should be"),
        ("data = [\n", "malformed TOML"),
    ],
)
def test_bad_configs_are_one_line_errors(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text('data = "x"\nout = "y"\n' + text if "data" not in text else text)
    with pytest.raises(InputError, match=message):
        load_config(path)


def test_two_process_ddp_run_on_cpu(tmp_path, blocks):
    config = _config(tmp_path, blocks, steps=4)
    env = {k: v for k, v in os.environ.items() if k not in ("WORLD_SIZE", "RANK", "LOCAL_RANK")}
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--standalone",
            "--nproc-per-node",
            "2",
            str(BB_USD),
            "train",
            "--config",
            str(config),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=240,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    model = load_checkpoint(tmp_path / "run" / "model.pt")
    assert model.meta["world_size"] == 2 and model.step == 4


CONFIGS = sorted((Path(__file__).resolve().parents[2] / "model" / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_shipped_config_loads_and_builds_its_network(path):
    from bb_usd.model.checkpoint import build_network
    from bb_usd.model.train_config import model_kwargs

    config = load_config(path)
    network = build_network(config.family, model_kwargs(config))
    assert sum(p.numel() for p in network.parameters()) > 1e6
    # One budget for every compared model; the four PadReal x spatial-encoding rows share a
    # smaller one of their own.
    if path.stem.startswith("ablation_"):
        assert (config.steps, config.batch) == (2000, 64)
    else:
        shipped = load_config(path.with_name("transformer.toml"))
        assert (config.steps, config.batch, config.data) == (shipped.steps, shipped.batch, shipped.data)


def test_a_self_conditioning_run_trains_resumes_and_samples(tmp_path, blocks):
    from bb_usd.model.sample import SamplerSettings, sample_layouts

    path = _config(tmp_path, blocks, steps=4, prediction="v", val_every=2, structure_every=4)
    path.write_text(path.read_text().replace("attributes = true }", "attributes = true, self_condition = true }"))
    config = load_config(path)
    train(config, progress=False)
    model = load_checkpoint(train(config.model_copy(update={"steps": 6}), progress=False))
    assert model.step == 6 and model.network.takes_self_condition
    (layouts,) = sample_layouts(model, ["a small house"], settings=SamplerSettings(steps=3))
    assert layouts[0].boxes
