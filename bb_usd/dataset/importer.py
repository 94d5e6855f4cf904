"""Import user-supplied box layouts (the paper's released box data among them) as a dataset.

Input: a folder of per-building JSON files, searched recursively in sorted order. Each file is
either a bare list of boxes or an object with a "boxes" list (and optionally "descriptions"
(strings or {"text": ...}), "description", "prompt" or "text"). Each box is an object with

    centre:   "center" | "centre" | "location"     3 finite numbers (metres as given)
    size:     "size" | "scale"                     3 numbers > 0, the FULL extent
    label:    "label" | "category" | "class"       a category name or an alias
    optional: "style", "material"                  strings, kept as ground truth

Boxes are axis-aligned: a non-zero "rotation"/"angle"/"yaw" is refused, not ignored. Other
keys are ignored. Exactly one key of each group must be present.

Labels map onto the 13 categories through bb_usd.layout.canonical_category (CATEGORY_ALIASES).
Unknown labels are never dropped silently: by default the import fails with one line listing
them; with skip_unknown=True their boxes are dropped and counted in the report (a building left
with no box is skipped and listed). Malformed JSON, NaN or inf, and non-positive sizes fail with
a line naming the file and the box.

Output: the format of `build_dataset` (records.py): train/val/test.jsonl split 80/10/10 by
building (seeded), stats.json with an "import" section (files, unknown labels, drops), and
categories.png. Records have source "import", spec null, ids from the file paths, and
descriptions with `stated` read by parse_prompt (what the text says, not verified ground truth).
"""

from __future__ import annotations

import math
import re
from collections import Counter, defaultdict
from pathlib import Path

from pydantic import BaseModel, ConfigDict

from bb_usd.dataset.boxes import LabelledBox
from bb_usd.dataset.build import assign_splits, check_output_folder, write_dataset
from bb_usd.dataset.descriptions import Description
from bb_usd.dataset.records import BuildingRecord, compute_stats
from bb_usd.errors import InputError
from bb_usd.layout import DEFAULT_SLOTS, canonical_category
from bb_usd.layout_files import read_json
from bb_usd.prompt import parse_prompt

CENTRE_KEYS = ("center", "centre", "location")
SIZE_KEYS = ("size", "scale")
LABEL_KEYS = ("label", "category", "class")
ROTATION_KEYS = ("rotation", "angle", "yaw")
MAX_LISTED = 10  # unknown labels named in the one-line error


class ImportReport(BaseModel):
    model_config = ConfigDict(extra="forbid")

    source: str
    out_dir: str
    files: int
    buildings: int
    boxes: int
    splits: dict[str, int]
    unknown_labels: dict[str, dict[str, int]]  # label -> {"boxes": n, "files": m}
    unknown_by_file: dict[str, dict[str, int]]  # file -> {label: boxes}
    dropped_boxes: int
    skipped_files: list[str]  # no box left after dropping unknown labels
    over_slots: list[str]  # ids with more boxes than the model's slots
    aliases: dict[str, str]  # source label -> category, where renamed

    def summary(self) -> str:
        line = f"imported {self.buildings} buildings ({self.boxes} boxes) from {self.files} files into {self.out_dir}"
        if self.dropped_boxes:
            line += f"; dropped {self.dropped_boxes} boxes with unknown labels"
        if self.over_slots:
            line += f"; {len(self.over_slots)} buildings exceed {DEFAULT_SLOTS} boxes"
        return line


def _one_key(box: dict, keys: tuple[str, ...], what: str, where: str) -> object:
    present = [k for k in keys if k in box]
    if not present:
        raise InputError(f"{where}: missing {what} (one of {', '.join(keys)})")
    if len(present) > 1:
        raise InputError(f"{where}: both {present[0]!r} and {present[1]!r} given for the {what}")
    return box[present[0]]


def _vector(value: object, what: str, where: str, positive: bool) -> tuple[float, float, float]:
    if (
        not isinstance(value, list)
        or len(value) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        raise InputError(f"{where}: {what} must be a list of 3 numbers, got {value!r}")
    for i, v in enumerate(value):
        if not math.isfinite(v):
            raise InputError(f"{where}: {what}[{i}] must be finite, got {v}")
        if positive and v <= 0:
            raise InputError(f"{where}: {what}[{i}] must be > 0, got {v}")
    return tuple(float(v) for v in value)  # type: ignore[return-value]


def _descriptions(data: object, source: str) -> list[Description]:
    if not isinstance(data, dict):
        return []
    texts: list[str] = []
    if "descriptions" in data:
        items = data["descriptions"]
        if not isinstance(items, list):
            raise InputError(f"{source}: descriptions must be a list")
        for i, item in enumerate(items):
            text = item.get("text") if isinstance(item, dict) else item
            if not isinstance(text, str):
                raise InputError(f'{source}: descriptions[{i}] must be a string or {{"text": ...}}')
            texts.append(text)
    for key in ("description", "prompt", "text"):
        if isinstance(data.get(key), str):
            texts.append(data[key])
    return [Description(text=t, stated=parse_prompt(t)) for t in texts if t.strip()]


def _read_boxes(path: Path, data: object) -> list[tuple[str, tuple, tuple, str | None, str | None]]:
    if isinstance(data, dict):
        if "boxes" not in data:
            raise InputError(f"{path}: expected a list of boxes or an object with a 'boxes' list")
        boxes = data["boxes"]
    else:
        boxes = data
    if not isinstance(boxes, list):
        raise InputError(f"{path}: expected a list of boxes or an object with a 'boxes' list")
    if not boxes:
        raise InputError(f"{path}: no boxes")
    out = []
    for i, box in enumerate(boxes):
        where = f"{path}: box {i}"
        if not isinstance(box, dict):
            raise InputError(f"{where}: must be an object with a centre, a size and a label")
        label = _one_key(box, LABEL_KEYS, "label", where)
        if not isinstance(label, str) or not label.strip():
            raise InputError(f"{where}: label must be a non-empty string, got {label!r}")
        where = f"{path}: box {i} ({label})"
        centre = _vector(_one_key(box, CENTRE_KEYS, "centre", where), "center", where, positive=False)
        size = _vector(_one_key(box, SIZE_KEYS, "size", where), "size", where, positive=True)
        for key in ROTATION_KEYS:
            if key in box and box[key] not in (0, 0.0, [0, 0, 0], None):
                raise InputError(f"{where}: {key} must be zero (boxes are axis-aligned), got {box[key]!r}")
        style, material = box.get("style"), box.get("material")
        for key, value in (("style", style), ("material", material)):
            if value is not None and not isinstance(value, str):
                raise InputError(f"{where}: {key} must be a string, got {value!r}")
        out.append((label.strip(), centre, size, style, material))
    return out


def _record_id(relative: Path, taken: set[str]) -> str:
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", "__".join(relative.with_suffix("").parts)) or "building"
    name, k = base, 2
    while name in taken:
        name, k = f"{base}_{k}", k + 1
    taken.add(name)
    return name


def _unknown_error(unknown: dict[str, Counter]) -> InputError:
    ranked = sorted(unknown.items(), key=lambda kv: (-sum(kv[1].values()), kv[0]))
    parts = []
    for label, files in ranked[:MAX_LISTED]:
        n, f = sum(files.values()), len(files)
        parts.append(f"{label} ({n} box{'es' if n != 1 else ''} in {f} file{'s' if f != 1 else ''})")
    more = f" and {len(ranked) - MAX_LISTED} more" if len(ranked) > MAX_LISTED else ""
    return InputError(f"unknown labels: {', '.join(parts)}{more}; pass --skip-unknown to drop them")


def import_layouts(src_dir: Path, out_dir: Path, skip_unknown: bool = False, seed: int = 0) -> ImportReport:
    src_dir, out_dir = Path(src_dir), Path(out_dir)
    if not src_dir.is_dir():
        raise InputError(f"{src_dir}: folder not found")
    if out_dir.resolve().is_relative_to(src_dir.resolve()):
        raise InputError(f"{out_dir}: the output folder must not lie inside the input folder {src_dir}")
    check_output_folder(out_dir)
    files = sorted(p for p in src_dir.rglob("*.json") if p.is_file())
    if not files:
        raise InputError(f"{src_dir}: no .json files found")

    parsed = []
    unknown: dict[str, Counter] = defaultdict(Counter)  # label -> {file: boxes}
    aliases: dict[str, str] = {}
    for path in files:
        data = read_json(path)
        boxes = []
        for label, centre, size, style, material in _read_boxes(path, data):
            try:
                category = canonical_category(label)
            except ValueError:
                unknown[label][str(path.relative_to(src_dir))] += 1
                continue
            if label.lower() != category:
                aliases[label] = category
            boxes.append(LabelledBox(category=category, center=centre, size=size, style=style, material=material))
        parsed.append((path, boxes, _descriptions(data, str(path))))
    if unknown and not skip_unknown:
        raise _unknown_error(unknown)

    records: list[BuildingRecord] = []
    skipped: list[str] = []
    taken: set[str] = set()
    for path, boxes, descriptions in parsed:
        relative = path.relative_to(src_dir)
        if not boxes:
            skipped.append(str(relative))
            continue
        records.append(
            BuildingRecord(id=_record_id(relative, taken), source="import", descriptions=descriptions, boxes=boxes)
        )
    if not records:
        raise InputError(f"{src_dir}: no building has a box with a known label")

    splits = assign_splits(records, seed)
    by_file: dict[str, dict[str, int]] = defaultdict(dict)
    for label, per_file in unknown.items():
        for name, n in per_file.items():
            by_file[name][label] = n
    report = ImportReport(
        source=str(src_dir),
        out_dir=str(out_dir),
        files=len(files),
        buildings=len(records),
        boxes=sum(len(r.boxes) for r in records),
        splits={k: len(v) for k, v in splits.items()},
        unknown_labels={label: {"boxes": sum(c.values()), "files": len(c)} for label, c in sorted(unknown.items())},
        unknown_by_file={k: dict(sorted(v.items())) for k, v in sorted(by_file.items())},
        dropped_boxes=sum(sum(c.values()) for c in unknown.values()),
        skipped_files=skipped,
        over_slots=sorted(r.id for r in records if len(r.boxes) > DEFAULT_SLOTS),
        aliases=dict(sorted(aliases.items())),
    )
    stats = compute_stats(splits, seed=seed, source="import")
    stats["import"] = {
        k: v
        for k, v in report.model_dump().items()
        if k in ("files", "unknown_labels", "dropped_boxes", "skipped_files", "over_slots", "aliases")
    }
    write_dataset(out_dir, splits, stats, f"Imported: {stats['boxes']} boxes in {stats['buildings']} buildings")
    return report
