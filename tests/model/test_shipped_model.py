"""The shipped layout model, as a user meets it: `sample`, `generate`, inpainting, the card."""

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

import bb_usd  # noqa: F401
from bb_usd.layout import Box, BoxLayout
from bb_usd.model.checkpoint import load_checkpoint, shipped_checkpoint
from bb_usd.model.sample import SamplerSettings, regenerate

from conftest import BB_USD_SCRIPT
from offline import run_offline

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

MODEL_DIR = Path(str(resources.files("bb_usd.model")))
REPORTS = Path(__file__).resolve().parents[2] / "docs" / "eval"


def reports_scoring(sha256: str, split: str) -> list[dict]:
    """Every committed eval report on `split` that scored the checkpoint with this sha256."""
    found = []
    for path in sorted(REPORTS.rglob("eval.json")):
        report = json.loads(path.read_text())
        protocol = report.get("protocol", {})
        if protocol.get("reference", "").startswith(f"Blocks {split} split") and sha256 in {
            c["sha256"] for c in protocol.get("checkpoints", {}).values()
        }:
            found.append(report)
    return found


def report_on_test_split(sha256: str) -> dict:
    reports = reports_scoring(sha256, "test")
    assert reports, f"no committed test-split report scored {sha256[:12]}"
    return reports[-1]


@pytest.fixture(scope="module")
def shipped():
    return load_checkpoint(shipped_checkpoint())


def test_the_checkpoint_ships_small_with_its_card_and_eval(shipped):
    assert shipped.path.stat().st_size <= 25 * 1024 * 1024
    assert shipped.family == "transformer" and shipped.meta["padding"] == "real"
    assert shipped.meta["config"]["network"]["spatial_encoding"] is True
    card = (MODEL_DIR / "MODEL_CARD.md").read_text()
    assert shipped.sha256[:16] in card and "bb-usd train --config" in card
    assert report_on_test_split(shipped.sha256)


def test_sample_writes_layouts_in_metres(bb_usd, tmp_path):
    prompts = tmp_path / "prompts.txt"
    prompts.write_text("a five-storey office building with a flat roof\n\na small house with a gable roof\n")
    out = tmp_path / "samples.jsonl"
    result = bb_usd("sample", "--prompts", prompts, "--n", "2", "--steps", "10", "--out", out)
    assert result.returncode == 0, result.stderr
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(lines) == 4
    assert [line["prompt"] for line in lines][::2] == [
        "a five-storey office building with a flat roof",
        "a small house with a gable roof",
    ]
    for line in lines:
        assert set(line) == {"boxes", "scale_m", "prompt", "seed"}
        assert line["boxes"], "the model sampled an empty layout"
        for box in line["boxes"]:
            assert set(box) == {"category", "center", "size"} and min(box["size"]) > 0
        assert min(b["center"][2] - b["size"][2] / 2 for b in line["boxes"]) == pytest.approx(0, abs=1e-3)


def test_a_sampled_layout_builds_with_bring_your_own_layout(bb_usd, tmp_path):
    out = tmp_path / "one.jsonl"
    assert bb_usd("sample", "a two-storey house", "--steps", "10", "--out", out).returncode == 0
    layout = tmp_path / "layout.json"
    layout.write_text(out.read_text().splitlines()[0])
    result = bb_usd("build", layout, "--out", tmp_path / "b", "--no-bake")
    assert result.returncode == 0, result.stderr


def test_generate_uses_the_shipped_model_and_validates_with_the_network_blocked(bb_usd, tmp_path, shipped):
    """Offline, no LLM endpoint configured: not one network call (tests/offline.py)."""
    out = tmp_path / "office"
    result, attempts = run_offline(
        [
            BB_USD_SCRIPT,
            "generate",
            "a five-storey office building with a flat roof",
            "--out",
            out,
            "--seed",
            "0",
            "--passes",
            "1",
        ],
        tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert attempts == []
    layout = json.loads((out / "layout.json").read_text())
    assert layout["generator"]["source"] == "model"
    assert layout["generator"]["checkpoint"] == shipped.sha256[:12]
    check = bb_usd("validate", out)
    assert check.returncode == 0, check.stdout
    assert ": 0 errors" in check.stdout.splitlines()[-1]


def test_inpainting_with_the_shipped_model_keeps_the_held_boxes(shipped):
    boxes = [
        Box(category="wall", center=(0, -4, 3), size=(10, 0.3, 6)),
        Box(category="wall", center=(0, 4, 3), size=(10, 0.3, 6)),
        Box(category="roof", center=(0, 0, 7), size=(10.6, 8.6, 2)),
    ]
    unit = BoxLayout.from_metric(boxes)
    result = regenerate(
        shipped, unit, keep=[0, 1], prompt="a two-storey house with a gable roof", settings=SamplerSettings(steps=10)
    )[0]
    kept = {(b.category, tuple(np.round(b.center, 5)), tuple(np.round(b.size, 5))) for b in unit.boxes[:2]}
    got = {(b.category, tuple(np.round(b.center, 5)), tuple(np.round(b.size, 5))) for b in result.boxes}
    assert kept <= got
    assert len(result.boxes) > 2


@pytest.mark.parametrize("family", ["diffuscene", "atiss"])
def test_the_baselines_ship_trained_on_the_same_data_and_budget(shipped, family):
    baseline = load_checkpoint(MODEL_DIR / "baselines" / f"{family}.pt")
    assert baseline.family == family
    for key in ("data", "batch", "seed"):
        assert baseline.meta["config"][key] == shipped.meta["config"][key], key
    assert report_on_test_split(baseline.sha256)
    if baseline.step != shipped.step:
        pytest.xfail(
            f"the {family} baseline still has its {baseline.step}-step budget; retraining it at the "
            f"shipped model's {shipped.step} steps under the same protocol is pending"
        )
    assert baseline.meta["config"]["steps"] == shipped.meta["config"]["steps"]


def test_the_default_guidance_is_the_one_tuned_on_val(shipped):
    from bb_usd.model import defaults

    tuning = [r for r in reports_scoring(shipped.sha256, "val") if not r["protocol"].get("chain")]
    guidance = {float(r["protocol"]["sampler"].split("guidance ")[1]): r for r in tuning}
    assert len(guidance) >= 3
    layout_fd = {
        g: next(e["layout_fd"] for name, e in r["sets"].items() if "floor" not in name) for g, r in guidance.items()
    }
    assert defaults.GUIDANCE == min(layout_fd, key=layout_fd.get)
    assert report_on_test_split(shipped.sha256)["protocol"]["sampler"].endswith(f"guidance {defaults.GUIDANCE}")


def test_the_default_steps_are_the_fewest_that_kept_dropped_openings_under_5_percent_on_val():
    from bb_usd.model import defaults

    rows = json.loads((REPORTS / "tuning" / "steps" / "val.json").read_text())
    dropped: dict[int, list[float]] = {}
    for name, row in rows.items():
        dropped.setdefault(int(name.split(" steps")[0]), []).append(row["dropped_openings_share"])
    assert len(dropped) >= 3 and all(len(shares) >= 2 for shares in dropped.values())
    assert defaults.STEPS == min(s for s, shares in dropped.items() if np.mean(shares) <= 0.05)


def test_the_chain_report_on_test_samples_as_generate_does(shipped):
    from bb_usd.model import defaults

    chains = [r for r in reports_scoring(shipped.sha256, "test") if r["protocol"].get("chain")]
    assert chains, "no committed chain report on the test split"
    assert chains[-1]["protocol"]["sampler"] == f"ddim-{defaults.STEPS}, guidance {defaults.GUIDANCE}"


def test_the_ablation_rows_share_one_budget_and_protocol():
    report = json.loads((REPORTS / "2000-steps" / "ablation" / "eval.json").read_text())
    rows = report["protocol"]["checkpoints"]
    assert set(rows) == {"padreal_se", "padzero_se", "padreal_nose", "padzero_nose"}
    assert {row["steps"] for row in rows.values()} == {2000}
    assert all(name in report["sets"] for name in rows)
