"""Completion and regeneration, as a user runs them: `build --complete` around hand-drawn walls
and `edit --regenerate window` with its undo."""

import hashlib
import json
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

WALLS = {
    "prompt": "a two-storey brick house with a gable roof and a chimney",
    "seed": 0,
    "boxes": [
        {"category": "wall", "center": [0, -4, 3], "size": [10.3, 0.3, 6]},
        {"category": "wall", "center": [0, 4, 3], "size": [10.3, 0.3, 6]},
        {"category": "wall", "center": [-5, 0, 3], "size": [0.3, 8.3, 6]},
        {"category": "wall", "center": [5, 0, 3], "size": [0.3, 8.3, 6]},
        {"category": "roof", "center": [0, 0, 7.25], "size": [10.9, 8.9, 2.5]},
    ],
}
FAST = ("--steps", "10", "--candidates", "2", "--no-bake")


@pytest.fixture(scope="module")
def completed(bb_usd, tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("completion")
    (folder / "walls.json").write_text(json.dumps(WALLS))
    out = folder / "house"
    result = bb_usd("build", folder / "walls.json", "--complete", "--out", out, *FAST)
    assert result.returncode == 0, result.stderr
    return out


def test_completion_keeps_every_drawn_box_where_it_was(completed):
    components = json.loads((completed / "layout.json").read_text())["components"]
    by_id = {c["id"]: c for c in components}
    for index, drawn in enumerate(WALLS["boxes"]):
        comp = by_id[f"{drawn['category'].capitalize()}_{index:04d}"]
        assert comp["center_m"] == pytest.approx(drawn["center"], abs=1e-9)
        assert comp["size_m"] == pytest.approx(drawn["size"], abs=1e-9)
    assert len(components) > len(WALLS["boxes"])
    assert {"window"} <= {c["category"] for c in components}


def _digests(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_regenerate_then_undo_restores_every_file(completed, bb_usd, tmp_path):
    import shutil

    house = tmp_path / "house"
    shutil.copytree(completed, house)
    before = _digests(house)
    old_windows = {
        c["id"] for c in json.loads((house / "layout.json").read_text())["components"] if c["category"] == "window"
    }
    done = bb_usd("edit", house, "--regenerate", "windows", *FAST)
    assert done.returncode == 0, done.stderr
    removed = {line.split()[1] for line in done.stdout.splitlines() if line.startswith("remove ")}
    assert removed == old_windows
    assert any(line.startswith("add a window on Wall_") for line in done.stdout.splitlines())
    rebuilt = done.stdout.splitlines()[-1]
    assert "Roof_0004" not in rebuilt  # only payloads the windows touch are rebuilt
    undone = bb_usd("edit", house, "--undo", "--no-bake")
    assert undone.returncode == 0, undone.stderr
    assert _digests(house) == before


@pytest.mark.parametrize(
    "args, message",
    [
        (["edit", "{house}", "--regenerate", "roof"], "--regenerate: cannot regenerate 'roof'"),
        (["edit", "{house}", "--regenerate", "window", "--candidates", "0"], "--candidates: must be between 1"),
    ],
)
def test_bad_regenerate_requests_are_one_line_and_change_nothing(args, message, completed, bb_usd):
    before = _digests(completed)
    result = bb_usd(*[a.format(house=completed) for a in args])
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [result.stderr.strip()]
    assert message in result.stderr
    assert _digests(completed) == before


def test_complete_refuses_what_it_cannot_complete(bb_usd, tmp_path, completed):
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps({"boxes": []}))
    rule_layout = completed / "layout.json"
    for source in (empty, rule_layout):
        out = tmp_path / f"out_{source.stem}"
        result = bb_usd("build", source, "--complete", "--out", out)
        assert result.returncode == 2, result.stderr
        assert result.stderr.strip().splitlines() == [result.stderr.strip()]
        assert not out.exists()
