"""`bb-usd eval` end to end on a tiny dataset and a tiny untrained model: which split is the
reference, which is the floor, what the protocol records, and the speed section."""

import json
import shutil
from pathlib import Path

import pytest

import bb_usd  # noqa: F401
from bb_usd.dataset.build import build_dataset
from bb_usd.errors import InputError
from bb_usd.model.checkpoint import save_checkpoint
from bb_usd.model.evaluate import EvalSettings, run_eval
from bb_usd.model.transformer import LayoutDenoiser

from model_helpers import randomised


@pytest.fixture(scope="module")
def blocks(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("blocks") / "data"
    build_dataset(folder, buildings=30, seed=3, progress=False)
    return folder


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    """A 20-step schedule keeps the full-chain DDPM timing quick; the label follows the schedule."""
    kwargs = {"width": 32, "depth": 1, "heads": 4}
    return save_checkpoint(
        tmp_path_factory.mktemp("ckpt") / "tiny.pt",
        family="transformer",
        network=randomised(LayoutDenoiser(**kwargs)),
        model_kwargs=kwargs,
        diffusion_kwargs={"steps": 20},
        step=0,
        meta={"n_slots": 64, "padding": "real"},
    )


def test_val_split_tuning_never_reads_the_test_split(tmp_path, blocks, checkpoint):
    # The test split is made unreadable: reading it at all, for any purpose, fails the run.
    data = tmp_path / "data"
    shutil.copytree(blocks, data)
    (data / "test.jsonl").unlink()
    (data / "test.jsonl").mkdir()
    report = run_eval(
        EvalSettings(
            data=data,
            checkpoints={"tiny": checkpoint},
            out=tmp_path / "report",
            quick=True,
            steps=2,
            split="val",
            speed=False,
            seeds=(0,),
            paraphrased=False,
        )
    )
    protocol = report["protocol"]
    assert protocol["reference"].startswith("Blocks val split")
    assert protocol["floor"] == "train split, same count"
    assert protocol["checkpoints"]["tiny"]["sha256"]
    written = json.loads((tmp_path / "report" / "eval.json").read_text())
    assert set(written["speed"]["tiny"]) == {"eval_set_seconds"}
    assert "train split (floor)" in (tmp_path / "report" / "eval.md").read_text()


def test_test_split_report_times_both_samplers(tmp_path, blocks, checkpoint):
    report = run_eval(
        EvalSettings(
            data=blocks,
            checkpoints={"tiny": checkpoint},
            out=tmp_path,
            quick=True,
            steps=2,
            split="test",
            ddpm_set=True,
            seeds=(0,),
            paraphrased=False,
        )
    )
    assert {"tiny", "tiny (ddpm-20)"} <= set(report["sets"])
    assert report["protocol"]["reference"].startswith("Blocks test split")
    assert report["protocol"]["floor"] == "val split, same count"
    timings = report["speed"]["tiny"]
    assert timings["ddim_2_layouts_per_s"] > 0 and timings["ddpm_20_layouts_per_s"] > 0
    markdown = (tmp_path / "eval.md").read_text()
    assert "**Speed**" in markdown and "| tiny |" in markdown


def test_an_unknown_split_is_refused(tmp_path, blocks, checkpoint):
    with pytest.raises(InputError, match="--split: must be test or val"):
        run_eval(EvalSettings(data=blocks, checkpoints={"tiny": checkpoint}, out=tmp_path, split="train"))


def test_every_seed_is_a_row_and_the_summary_gives_mean_spread_and_excess_over_the_floor(tmp_path, blocks, checkpoint):
    report = run_eval(
        EvalSettings(
            data=blocks,
            checkpoints={"tiny": checkpoint},
            out=tmp_path,
            quick=True,
            steps=2,
            speed=False,
            seeds=(0, 1, 2),
            paraphrased=False,
        )
    )
    rows = [f"tiny · seed {s}" for s in (0, 1, 2)]
    assert set(rows) <= set(report["sets"])
    summary = report["seed_summary"]["models"]["tiny"]
    fds = [report["sets"][r]["layout_fd"] for r in rows]
    floor = report["sets"]["val split (floor)"]["layout_fd"]
    assert summary["layout FD"]["mean"] == pytest.approx(sum(fds) / 3)
    assert summary["layout FD"]["std"] > 0  # three seeds really differ
    assert summary["layout FD excess"]["mean"] == pytest.approx(sum(fds) / 3 - floor)
    assert "**Across sampling seeds**" in (tmp_path / "eval.md").read_text()


def test_the_paraphrased_set_is_scored_on_its_hand_labels(tmp_path, blocks, checkpoint):
    from bb_usd.model.evaluate import paraphrased_prompts

    pairs = paraphrased_prompts()
    assert len(pairs) >= 50
    stating_storeys = sum(1 for _, stated in pairs if stated.storeys is not None)
    report = run_eval(
        EvalSettings(
            data=blocks, checkpoints={"tiny": checkpoint}, out=tmp_path, quick=True, steps=2, speed=False, seeds=(0,)
        )
    )
    scored = report["paraphrased"]["models"]["tiny"]
    assert scored["storeys"]["prompts"] == stating_storeys
    assert 0 <= scored["storeys"]["mean"] <= 1
    assert "**Paraphrased prompts**" in (tmp_path / "eval.md").read_text()
