"""`bb-usd dataset build|stats|import` as a user runs them."""

import json

import pytest


@pytest.fixture
def run(bb_usd):
    return bb_usd


def test_build_then_stats(tmp_path, run):
    out = tmp_path / "blocks"
    result = run("dataset", "build", "--out", str(out), "--buildings", "20", "--seed", "3")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["buildings"] == 20
    assert {p.name for p in out.iterdir()} == {"train.jsonl", "val.jsonl", "test.jsonl", "stats.json", "categories.png"}
    stats = run("dataset", "stats", str(out))
    assert stats.returncode == 0
    assert json.loads(stats.stdout)["buildings"] == 20


def test_build_refuses_a_non_empty_folder(tmp_path, run):
    (tmp_path / "keep.txt").write_text("x")
    result = run("dataset", "build", "--out", str(tmp_path), "--buildings", "20")
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and str(tmp_path) in result.stderr


def _paper_style_folder(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    boxes = [
        {"center": [0, 0, 3], "size": [10, 0.3, 6], "label": "wallWithManyWindow"},
        {"center": [2, 0, 1.5], "size": [1.2, 0.3, 1.4], "label": "window"},
        {"center": [0, 0, 7], "size": [10, 8, 2], "label": "roof"},
        {"center": [4, 0, 1], "size": [1, 1, 2], "label": "spaceship"},
    ]
    for i in range(10):
        (src / f"b{i:02d}.json").write_text(json.dumps({"boxes": boxes, "description": "a small house"}))
    return src


def test_import_reports_unknown_labels(tmp_path, run):
    src = _paper_style_folder(tmp_path)
    result = run("dataset", "import", str(src), "--out", str(tmp_path / "imported"))
    assert result.returncode == 2
    assert "unknown labels: spaceship (10 boxes in 10 files)" in result.stderr
    assert not (tmp_path / "imported").exists()


def test_import_with_skip_unknown_counts_what_it_dropped(tmp_path, run):
    src = _paper_style_folder(tmp_path)
    out = tmp_path / "imported"
    result = run("dataset", "import", str(src), "--out", str(out), "--skip-unknown")
    assert result.returncode == 0, result.stderr
    assert "imported 10 buildings (30 boxes)" in result.stdout
    assert "dropped 10 boxes with unknown labels" in result.stdout
    record = json.loads((out / "train.jsonl").read_text().splitlines()[0])
    assert record["boxes"][0]["category"] == "wall"
