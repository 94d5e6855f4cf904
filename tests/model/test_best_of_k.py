"""Best of K through the command line, as a user meets it: the verdict lands in layout.json and
the stage, every dropped box is named on stderr, and the stage holds no floating opening."""

import json

import pytest
from pxr import Sdf

from bb_usd.attachment import settle
from bb_usd.layout import Box

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

PROMPT = "a narrow four-storey canal house with a steep gable roof"


@pytest.fixture(scope="module")
def canal_house(bb_usd, tmp_path_factory):
    out = tmp_path_factory.mktemp("best_of_k") / "canal"
    result = bb_usd("generate", PROMPT, "--out", out, "--seed", "1", "--candidates", "3", "--passes", "1", "--no-bake")
    assert result.returncode == 0, result.stderr
    return out, result


def test_the_verdict_is_recorded_in_the_layout_and_the_stage(canal_house):
    out, _ = canal_house
    verdict = json.loads((out / "layout.json").read_text())["verdict"]
    assert verdict["candidates"] == 3
    assert verdict["penalty"] == min(verdict["penalties"]) == verdict["penalties"][verdict["chosen"]]
    assert verdict["penalty"] == pytest.approx(sum(verdict["parts"].values()), abs=1e-5)
    assert {"dropped_openings", "open_wall_ends", "unsupported", "roof_gap", "storeys", "roof"} <= set(verdict["parts"])
    recorded = Sdf.Layer.FindOrOpen(str(out / "layout.usda")).customLayerData["bb:verdict"]
    assert recorded["chosen"] == verdict["chosen"]
    assert dict(recorded["parts"]) == pytest.approx(verdict["parts"])


def test_every_dropped_box_is_named_on_stderr(canal_house):
    out, result = canal_house
    dropped = json.loads((out / "layout.json").read_text())["dropped"]
    lines = [line for line in result.stderr.splitlines() if line.startswith("dropped ")]
    assert lines == [f"dropped {d['id']}: {d['reason']}" for d in dropped]
    kept = {c["id"] for c in json.loads((out / "layout.json").read_text())["components"]}
    assert not kept & {d["id"] for d in dropped}
    added = json.loads((out / "layout.json").read_text())["added"]
    assert [line for line in result.stderr.splitlines() if line.startswith("added ")] == [
        f"added {a['id']}: {a['reason']}" for a in added
    ]
    assert {a["id"] for a in added} <= kept


def test_the_built_stage_has_no_floating_opening(canal_house, bb_usd):
    out, _ = canal_house
    components = json.loads((out / "layout.json").read_text())["components"]
    assert not [c["id"] for c in components if c["floating"] and c["category"] in ("door", "window")]
    check = bb_usd("validate", out)
    assert check.returncode == 0, check.stdout
    assert ": 0 errors" in check.stdout.splitlines()[-1]
    # Built with --no-bake, so unbaked style variants are warned about; nothing else may be.
    others = [line for line in check.stdout.splitlines()[:-1] if "bb:payloadResolves" not in line]
    assert others == []


def test_sample_with_candidates_writes_settled_layouts(bb_usd, tmp_path):
    out = tmp_path / "samples.jsonl"
    result = bb_usd(
        "sample", "a two-storey villa with a hip roof", "--n", "2", "--candidates", "2", "--out", out, "--steps", "10"
    )
    assert result.returncode == 0, result.stderr
    for line in out.read_text().splitlines():
        boxes = [Box(**b) for b in json.loads(line)["boxes"]]
        again = settle(boxes)
        assert again.dropped == [] and len(again.boxes) == len(boxes)


@pytest.mark.parametrize("command", [["generate", "a house"], ["sample", "a house"]])
def test_fewer_than_one_candidate_is_refused(command, bb_usd, tmp_path):
    out = tmp_path / "out"
    result = bb_usd(*command, "--out", out, "--candidates", "0")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [result.stderr.strip()]
    assert "--candidates: must be" in result.stderr
    assert not out.exists()


def test_a_pass_count_other_than_one_or_two_is_refused(bb_usd, tmp_path):
    out = tmp_path / "out"
    result = bb_usd("generate", "a house", "--out", out, "--passes", "3")
    assert result.returncode == 2
    assert result.stderr.strip() == "bb-usd: error: --passes: must be 1 or 2, got 3"
    assert not out.exists()
