"""Step 8's drops of one thing drawn twice (the package docstring states each rule): roofs within
roofs, second slabs of one floor, stacked balconies and stairs; and balconies on the ground
storey.
"""

from __future__ import annotations

import numpy as np

from bb_usd.attachment.geometry import plan_share
from bb_usd.attachment.roofs import highest_under
from bb_usd.attachment.tolerances import (
    CORNER_MET_M,
    DUPLICATE_SHARE,
    LOWEST_BALCONY_M,
    MIN_STOREY_M,
    ROOF_INSIDE_SHARE,
    SLAB_GAP_M,
    STACKED_SLAB_SHARE,
)
from bb_usd.layout import Box


def stacked_roofs(
    boxes: list[Box], fixed: frozenset[int], removed: set[int], carriers: list[tuple[np.ndarray, np.ndarray]]
) -> list[tuple[int, int]]:
    """(roof to drop, the roof it stands within) for each roof, not fixed, more than
    ROOF_INSIDE_SHARE of whose plan lies inside a roof judged before it: roofs resting on the
    walls first, then larger ones, so a dropped roof hides nothing."""

    def resting(i: int) -> bool:
        top = highest_under(boxes[i], carriers)
        return top is not None and abs(float(boxes[i].min[2]) - top) <= CORNER_MET_M

    roofs = sorted(
        (i for i, b in enumerate(boxes) if b.category == "roof" and i not in removed),
        key=lambda i: (not resting(i), -float(boxes[i].size[0] * boxes[i].size[1]), i),
    )
    return within_earlier(boxes, roofs, fixed, lambda i, j: plan_share(boxes[i], boxes[j]) > ROOF_INSIDE_SHARE)


def stacked_slabs(boxes: list[Box], fixed: frozenset[int], removed: set[int]) -> list[tuple[int, int]]:
    """(slab to drop, the slab it doubles) for each floor slab, not fixed, more than
    STACKED_SLAB_SHARE of whose plan lies inside a larger one's whose top is within SLAB_GAP_M
    of its own: one floor sampled as a stack of thin slabs."""
    return _stacked(boxes, fixed, removed, "floor", SLAB_GAP_M, STACKED_SLAB_SHARE)


def stacked_balconies(boxes: list[Box], fixed: frozenset[int], removed: set[int]) -> list[tuple[int, int]]:
    """(balcony to drop, the balcony it doubles) for each balcony, not fixed, whose plan overlaps
    a larger one's whose top is less than MIN_STOREY_M from its own: balconies a storey apart
    at the least."""
    return _stacked(boxes, fixed, removed, "balcony", MIN_STOREY_M, 0.0)


def ground_balconies(boxes: list[Box], fixed: frozenset[int], removed: set[int], ground: float) -> list[int]:
    """The balconies, not fixed, whose base lies less than LOWEST_BALCONY_M above the ground."""
    return [
        i
        for i, b in enumerate(boxes)
        if b.category == "balcony" and i not in fixed and i not in removed and b.min[2] - ground < LOWEST_BALCONY_M
    ]


def _stacked(
    boxes: list[Box], fixed: frozenset[int], removed: set[int], category: str, gap: float, share: float
) -> list[tuple[int, int]]:
    """(box to drop, the box it doubles) for each box of `category` more than `share` of whose
    plan lies inside a larger one's (taken largest first) with its top less than `gap` away."""
    slabs = sorted(
        (i for i, b in enumerate(boxes) if b.category == category and i not in removed),
        key=lambda i: (-float(boxes[i].size[0] * boxes[i].size[1]), i),
    )
    return within_earlier(
        boxes,
        slabs,
        fixed,
        lambda i, j: abs(float(boxes[i].max[2] - boxes[j].max[2])) < gap and plan_share(boxes[i], boxes[j]) > share,
    )


def stacked_stairs(boxes: list[Box], fixed: frozenset[int], removed: set[int]) -> list[tuple[int, int]]:
    """(stair to drop, the stair it doubles) for each stair, not fixed, more than DUPLICATE_SHARE
    of whose plan lies inside a larger stair's, at any height: the grammar's stairs never
    overlap in plan (400 buildings), the model draws one entrance as two to four."""
    stairs = sorted(
        (i for i, b in enumerate(boxes) if b.category == "stair" and i not in removed),
        key=lambda i: (-float(boxes[i].size[0] * boxes[i].size[1]), i),
    )
    return within_earlier(boxes, stairs, fixed, lambda i, j: plan_share(boxes[i], boxes[j]) > DUPLICATE_SHARE)


def within_earlier(boxes: list[Box], order: list[int], fixed: frozenset[int], doubles) -> list[tuple[int, int]]:
    """(box to drop, the kept box it doubles) for each box of `order`, not fixed, that
    `doubles(i, j)` a box kept before it."""
    kept: list[int] = []
    out = []
    for i in order:
        within = next((j for j in kept if doubles(i, j)), None)
        if within is None or i in fixed:
            kept.append(i)
        else:
            out.append((i, within))
    return out
