"""Box and wall helpers the attachment steps share: boxes made from bounds, gaps and overlaps
between bounds, the walls as mutable bounds (`Walls`), which wall an opening belongs to, and
what stands under a roof or inside the building.
"""

from __future__ import annotations

from collections.abc import Set as AbstractSet

import numpy as np

from bb_usd.attachment.tolerances import (
    GROUND_TOLERANCE_M,
    INNER_SAMPLES,
    MIN_STOREY_M,
    MIN_WALL_LENGTH_M,
    MOVED_M,
    OPENING_TOLERANCE_M,
    PIER_M,
    UNDER_ROOF_M,
)
from bb_usd.layout import Box
from bb_usd.rules import overlap_volume


def normal_axis(lo: np.ndarray, hi: np.ndarray) -> int:
    """A wall's normal: its thinner horizontal axis (0 = x, 1 = y)."""
    size = hi - lo
    return 0 if size[0] <= size[1] else 1


def box_gap(lo_a, hi_a, lo_b, hi_b) -> float:
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo_a - hi_b, lo_b - hi_a))))


def box_iou(a: Box, b: Box) -> float:
    inter = overlap_volume(a, b)
    union = float(np.prod(a.size) + np.prod(b.size)) - inter
    return inter / union if union > 0 else 0.0


def span_overlap(lo_a, hi_a, lo_b, hi_b, axis: int) -> float:
    return float(min(hi_a[axis], hi_b[axis]) - max(lo_a[axis], lo_b[axis]))


def clear_of(lo: np.ndarray, hi: np.ndarray, others, along: int) -> bool:
    """Whether the opening lo..hi stays PIER_M clear, along its wall or in height, of every
    (lo, hi) in `others`."""
    return all(
        span_overlap(lo, hi, o_lo, o_hi, along) <= -PIER_M + MOVED_M
        or span_overlap(lo, hi, o_lo, o_hi, 2) <= -PIER_M + MOVED_M
        for o_lo, o_hi in others
    )


def in_face(lo: np.ndarray, hi: np.ndarray, w_lo: np.ndarray, w_hi: np.ndarray, along: int, end_margin: float) -> bool:
    """Whether the opening lo..hi lies inside wall w_lo..w_hi's face: `end_margin` inside its
    ends, within its bottom and top."""
    return (
        lo[along] >= w_lo[along] + end_margin - MOVED_M
        and hi[along] <= w_hi[along] - end_margin + MOVED_M
        and lo[2] >= w_lo[2] - MOVED_M
        and hi[2] <= w_hi[2] + MOVED_M
    )


UNPLACED = -1  # the layout index of a wall a step added, until settle places it


class Walls:
    """The wall boxes as mutable bounds, with their indices in the layout."""

    def __init__(self, boxes: list[Box], fixed: frozenset[int] = frozenset()):
        self.index = [i for i, b in enumerate(boxes) if b.category == "wall"]
        self.fixed = [i in fixed for i in self.index]
        self.lo = [boxes[i].min.astype(float) for i in self.index]
        self.hi = [boxes[i].max.astype(float) for i in self.index]

    def end_meets(
        self, k: int, axis: int, end: int, tolerance: float, among: list[int] | None = None, corners_only: bool = False
    ) -> int | None:
        """The nearest other wall (of `among`) within `tolerance` of wall k's end face (0 low,
        1 high). With `corners_only`, only walls that can make a corner with it (perpendicular
        ones, or parallel ones whose slab it continues) and that it `may_close` onto."""
        lo, hi = self.lo[k].copy(), self.hi[k].copy()
        face = (lo if end == 0 else hi)[axis]
        lo[axis] = hi[axis] = face
        best = None
        for j in range(len(self.index)) if among is None else among:
            if j == k or span_overlap(lo, hi, self.lo[j], self.hi[j], 2) <= 0:
                continue
            if corners_only and (
                normal_axis(self.lo[j], self.hi[j]) != axis
                and span_overlap(lo, hi, self.lo[j], self.hi[j], 1 - axis) <= 0
                or not self.may_close(k, axis, end, j)
            ):
                continue
            gap = box_gap(lo, hi, self.lo[j], self.hi[j])
            if gap <= tolerance and (best is None or gap < best[0]):
                best = (gap, j)
        return None if best is None else best[1]

    def close_target(self, axis: int, end: int, j: int) -> float:
        """Where a wall's end (0 low, 1 high, along `axis`) goes to meet wall j: a perpendicular
        wall's far face, as the grammar builds corners, or a collinear one's near end."""
        lo, hi = self.lo[j], self.hi[j]
        if normal_axis(lo, hi) == axis:
            return float(lo[axis] if end == 0 else hi[axis])
        return float(hi[axis] if end == 0 else lo[axis])

    def may_close(self, k: int, axis: int, end: int, j: int) -> bool:
        """Whether wall k's end may close onto wall j: not when that leaves wall k shorter than
        MIN_WALL_LENGTH_M, as closing both ends of a wall onto one wall it crosses would."""
        target = self.close_target(axis, end, j)
        other_end = (self.hi[k] if end == 0 else self.lo[k])[axis]
        return (other_end - target if end == 0 else target - other_end) >= MIN_WALL_LENGTH_M


def append_wall(walls: Walls, lo: np.ndarray, hi: np.ndarray) -> int:
    """A wall slot for a wall the step adds. Its layout index is UNPLACED until settle appends
    the wall to the layout and sets it."""
    walls.index.append(UNPLACED)
    walls.lo.append(lo)
    walls.hi.append(hi)
    walls.fixed.append(False)
    return len(walls.index) - 1


def under_roofs(
    lo: np.ndarray, hi: np.ndarray, normal: int, roofs: list[tuple[np.ndarray, np.ndarray]], grow: float = UNDER_ROOF_M
) -> list[int]:
    """The roofs (indices into `roofs`) over the wall slab lo..hi (facing along `normal`): at
    least half of its length, and its centre line, inside the roof's plan grown by `grow`."""
    along = 1 - normal
    centre = (lo + hi) / 2
    over = []
    for r, (r_lo, r_hi) in enumerate(roofs):
        grown_lo, grown_hi = r_lo - grow, r_hi + grow
        if not grown_lo[normal] <= centre[normal] <= grown_hi[normal]:
            continue
        inside = min(hi[along], grown_hi[along]) - max(lo[along], grown_lo[along])
        if inside >= (hi[along] - lo[along]) / 2 and grown_lo[along] <= centre[along] <= grown_hi[along]:
            over.append(r)
    return over


def plan_share(box: Box, other: Box) -> float:
    """The share of `box`'s plan that lies inside `other`'s."""
    plan = float(box.size[0] * box.size[1])
    inside = max(0.0, span_overlap(box.min, box.max, other.min, other.max, 0)) * max(
        0.0, span_overlap(box.min, box.max, other.min, other.max, 1)
    )
    return inside / plan if plan > 0 else 0.0


def support_height(
    boxes: list[Box], centre, bottom: float, ground: float, categories: tuple[str, ...], skip: set[int]
) -> float:
    """The height a box whose plan centre is `centre` and whose bottom is `bottom` stands on: the
    highest top, at most GROUND_TOLERANCE_M above that bottom, of the boxes of `categories` (not
    in `skip`) whose plan holds the centre, or the ground."""
    tops = [
        float(b.max[2])
        for j, b in enumerate(boxes)
        if j not in skip
        and b.category in categories
        and np.all(b.min[:2] <= centre[:2])
        and np.all(centre[:2] <= b.max[:2])
        and b.max[2] <= bottom + GROUND_TOLERANCE_M
    ]
    return max([ground, *tops])


def roof_plans_in(boxes: list[Box], removed: AbstractSet[int] = frozenset()) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(b.min, b.max) for i, b in enumerate(boxes) if b is not None and b.category == "roof" and i not in removed]


def is_inner(walls: Walls, k: int, live: list[int], roofs: list[tuple[np.ndarray, np.ndarray]]) -> bool:
    """Whether wall k stands inside the building: at more than half of INNER_SAMPLES points along
    it, at its first storey's mid height, another wall overlapping that point stands on each
    side of it along its normal, with a roof over the space between on both sides where the
    layout has a roof. (A courtyard's walls, and a U's in its notch, have walls beyond them
    across open sky; with no roof at all the walls alone decide, so that leaving the roof out
    never hides nothing.)"""
    lo, hi = walls.lo[k], walls.hi[k]
    normal = normal_axis(lo, hi)
    along = 1 - normal
    z = lo[2] + min(hi[2] - lo[2], 2 * MIN_STOREY_M) / 2
    inside = 0
    for t in np.linspace(lo[along], hi[along], INNER_SAMPLES + 2)[1:-1]:
        below, above = -np.inf, np.inf  # the nearest wall face on each side
        for j in live:
            j_lo, j_hi = walls.lo[j], walls.hi[j]
            if j != k and j_lo[along] <= t <= j_hi[along] and j_lo[2] <= z <= j_hi[2]:
                if j_hi[normal] <= lo[normal] + MOVED_M:
                    below = max(below, float(j_hi[normal]))
                elif j_lo[normal] >= hi[normal] - MOVED_M:
                    above = min(above, float(j_lo[normal]))
        if np.isfinite(below) and np.isfinite(above):
            middles = ((below + lo[normal]) / 2, (hi[normal] + above) / 2)
            inside += not roofs or all(
                any(r_lo[along] <= t <= r_hi[along] and r_lo[normal] <= m <= r_hi[normal] for r_lo, r_hi in roofs)
                for m in middles
            )
    return inside > INNER_SAMPLES / 2


def host_wall(opening: Box, walls: Walls, live: list[int]) -> tuple[int | None, float]:
    """The wall slot an opening attaches to (the nearest within OPENING_TOLERANCE_M, nearest
    slab first among those it touches), and its distance to the nearest wall."""
    lo, hi = opening.min, opening.max
    ranked = []
    for k in live:
        w_lo, w_hi = walls.lo[k], walls.hi[k]
        axis = normal_axis(w_lo, w_hi)
        off_slab = abs((lo[axis] + hi[axis]) / 2 - (w_lo[axis] + w_hi[axis]) / 2)
        ranked.append((box_gap(lo, hi, w_lo, w_hi), off_slab, k))
    if not ranked:
        return None, np.inf
    gap, _, k = min(ranked)
    return (k if gap <= OPENING_TOLERANCE_M else None), gap
