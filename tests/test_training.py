"""Training runs, kept tiny: resume after a crash, the config file, and the 2-process DDP path.

The text-token cache is written up front with random embeddings for exactly the dataset's
texts, so these tests never load MiniLM (that path is covered where a real prompt is encoded).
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
from bb_usd.model.checkpoint import load_checkpoint
from bb_usd.model.text import TEXT_DIM, token_cache_key
from bb_usd.model.train import load_config, train

BB_USD = Path(sys.executable).parent / "bb-usd"


@pytest.fixture(scope="module")
def blocks(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("blocks") / "data"
    build_dataset(folder, buildings=20, seed=5, progress=False)
    return folder


def _write_token_cache(blocks: Path, out: Path) -> None:
    texts = sorted({t for r in load_split(blocks, "train") for t in r.texts})
    g = torch.Generator().manual_seed(0)
    tokens = [torch.randn(6, TEXT_DIM, generator=g).half() for _ in texts]
    out.mkdir(parents=True, exist_ok=True)
    torch.save({"key": token_cache_key(texts), "tokens": tokens}, out / "text_tokens.pt")


def _config(tmp_path: Path, blocks: Path, family: str = "transformer", **extra) -> Path:
    network = {"transformer": "{ width = 32, depth = 1, heads = 4 }"}[family]
    values = {"data": json.dumps(str(blocks)), "out": json.dumps(str(tmp_path / "run")),
              "family": json.dumps(family), "network": network, "steps": 12, "batch": 4, "n_slots": 64,
              "log_every": 2, "checkpoint_every": 4, "bf16": "false", "threads": 1}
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
    state = torch.load(config.out / "last.pt", weights_only=False)
    assert state["step"] == 4                       # the last checkpoint before the crash
    monkeypatch.setattr(data_module.LayoutBatches, "next", real_next)
    final = train(config, progress=False)
    model = load_checkpoint(final)
    assert model.step == 12 and model.meta["steps"] == 12
    logged = [json.loads(line)["step"] for line in (config.out / "train.jsonl").read_text().splitlines()]
    assert logged[-1] == 12 and 6 in logged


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


@pytest.mark.parametrize("text, message", [
    ("steps = 0\n", "steps: Input should be greater than or equal to 1"),
    ("family = 'gan'\n", "family: Input should be"),
    ("data = [\n", "malformed TOML"),
])
def test_bad_configs_are_one_line_errors(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text('data = "x"\nout = "y"\n' + text if "data" not in text else text)
    with pytest.raises(InputError, match=message):
        load_config(path)


def test_two_process_ddp_run_on_cpu(tmp_path, blocks):
    config = _config(tmp_path, blocks, steps=4)
    env = {k: v for k, v in os.environ.items() if k not in ("WORLD_SIZE", "RANK", "LOCAL_RANK")}
    result = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc-per-node", "2",
         str(BB_USD), "train", "--config", str(config)],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=240)
    assert result.returncode == 0, result.stderr[-2000:]
    model = load_checkpoint(tmp_path / "run" / "model.pt")
    assert model.meta["world_size"] == 2 and model.step == 4


CONFIGS = sorted((Path(__file__).resolve().parent.parent / "model" / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_shipped_config_loads_and_builds_its_network(path):
    from bb_usd.model.checkpoint import build_network
    from bb_usd.model.train import model_kwargs

    config = load_config(path)
    network = build_network(config.family, model_kwargs(config))
    assert sum(p.numel() for p in network.parameters()) > 1e6
    shipped = load_config(path.with_name("transformer.toml"))
    assert (config.steps, config.batch) == (shipped.steps, shipped.batch)  # one budget for every compared model
