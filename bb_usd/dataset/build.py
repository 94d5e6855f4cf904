"""Build, read and summarise a Blocks dataset folder (format: records.py).

    build_dataset(out_dir, buildings, seed, progress=True) -> stats dict
    dataset_stats(dir) -> stats dict, recomputed from the split files
    load_split(dir, split) -> list[BuildingRecord]   (split: train | val | test | all)

Building i is derived from its own generator, numpy default_rng([seed, i]), so every building
is reproducible on its own and the output depends on nothing but (buildings, seed). Splits are
80/10/10 by building, from a permutation seeded by the same seed; augmented copies are made at
load time by the training code, so they can never straddle splits.

Output is written into a hidden temporary folder beside out_dir and renamed into place when
complete, so an interrupted build never leaves a half-written dataset.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
from pydantic import ValidationError
from tqdm import tqdm

from bb_usd.dataset.grammar import generate_building, sample_spec
from bb_usd.dataset.plot import save_category_chart
from bb_usd.dataset.records import SPLITS, BuildingRecord, compute_stats, record_line, split_sizes, stats_text
from bb_usd.errors import InputError
from bb_usd.layout_files import read_json

MIN_BUILDINGS = 10  # one building in each of val and test at 80/10/10
_SPLIT_STREAM = 0x5B117  # a second stream of the seed, for the split permutation


def blocks_record(seed: int, index: int) -> BuildingRecord:
    rng = np.random.default_rng([seed, index])
    building = generate_building(sample_spec(rng), rng)
    return BuildingRecord.model_construct(
        id=f"blocks_{index:06d}",
        source="blocks",
        units="m",
        spec=building.spec,
        descriptions=building.descriptions,
        boxes=building.boxes,
    )


def assign_splits(records: list[BuildingRecord], seed: int) -> dict[str, list[BuildingRecord]]:
    """80/10/10 by building, from a seeded permutation; each split is ordered by id."""
    sizes = split_sizes(len(records))
    order = np.random.default_rng([seed, _SPLIT_STREAM]).permutation(len(records))
    splits, start = {}, 0
    for name in SPLITS:
        chosen = [records[int(i)] for i in order[start : start + sizes[name]]]
        splits[name] = sorted(chosen, key=lambda r: r.id)
        start += sizes[name]
    return splits


def check_output_folder(out_dir: Path) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        raise InputError(f"{out_dir}: folder exists and is not empty; choose a new or empty folder")


def write_dataset(out_dir: Path, splits: dict[str, list[BuildingRecord]], stats: dict, title: str) -> None:
    """Write the split files, stats.json and categories.png, then move them into place."""
    out_dir = Path(out_dir)
    check_output_folder(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        for name in SPLITS:
            with open(staging / f"{name}.jsonl", "w", encoding="utf-8", newline="\n") as handle:
                for record in splits[name]:
                    handle.write(record_line(record) + "\n")
        (staging / "stats.json").write_text(stats_text(stats), encoding="utf-8", newline="\n")
        save_category_chart(stats["categories"], title, staging / "categories.png")
        os.chmod(staging, 0o755)  # mkdtemp makes it private; a dataset is not
        if out_dir.is_dir():
            out_dir.rmdir()  # empty (checked above): make room for the rename
        os.replace(staging, out_dir)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def build_dataset(out_dir: Path, buildings: int, seed: int, progress: bool = True) -> dict:
    """Generate `buildings` grammar buildings into out_dir; returns the stats written."""
    out_dir = Path(out_dir)
    if buildings < MIN_BUILDINGS:
        raise InputError(f"--buildings: need at least {MIN_BUILDINGS} buildings (80/10/10 splits), got {buildings}")
    if seed < 0:
        raise InputError(f"--seed: must be a non-negative integer, got {seed}")
    check_output_folder(out_dir)  # fail before the work, not after it
    records = [
        blocks_record(seed, i) for i in tqdm(range(buildings), desc="blocks", unit="building", disable=not progress)
    ]
    splits = assign_splits(records, seed)
    stats = compute_stats(splits, seed=seed, source="blocks")
    write_dataset(
        out_dir, splits, stats, f"Blocks (seed {seed}): {stats['boxes']} boxes in {stats['buildings']} buildings"
    )
    return stats


def _split_path(folder: Path, split: str) -> Path:
    path = folder / f"{split}.jsonl"
    if not path.is_file():
        raise InputError(f"{folder}: not a dataset folder ({split}.jsonl is missing)")
    return path


def load_split(folder: Path, split: str) -> list[BuildingRecord]:
    """The records of one split ("train", "val", "test"), or of all three ("all")."""
    folder = Path(folder)
    if split == "all":
        return [r for name in SPLITS for r in load_split(folder, name)]
    if split not in SPLITS:
        raise InputError(f"split: must be one of {', '.join(SPLITS)} or all, got {split!r}")
    if not folder.is_dir():
        raise InputError(f"{folder}: dataset folder not found")
    path = _split_path(folder, split)
    records = []
    with open(path, encoding="utf-8") as handle:
        for number, line in enumerate(handle, start=1):
            if not line.strip():
                continue
            try:
                records.append(BuildingRecord.model_validate_json(line))
            except ValidationError as exc:
                first = exc.errors(include_url=False)[0]
                where = ".".join(str(p) for p in first["loc"])
                raise InputError(f"{path}: line {number}: {where}: {first['msg']}") from None
    return records


def dataset_stats(folder: Path) -> dict:
    """Recompute a dataset's statistics from its split files; seed, source and an import's
    report come from stats.json."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"{folder}: dataset folder not found")
    splits = {name: load_split(folder, name) for name in SPLITS}
    stored = read_json(folder / "stats.json") if (folder / "stats.json").is_file() else {}
    stored = stored if isinstance(stored, dict) else {}
    source = stored.get("source") or (
        "blocks" if all(r.source == "blocks" for s in splits.values() for r in s) else "import"
    )
    stats = compute_stats(splits, seed=stored.get("seed"), source=source)
    if "import" in stored:  # what an import dropped is not in the split files
        stats["import"] = stored["import"]
    return stats
