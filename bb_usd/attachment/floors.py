"""Step 7 (the package docstring states each rule): upper floor slabs clipped into the walls'
plan, slabs standing apart from every wall dropped, and stairs on nothing lowered.
"""

from __future__ import annotations

import numpy as np

from bb_usd.attachment.geometry import Walls, box_gap, support_height
from bb_usd.attachment.tolerances import DETACHED_SLAB_M, GROUND_TOLERANCE_M, MIN_FLOOR_M
from bb_usd.layout import Box


def clip_floors(boxes: list[Box], walls: Walls, live: list[int], fixed: frozenset[int]) -> tuple[int, list[int]]:
    """Clip upper floor slabs to the walls' plan, in place; returns (how many were clipped, the
    indices of those left too narrow to keep)."""
    if not live:
        return 0, []
    # Inside the walls' plan, less the thinnest wall, so a slab's edge stays off the facade.
    inset = min(float(np.min((walls.hi[k] - walls.lo[k])[:2])) for k in live)
    plan_lo = np.min([walls.lo[k][:2] for k in live], axis=0) + inset
    plan_hi = np.max([walls.hi[k][:2] for k in live], axis=0) - inset
    ground = min(float(b.min[2]) for b in boxes)
    clipped, outside = 0, []
    for i, box in enumerate(boxes):
        if box.category != "floor" or i in fixed or box.min[2] - ground <= GROUND_TOLERANCE_M:
            continue
        lo, hi = box.min.astype(float), box.max.astype(float)
        if np.all(lo[:2] >= plan_lo - 1e-9) and np.all(hi[:2] <= plan_hi + 1e-9):
            continue
        lo[:2], hi[:2] = np.maximum(lo[:2], plan_lo), np.minimum(hi[:2], plan_hi)
        if np.any(hi[:2] - lo[:2] < MIN_FLOOR_M):
            outside.append(i)
            continue
        boxes[i] = Box.from_bounds("floor", lo, hi)
        clipped += 1
    return clipped, outside


def detached_floors(
    boxes: list[Box], walls: Walls, live: list[int], fixed: frozenset[int], removed: set[int]
) -> list[tuple[int, float]]:
    """(index, gap to the nearest wall in metres) of each floor slab, not fixed, farther than
    DETACHED_SLAB_M from every wall."""
    out = []
    for i, box in enumerate(boxes):
        if box.category != "floor" or i in fixed or i in removed:
            continue
        nearest = min((box_gap(box.min, box.max, walls.lo[k], walls.hi[k]) for k in live), default=np.inf)
        if nearest > DETACHED_SLAB_M:
            out.append((i, nearest))
    return out


def ground_stairs(boxes: list[Box], fixed: frozenset[int], removed: set[int], ground: float) -> int:
    """In place: each stair, not fixed, whose bottom lies above the ground and on nothing (no
    floor, roof, balcony or other stair top under its plan centre within GROUND_TOLERANCE_M) is
    lowered onto the highest such top below it, or the ground, keeping its height. Returns how
    many moved. The grammar's 205 stairs over 400 buildings all stand on one."""
    lowered = 0
    for i, stair in enumerate(boxes):
        if stair.category != "stair" or i in fixed or i in removed:
            continue
        standing_on = support_height(
            boxes, stair.center, float(stair.min[2]), ground, ("floor", "roof", "balcony", "stair"), removed | {i}
        )
        if stair.min[2] - standing_on > GROUND_TOLERANCE_M:
            centre = np.asarray(stair.center, dtype=float)
            centre[2] -= float(stair.min[2]) - standing_on
            boxes[i] = Box(category="stair", center=tuple(centre.tolist()), size=stair.size)
            lowered += 1
    return lowered
