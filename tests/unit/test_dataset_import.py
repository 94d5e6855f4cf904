"""Importing user-supplied box layouts: key synonyms, label mapping, the unknown-label report,
and one-line errors for malformed input."""

import json

import pytest

from bb_usd.dataset.build import dataset_stats, load_split
from bb_usd.dataset.importer import import_layouts
from bb_usd.errors import InputError


def _write(folder, name, data):
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def _box(label, center=(0, 0, 1), size=(4, 0.3, 2), **keys):
    return {"center": list(center), "size": list(size), "label": label, **keys}


@pytest.fixture
def src(tmp_path):
    folder = tmp_path / "src"
    _write(
        folder,
        "a.json",
        {
            "boxes": [_box("wallWithManyWindow"), _box("window", size=(1, 0.3, 1.2)), _box("foo")],
            "description": "a two-storey red brick house",
        },
    )
    _write(
        folder,
        "sub/b.json",
        [
            {"centre": [0, 0, 1], "scale": [4, 0.3, 2], "class": "column"},
            {"location": [0, 0, 3], "size": [4, 4, 0.2], "category": "Slab"},
            _box("foo"),
            _box("foo"),
            _box("bar"),
        ],
    )
    _write(
        folder,
        "c.json",
        {
            "boxes": [_box("roof", style="gable", material="slate")],
            "descriptions": ["a gabled shed", {"text": "roof only"}],
        },
    )
    return folder


def test_unknown_labels_fail_by_default_with_a_report(src, tmp_path):
    with pytest.raises(InputError) as info:
        import_layouts(src, tmp_path / "out")
    message = str(info.value)
    assert message == (
        "unknown labels: foo (3 boxes in 2 files), bar (1 box in 1 file); pass --skip-unknown to drop them"
    )
    assert not (tmp_path / "out").exists()


def test_skip_unknown_drops_and_counts(src, tmp_path):
    report = import_layouts(src, tmp_path / "out", skip_unknown=True)
    assert report.files == 3 and report.buildings == 3 and report.boxes == 5
    assert report.dropped_boxes == 4
    assert report.unknown_labels == {"bar": {"boxes": 1, "files": 1}, "foo": {"boxes": 3, "files": 2}}
    assert report.unknown_by_file == {"a.json": {"foo": 1}, "sub/b.json": {"bar": 1, "foo": 2}}
    assert report.aliases == {"Slab": "floor", "column": "pillar", "wallWithManyWindow": "wall"}
    assert "dropped 4 boxes" in report.summary()

    records = {r.id: r for r in load_split(tmp_path / "out", "all")}
    assert set(records) == {"a", "c", "sub__b"}
    assert [b.category for b in records["sub__b"].boxes] == ["pillar", "floor"]
    assert [b.category for b in records["a"].boxes] == ["wall", "window"]
    assert records["c"].boxes[0].style == "gable" and records["c"].boxes[0].material == "slate"
    assert records["a"].boxes[0].style is None
    assert records["a"].descriptions[0].stated.storeys == 2
    assert [d.text for d in records["c"].descriptions] == ["a gabled shed", "roof only"]
    assert all(r.source == "import" and r.spec is None for r in records.values())

    stats = dataset_stats(tmp_path / "out")
    assert stats["import"]["dropped_boxes"] == 4 and stats["buildings"] == 3
    assert stats["categories"]["wall"] == 1 and stats["categories"]["pillar"] == 1


def test_a_building_with_only_unknown_labels_is_skipped_and_listed(tmp_path):
    folder = tmp_path / "src"
    _write(folder, "a.json", [_box("wall")])
    _write(folder, "b.json", [_box("foo")])
    report = import_layouts(folder, tmp_path / "out", skip_unknown=True)
    assert report.skipped_files == ["b.json"] and report.buildings == 1


def test_deterministic(src, tmp_path):
    import_layouts(src, tmp_path / "one", skip_unknown=True)
    import_layouts(src, tmp_path / "two", skip_unknown=True)
    for name in ("train.jsonl", "val.jsonl", "test.jsonl", "stats.json", "categories.png"):
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()


@pytest.mark.parametrize(
    "content, message",
    [
        ('{"boxes": [', r"bad\.json: malformed JSON at line 1"),
        ('{"objects": []}', r"bad\.json: expected a list of boxes or an object with a 'boxes' list"),
        ('{"boxes": []}', r"bad\.json: no boxes"),
        (
            '[{"center": [0, 0, NaN], "size": [1, 1, 1], "label": "wall"}]',
            r"bad\.json: box 0 \(wall\): center\[2\] must be finite",
        ),
        (
            '[{"center": [0, 0, 0], "size": [1, 0, 1], "label": "wall"}]',
            r"bad\.json: box 0 \(wall\): size\[1\] must be > 0, got 0",
        ),
        (
            '[{"center": [0, 0, 0], "size": [1, -2, 1], "label": "wall"}]',
            r"box 0 \(wall\): size\[1\] must be > 0, got -2",
        ),
        ('[{"center": [0, 0, 0], "size": [1, 1, Infinity], "label": "wall"}]', r"size\[2\] must be finite"),
        (
            '[{"center": [0, 0], "size": [1, 1, 1], "label": "wall"}]',
            r"box 0 \(wall\): center must be a list of 3 numbers",
        ),
        ('[{"center": [0, 0, "1"], "size": [1, 1, 1], "label": "wall"}]', r"center must be a list of 3 numbers"),
        (
            '[{"size": [1, 1, 1], "label": "wall"}]',
            r"box 0 \(wall\): missing centre \(one of center, centre, location\)",
        ),
        ('[{"center": [0, 0, 0], "label": "wall"}]', r"missing size \(one of size, scale\)"),
        ('[{"center": [0, 0, 0], "size": [1, 1, 1]}]', r"box 0: missing label \(one of label, category, class\)"),
        (
            '[{"center": [0, 0, 0], "centre": [0, 0, 0], "size": [1, 1, 1], "label": "wall"}]',
            r"both 'center' and 'centre'",
        ),
        ('[{"center": [0, 0, 0], "size": [1, 1, 1], "label": 3}]', r"label must be a non-empty string"),
        ('[{"center": [0, 0, 0], "size": [1, 1, 1], "label": "wall", "rotation": 0.3}]', r"rotation must be zero"),
        ("[7]", r"box 0: must be an object"),
    ],
)
def test_malformed_input_names_file_and_box(tmp_path, content, message):
    folder = tmp_path / "src"
    _write(folder, "ok.json", [_box("wall")])
    _write(folder, "bad.json", content)
    with pytest.raises(InputError, match=message) as info:
        import_layouts(folder, tmp_path / "out")
    assert "\n" not in str(info.value)
    assert not (tmp_path / "out").exists()


def test_folder_errors(tmp_path):
    with pytest.raises(InputError, match="folder not found"):
        import_layouts(tmp_path / "missing", tmp_path / "out")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no .json files"):
        import_layouts(tmp_path / "empty", tmp_path / "out")
    folder = tmp_path / "src"
    _write(folder, "a.json", [_box("wall")])
    with pytest.raises(InputError, match="must not lie inside"):
        import_layouts(folder, folder / "out")
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "x").write_text("x")
    with pytest.raises(InputError, match="not empty"):
        import_layouts(folder, taken)
