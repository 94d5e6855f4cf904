"""Attributes read back from boxes alone: what a description's claims are checked against.

`measure_attributes` works on any boxes with categories (a grammar building, a sampled layout
in metres); style-derived attributes (roof kind, wall material) need the boxes' style labels
and stay None without them. The text-faithfulness metric uses the same readings.

Storeys are read from the windows: every storey has its own windows or glazing band, and the
windows of one storey start within about a metre of each other (sills 0.05-1.0 m above the
floor) while storeys are at least 2.7 m apart, so window bottoms cluster into one group per
storey. Floor slabs give a second reading (one slab level per storey).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from typing import cast

from bb_usd.dataset.boxes import LabelledBox
from bb_usd.layout import Box
from bb_usd.prompt import PromptAttributes, RoofKind, WallMaterial

WINDOW_GAP = 1.25  # metres between window-bottom clusters that start a new storey
FLOOR_GAP = 0.5  # metres between slab tops that count as different levels


def _clusters(values: Iterable[float], gap: float) -> int:
    ordered = sorted(values)
    if not ordered:
        return 0
    return 1 + sum(1 for a, b in zip(ordered, ordered[1:]) if b - a > gap)


def storeys_from_windows(boxes: Sequence[Box]) -> int:
    return _clusters((b.center[2] - b.size[2] / 2 for b in boxes if b.category == "window"), WINDOW_GAP)


def storeys_from_floors(boxes: Sequence[Box]) -> int:
    return _clusters((b.center[2] + b.size[2] / 2 for b in boxes if b.category == "floor"), FLOOR_GAP)


def measured_storeys(boxes: Sequence[Box]) -> int:
    """Storeys from the window rows; from floor-slab levels when there are no windows; else 0."""
    return storeys_from_windows(boxes) or storeys_from_floors(boxes)


def _majority(values: list[str | None]) -> str | None:
    values = [v for v in values if v]
    return Counter(values).most_common(1)[0][0] if values else None


def measure_attributes(boxes: Sequence[LabelledBox]) -> PromptAttributes:
    """Storeys, roof kind, wall material, balcony and chimney counts, porch and steps, as the
    boxes show them. Function, region and footprint are not read (None)."""
    counts = Counter(b.category for b in boxes)
    storeys = storeys_from_windows(boxes)
    return PromptAttributes(
        storeys=storeys or None,
        # The grammar labels roofs with their kind and walls with their material; PromptAttributes
        # checks both names against its Literals when it is built.
        roof=cast(RoofKind | None, _majority([b.style for b in boxes if b.category == "roof"])),
        wall_material=cast(WallMaterial | None, _majority([b.material for b in boxes if b.category == "wall"])),
        balconies=counts["balcony"],
        chimneys=counts["chimney"],
        has_porch=counts["pillar"] > 0,
        has_stair=counts["stair"] > 0,
    )
