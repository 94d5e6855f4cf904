"""Building, reading and summarising a Blocks dataset folder."""

import json

import pytest
from PIL import Image

from bb_usd.dataset import build as build_module
from bb_usd.dataset.build import blocks_record, build_dataset, dataset_stats, load_split
from bb_usd.dataset.records import SPLITS, BuildingRecord
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES

FILES = ("categories.png", "stats.json", "test.jsonl", "train.jsonl", "val.jsonl")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("blocks") / "ds"
    stats = build_dataset(out, 50, seed=0, progress=False)
    return out, stats


def test_writes_the_file_set(dataset):
    out, stats = dataset
    assert sorted(p.name for p in out.iterdir()) == list(FILES)
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no staging left
    assert json.loads((out / "stats.json").read_text()) == stats
    with Image.open(out / "categories.png") as image:
        assert image.format == "PNG" and image.size[0] >= 600


def test_same_seed_same_bytes_other_seed_differs(dataset, tmp_path):
    out, _ = dataset
    again = tmp_path / "again"
    build_dataset(again, 50, seed=0, progress=False)
    for name in FILES:
        assert (again / name).read_bytes() == (out / name).read_bytes(), name
    other = tmp_path / "other"
    build_dataset(other, 50, seed=1, progress=False)
    assert (other / "train.jsonl").read_bytes() != (out / "train.jsonl").read_bytes()


def test_splits_are_disjoint_by_building(dataset):
    out, stats = dataset
    splits = {name: load_split(out, name) for name in SPLITS}
    assert {k: len(v) for k, v in splits.items()} == {"train": 40, "val": 5, "test": 5} == stats["splits"]
    ids = [r.id for records in splits.values() for r in records]
    assert len(ids) == len(set(ids)) == 50
    assert sorted(ids) == [f"blocks_{i:06d}" for i in range(50)]
    assert [r.id for r in load_split(out, "all")] == ids


def test_records_round_trip(dataset):
    out, _ = dataset
    records = load_split(out, "val")
    assert all(isinstance(r, BuildingRecord) for r in records)
    for record in records:
        fresh = blocks_record(0, int(record.id.split("_")[1]))
        assert record.spec == fresh.spec
        assert [d.text for d in record.descriptions] == [d.text for d in fresh.descriptions]
        assert [d.stated for d in record.descriptions] == [d.stated for d in fresh.descriptions]
        assert [b.category for b in record.boxes] == [b.category for b in fresh.boxes]
        assert [b.center for b in record.boxes] == [b.center for b in fresh.boxes]
        assert record.units == "m" and record.source == "blocks"
        assert len(record.to_metric_layout().boxes) == len(record.boxes)


def test_line_format(dataset):
    out, _ = dataset
    line = (out / "test.jsonl").read_text().splitlines()[0]
    data = json.loads(line)
    assert list(data) == sorted(data)
    assert set(data) == {"boxes", "descriptions", "id", "source", "spec", "units"}
    box = data["boxes"][0]
    assert set(box) == {"category", "center", "size", "style", "material"}
    assert all(len(str(v).split(".")[-1]) <= 4 for v in box["center"] + box["size"])
    assert all(set(d) == {"text", "stated"} for d in data["descriptions"])


def test_stats(dataset):
    out, stats = dataset
    assert list(stats["categories"]) == list(CATEGORIES)
    assert sum(stats["categories"].values()) == stats["boxes"]
    per = stats["boxes_per_building"]
    assert 8 <= per["min"] <= per["mean"] <= per["max"] <= 64
    assert sum(per["histogram"].values()) == stats["buildings"] == 50
    for key in ("functions", "footprints", "roofs", "storeys", "regions", "wall_materials"):
        assert sum(stats[key].values()) == 50, key
    assert stats["seed"] == 0 and stats["over_slots"] == 0
    assert dataset_stats(out) == stats


def test_refuses_too_few_buildings(tmp_path):
    with pytest.raises(InputError, match="at least 10 buildings"):
        build_dataset(tmp_path / "x", 9, seed=0, progress=False)
    assert not (tmp_path / "x").exists()


def test_refuses_a_non_empty_folder(tmp_path):
    out = tmp_path / "full"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(InputError, match=str(out)):
        build_dataset(out, 10, seed=0, progress=False)
    assert (out / "keep.txt").read_text() == "mine"


def test_accepts_an_empty_folder(tmp_path):
    out = tmp_path / "empty"
    out.mkdir()
    build_dataset(out, 10, seed=0, progress=False)
    assert sorted(p.name for p in out.iterdir()) == list(FILES)


def test_no_half_written_output(tmp_path, monkeypatch):
    calls = {"n": 0}
    real = build_module.record_line

    def failing(record):
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt  # an interrupted build
        return real(record)

    monkeypatch.setattr(build_module, "record_line", failing)
    with pytest.raises(KeyboardInterrupt):
        build_dataset(tmp_path / "ds", 20, seed=0, progress=False)
    assert list(tmp_path.iterdir()) == []


def test_loader_errors(tmp_path, dataset):
    out, _ = dataset
    with pytest.raises(InputError, match="split"):
        load_split(out, "training")
    with pytest.raises(InputError, match="not found"):
        load_split(tmp_path / "missing", "train")
    with pytest.raises(InputError, match="not a dataset folder"):
        dataset_stats(tmp_path)
    broken = tmp_path / "broken"
    broken.mkdir()
    for name in SPLITS:
        (broken / f"{name}.jsonl").write_text("")
    (broken / "train.jsonl").write_text('{"id": "x", "source": "blocks", "boxes": []}\n')
    with pytest.raises(InputError, match="line 1: boxes"):
        load_split(broken, "train")
