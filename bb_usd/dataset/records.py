"""The dataset's on-disk format: one JSON line per building, and the statistics over them.

A dataset folder holds

    train.jsonl, val.jsonl, test.jsonl   one line per building (split by building, 80/10/10)
    stats.json                           counts and histograms (compute_stats)
    categories.png                       the category distribution as a bar chart

Each line is a `BuildingRecord`:

    {"boxes": [{"category": "wall", "center": [x, y, z], "size": [sx, sy, sz],
                "material": "brick_red", "style": "plain"}, ...],
     "descriptions": [{"stated": {"function": "townhouse", "storeys": 3}, "text": "..."}, ...],
     "id": "blocks_000042", "source": "blocks", "spec": {...} | null, "units": "m"}

Boxes are in metres, z up, ground at z = 0, centre and full size, rounded to 0.1 mm. `stated`
lists only the attributes that description states (see descriptions.py). Imported layouts have
`source: "import"`, `spec: null`, and style/material null where the source had none. Lines are
written with sorted keys and fixed rounding, so the same input gives the same bytes.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from bb_usd.dataset.boxes import DECIMALS, LabelledBox, to_metric_layout
from bb_usd.dataset.descriptions import Description
from bb_usd.dataset.spec import BuildingSpec
from bb_usd.layout import CATEGORIES, DEFAULT_SLOTS, MetricLayout
from bb_usd.prompt import FOOTPRINTS, FUNCTIONS, REGIONS, ROOF_KINDS, WALL_MATERIALS

SPLITS = ("train", "val", "test")
SPLIT_FRACTIONS = (0.8, 0.1, 0.1)


class BuildingRecord(BaseModel):
    """One building of a dataset split, as `load_split` returns it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: str = Field(min_length=1)
    source: Literal["blocks", "import"]
    units: Literal["m"] = "m"
    spec: BuildingSpec | None = None
    descriptions: list[Description] = Field(default_factory=list)
    boxes: list[LabelledBox] = Field(min_length=1)

    @property
    def texts(self) -> list[str]:
        return [d.text for d in self.descriptions]

    def to_metric_layout(self, prompt: str = "") -> MetricLayout:
        return to_metric_layout(self.boxes, prompt=prompt)


def record_line(record: BuildingRecord) -> str:
    """The record as one deterministic JSON line (sorted keys, no spaces, fixed rounding)."""
    data = {
        "id": record.id,
        "source": record.source,
        "units": record.units,
        "spec": record.spec.model_dump(mode="json") if record.spec else None,
        "descriptions": [{"text": d.text, "stated": d.stated.stated()} for d in record.descriptions],
        "boxes": [b.to_json() for b in record.boxes],
    }
    return json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def split_sizes(count: int) -> dict[str, int]:
    """80/10/10 by building; rounding goes to train, so val and test never exceed 10%."""
    val = int(count * SPLIT_FRACTIONS[1])
    test = int(count * SPLIT_FRACTIONS[2])
    return {"train": count - val - test, "val": val, "test": test}


def _histogram(values: Iterable, order: Sequence | None = None) -> dict[str, int]:
    counts = Counter(values)
    keys = list(order) if order is not None else sorted(counts)
    return {str(k): counts.get(k, 0) for k in keys if order is not None or counts.get(k)}


def _summary(values: Sequence[int]) -> dict[str, float]:
    if not values:
        return {"min": 0, "mean": 0.0, "max": 0}
    return {"min": min(values), "mean": round(sum(values) / len(values), DECIMALS), "max": max(values)}


def compute_stats(splits: dict[str, list[BuildingRecord]], seed: int | None, source: str) -> dict:
    """Statistics of a dataset, in a fixed key order (so stats.json is byte-stable)."""
    records = [r for name in SPLITS for r in splits.get(name, [])]
    boxes = [b for r in records for b in r.boxes]
    per_building = [len(r.boxes) for r in records]
    specs = [r.spec for r in records if r.spec is not None]
    styles: dict[str, dict[str, int]] = {}
    materials: dict[str, dict[str, int]] = {}
    for category in CATEGORIES:
        of = [b for b in boxes if b.category == category]
        styles[category] = _histogram(b.style for b in of if b.style)
        materials[category] = _histogram(b.material for b in of if b.material)
    stats: dict[str, object] = {
        "source": source,
        "seed": seed,
        "buildings": len(records),
        "boxes": len(boxes),
        "splits": {name: len(splits.get(name, [])) for name in SPLITS},
        "categories": _histogram((b.category for b in boxes), CATEGORIES),
        "boxes_per_building": {
            **_summary(per_building),
            "histogram": _histogram(
                (f"{8 * (n // 8)}-{8 * (n // 8) + 7}" for n in per_building),
                [f"{k}-{k + 7}" for k in range(0, max(per_building, default=0) + 1, 8)],
            ),
        },
        "over_slots": sum(1 for n in per_building if n > DEFAULT_SLOTS),
        "descriptions_per_building": _summary([len(r.descriptions) for r in records]),
    }
    if specs:
        stats.update(
            {
                "functions": _histogram((s.function for s in specs), FUNCTIONS),
                "regions": _histogram((s.region for s in specs), REGIONS),
                "footprints": _histogram((s.footprint for s in specs), FOOTPRINTS),
                "roofs": _histogram((s.roof for s in specs), ROOF_KINDS),
                "wall_materials": _histogram((s.wall_material for s in specs), WALL_MATERIALS),
                "storeys": _histogram((s.storeys for s in specs), range(1, max(s.storeys for s in specs) + 1)),
                "balconies": _histogram(s.balconies for s in specs),
                "chimneys": _histogram(s.chimneys for s in specs),
            }
        )
    stats["styles"] = styles
    stats["materials"] = materials
    return stats


def stats_text(stats: dict) -> str:
    return json.dumps(stats, indent=2, ensure_ascii=False) + "\n"
