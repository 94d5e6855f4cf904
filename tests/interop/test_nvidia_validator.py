"""A second, independent validator: NVIDIA's asset validator (omniverse-asset-validator, Pixar's
ComplianceChecker with Omniverse's rules, its default rule set) on a building from the grammar
and one from the shipped model, on their selected variants. Every variant combination takes
minutes and stays out of the suite (`docs/eval/nvidia_every_variant.py`).

It reports nothing on them: no failure, no error and no warning. The warnings it gave before
were mended, each where it arose: zero-area faces and zero-length normals (slivers the booleans
left, bb_usd.pcg.clean), co-located points (a zero-thickness membrane where a wall ceded a box
flush with its faces, bb_usd.pcg.parts.through_faces), and `st` that could be indexed.
"""

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.interop]

PROMPTS = {
    "grammar": ("a two-storey Victorian house with a porch, a chimney and a slate hip roof", "procedural"),
    "model": ("a three-storey red brick townhouse with a gable roof and two balconies", "model"),
}


@pytest.fixture(scope="module", params=sorted(PROMPTS))
def building(request, bb_usd, tmp_path_factory) -> Path:
    prompt, source = PROMPTS[request.param]
    out = tmp_path_factory.mktemp(request.param) / "house"
    done = bb_usd("generate", prompt, "--out", out, "--seed", "0", "--layout-source", source, "--no-bake")
    assert done.returncode == 0, done.stderr
    return out


def findings(stage: Path, tmp_path: Path) -> list[dict]:
    report = tmp_path / "findings.csv"
    done = subprocess.run(
        [sys.executable, "-m", "omni.asset_validator", "--no-variants", "--csv-output", str(report), str(stage)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode in (0, 1) and report.is_file(), done.stderr[-2000:]
    with report.open(newline="") as rows:
        return list(csv.DictReader(rows))


def test_the_asset_validator_finds_nothing(building, tmp_path):
    rows = findings(building / "building.usda", tmp_path)
    found = [f"{r['Rule']} ({r['Severity']}): {r['Message']} at {r['Location']}" for r in rows]
    assert not found, "\n".join(found)


def test_it_does_fail_a_dangling_over(building, tmp_path):
    """The check can fail: an over that nothing defines, as the generated choices once were."""
    broken = building.parent / "broken"
    if not broken.exists():
        shutil.copytree(building, broken)
        with (broken / "edits.usda").open("a", encoding="utf-8") as edits:
            edits.write('\nover "Nowhere"\n{\n}\n')
    rows = findings(broken / "building.usda", tmp_path)
    assert any(r["Rule"] == "DanglingOverPrimChecker" and r["Severity"] == "Failure" for r in rows)
