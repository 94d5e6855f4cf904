"""Steps 1 to 3 and the walls of step 4 (the package docstring states each rule and the
measurement behind it): walls thinned, duplicates merged, corners, open sides and open facades
under a roof closed; walls raised to their roof, lowered onto what carries them, and raised
facades brought down. Each works in place on `Walls`.
"""

from __future__ import annotations

import numpy as np

from bb_usd.attachment.geometry import Walls, append_wall, normal_axis, span_overlap, under_roofs
from bb_usd.attachment.tolerances import (
    CORNER_MET_M,
    CORNER_PASSES,
    CORNER_TOLERANCE_M,
    DUPLICATE_GAP_M,
    DUPLICATE_SHARE,
    FACADE_TOLERANCE_M,
    GROUND_TOLERANCE_M,
    MAX_WALL_M,
    PIER_M,
    SIDE_MAX_M,
    SIDE_MIN_M,
    STILTS_M,
    WALL_M,
)
from bb_usd.layout import Box


def thin_walls(walls: Walls) -> int:
    """Step 1, in place: thin every wall thicker than MAX_WALL_M; returns how many."""
    if not walls.lo:
        return 0
    thickness = [float((hi - lo)[normal_axis(lo, hi)]) for lo, hi in zip(walls.lo, walls.hi)]
    usual = [t for t in thickness if t <= MAX_WALL_M]
    target = float(np.median(usual)) if usual else WALL_M
    centre = (np.min(walls.lo, axis=0) + np.max(walls.hi, axis=0)) / 2
    thinned = 0
    for k, t in enumerate(thickness):
        if t <= MAX_WALL_M or walls.fixed[k]:
            continue
        axis = normal_axis(walls.lo[k], walls.hi[k])
        if walls.hi[k][axis] - centre[axis] >= centre[axis] - walls.lo[k][axis]:  # outer face: the high one
            walls.lo[k][axis] = walls.hi[k][axis] - target
        else:
            walls.hi[k][axis] = walls.lo[k][axis] + target
        thinned += 1
    return thinned


def merge_duplicate_walls(walls: Walls) -> dict[int, int]:
    """Merge duplicate walls in place; returns {wall slot merged away: the slot it merged into}."""
    gone: dict[int, int] = {}
    for k in range(len(walls.index)):
        if k in gone:
            continue
        for j in range(k + 1, len(walls.index)):
            if j in gone:
                continue
            a_lo, a_hi, b_lo, b_hi = walls.lo[k], walls.hi[k], walls.lo[j], walls.hi[j]
            axis = normal_axis(a_lo, a_hi)
            if axis != normal_axis(b_lo, b_hi):
                continue
            along = 1 - axis
            lower = min(a_hi[2] - a_lo[2], b_hi[2] - b_lo[2])
            shorter = min(a_hi[along] - a_lo[along], b_hi[along] - b_lo[along])
            if (
                span_overlap(a_lo, a_hi, b_lo, b_hi, axis) < -DUPLICATE_GAP_M
                or span_overlap(a_lo, a_hi, b_lo, b_hi, along) < DUPLICATE_SHARE * shorter
                or span_overlap(a_lo, a_hi, b_lo, b_hi, 2) < DUPLICATE_SHARE * lower
            ):
                continue
            if walls.fixed[k] and walls.fixed[j]:
                continue
            if walls.fixed[j]:  # a fixed wall stays as it is
                gone.update({m: j for m, into in gone.items() if into == k})
                gone[k] = j
                break
            if not walls.fixed[k]:
                thickness = max(a_hi[axis] - a_lo[axis], b_hi[axis] - b_lo[axis])
                middle = ((a_lo[axis] + a_hi[axis]) + (b_lo[axis] + b_hi[axis])) / 4
                lo, hi = np.minimum(a_lo, b_lo), np.maximum(a_hi, b_hi)
                lo[axis], hi[axis] = middle - thickness / 2, middle + thickness / 2
                walls.lo[k], walls.hi[k] = lo, hi
            gone[j] = k
    return gone


def close_corners(walls: Walls, live: list[int]) -> int:
    """Move open wall ends onto the nearest wall, until every end that can close has; returns
    the number of moves."""
    moved = 0
    for _ in range(CORNER_PASSES):
        moved_this_pass = 0
        for k in live:
            if walls.fixed[k]:
                continue
            axis = 1 - normal_axis(walls.lo[k], walls.hi[k])  # along the wall's length
            for end in (0, 1):
                if walls.end_meets(k, axis, end, CORNER_MET_M, live) is not None:
                    continue
                j = walls.end_meets(k, axis, end, CORNER_TOLERANCE_M, live, corners_only=True)
                if j is not None:
                    _close(walls, k, axis, end, j)
                    moved_this_pass += 1
        moved += moved_this_pass
        if not moved_this_pass:
            break
    return moved


def _close(walls: Walls, k: int, axis: int, end: int, j: int) -> None:
    """Move wall k's end (0 low, 1 high, along `axis`) onto wall j."""
    lo, hi = walls.lo[j], walls.hi[j]
    target = walls.close_target(axis, end, j)
    if normal_axis(lo, hi) == axis and not walls.fixed[j]:
        # The corner must lie on the other wall: lengthen it over this wall's slab.
        normal = 1 - axis
        lo[normal] = min(lo[normal], walls.lo[k][normal])
        hi[normal] = max(hi[normal], walls.hi[k][normal])
    if end == 0:
        walls.lo[k][axis] = min(target, walls.hi[k][axis] - CORNER_MET_M)
    else:
        walls.hi[k][axis] = max(target, walls.lo[k][axis] + CORNER_MET_M)


def close_open_sides(walls: Walls, live: list[int]) -> list[tuple[int, int, int]]:
    """Where two parallel walls face each other and both stand open at the same end (no wall
    meets either end there), add the missing wall across that end and bring both ends onto it.
    Returns (new wall's slot, the two walls' slots) per wall added; the new slots are appended
    to `walls`, with index None until placed."""
    added = []
    for a in list(live):
        for b in list(live):
            if b <= a or walls.fixed[a] and walls.fixed[b]:
                continue
            a_lo, a_hi, b_lo, b_hi = walls.lo[a], walls.hi[a], walls.lo[b], walls.hi[b]
            normal = normal_axis(a_lo, a_hi)
            along = 1 - normal
            shorter = min(a_hi[along] - a_lo[along], b_hi[along] - b_lo[along])
            apart = -span_overlap(a_lo, a_hi, b_lo, b_hi, normal)
            if (
                normal != normal_axis(b_lo, b_hi)
                or span_overlap(a_lo, a_hi, b_lo, b_hi, along) < DUPLICATE_SHARE * shorter
                or not SIDE_MIN_M <= apart <= SIDE_MAX_M
            ):
                continue
            for end in (0, 1):
                ends = [(walls.lo[k] if end == 0 else walls.hi[k])[along] for k in (a, b)]
                if abs(ends[0] - ends[1]) > CORNER_TOLERANCE_M or any(
                    walls.end_meets(k, along, end, CORNER_MET_M) is not None for k in (a, b)
                ):
                    continue
                thickness = float(np.mean([walls.hi[k][normal] - walls.lo[k][normal] for k in (a, b)]))
                face = min(ends) if end == 0 else max(ends)
                lo, hi = np.minimum(a_lo, b_lo).copy(), np.maximum(a_hi, b_hi).copy()
                lo[along], hi[along] = (face, face + thickness) if end == 0 else (face - thickness, face)
                hi[2] = min(a_hi[2], b_hi[2])
                for k in (a, b):
                    if not walls.fixed[k]:
                        (walls.lo[k] if end == 0 else walls.hi[k])[along] = face
                added.append((append_wall(walls, lo, hi), a, b))
    return added


def close_open_facades(
    walls: Walls, live: list[int], roofs: list[tuple[np.ndarray, np.ndarray]]
) -> tuple[int, list[tuple[int, int, int]]]:
    """Close every stretch of a plan side that stands open under a roof, in place. Returns how
    many closed and, per wall added, (its slot, the two stops' slots); added slots are appended
    to `walls`, with index None until placed."""
    if not live:
        return 0, []
    plan_lo = np.min([walls.lo[k] for k in live], axis=0)
    plan_hi = np.max([walls.hi[k] for k in live], axis=0)
    closed, added = 0, []
    for normal in (0, 1):
        along = 1 - normal
        for side, face in ((0, plan_lo[normal]), (1, plan_hi[normal])):

            def on_side(k: int) -> bool:
                outer = (walls.lo[k] if side == 0 else walls.hi[k])[normal]
                return normal_axis(walls.lo[k], walls.hi[k]) == normal and abs(outer - face) <= FACADE_TOLERANCE_M

            def reaches(k: int) -> bool:
                if normal_axis(walls.lo[k], walls.hi[k]) != along:
                    return False
                return (
                    walls.lo[k][normal] <= face + FACADE_TOLERANCE_M
                    if side == 0
                    else walls.hi[k][normal] >= face - FACADE_TOLERANCE_M
                )

            line = [k for k in live if on_side(k)]
            stops = sorted((walls.lo[k][along], walls.hi[k][along], k) for k in live if k in line or reaches(k))
            thickness = float(np.median([(walls.hi[k] - walls.lo[k])[normal] for k in line])) if line else WALL_M
            gaps, reach = [], None
            for start, end, _ in stops:
                if reach is not None and start - reach > CORNER_MET_M:
                    gaps.append((reach, start))
                reach = end if reach is None else max(reach, end)
            for gap_lo, gap_hi in gaps:
                left = [k for _, end, k in stops if abs(end - gap_lo) <= CORNER_MET_M]
                right = [k for start, _, k in stops if abs(start - gap_hi) <= CORNER_MET_M]
                if all(walls.fixed[k] for k in left + right):
                    continue
                lo, hi = np.zeros(3), np.zeros(3)  # the stretch, as the wall that would close it
                lo[along], hi[along] = gap_lo, gap_hi
                lo[normal], hi[normal] = (face, face + thickness) if side == 0 else (face - thickness, face)
                lo[2] = min(walls.lo[k][2] for k in left + right)
                hi[2] = max(walls.hi[k][2] for k in left + right)
                if not under_roofs(lo, hi, normal, roofs):
                    continue
                if extend := [k for k in left if k in line and not walls.fixed[k]]:
                    walls.hi[extend[0]][along] = gap_hi
                elif extend := [k for k in right if k in line and not walls.fixed[k]]:
                    walls.lo[extend[0]][along] = gap_lo
                else:
                    added.append((append_wall(walls, lo, hi), left[0], right[0]))
                closed += 1
    return closed, added


def raise_walls_to_roofs(walls: Walls, live: list[int], roofs: list[tuple[np.ndarray, np.ndarray]]) -> int:
    """Raise every wall under a roof whose top is below the lowest such roof's base, in place;
    returns how many."""
    raised = 0
    for k in live:
        over = under_roofs(walls.lo[k], walls.hi[k], normal_axis(walls.lo[k], walls.hi[k]), roofs)
        if walls.fixed[k] or not over:
            continue
        base = min(float(roofs[r][0][2]) for r in over)
        if walls.hi[k][2] < base - CORNER_MET_M:
            walls.hi[k][2] = base
            raised += 1
    return raised


def lower_walls_onto_supports(boxes: list[Box], walls: Walls, live: list[int], ground: float) -> int:
    """Lower every wall that stands on nothing onto the highest floor or wall top below it (or
    the ground), in place; returns how many."""
    floors = [(b.min, b.max) for b in boxes if b.category == "floor"]
    lowered = 0
    for k in live:
        lo, hi = walls.lo[k], walls.hi[k]
        if walls.fixed[k] or lo[2] - ground <= GROUND_TOLERANCE_M:
            continue
        along = 1 - normal_axis(lo, hi)
        under = [
            (t_lo, t_hi)
            for t_lo, t_hi in floors + [(walls.lo[j], walls.hi[j]) for j in live if j != k]
            if span_overlap(lo, hi, t_lo, t_hi, along) >= DUPLICATE_SHARE * (hi[along] - lo[along])
            and span_overlap(lo, hi, t_lo, t_hi, 1 - along) > 0
        ]
        if any(t_lo[2] - GROUND_TOLERANCE_M <= lo[2] <= t_hi[2] + GROUND_TOLERANCE_M for t_lo, t_hi in under):
            continue  # it stands on that, or in it
        lo[2] = max([ground, *(float(t_hi[2]) for _, t_hi in under if t_hi[2] < lo[2])])
        lowered += 1
    return lowered


def ground_raised_facades(boxes: list[Box], walls: Walls, live: list[int]) -> int:
    """In place: each wall, not fixed, on a side of the walls' plan whose bottom stands more than
    STILTS_M above the lowest wall's, with no wall or pillar under it, comes down to that bottom
    (the module docstring, step 4). Returns how many."""
    if not live:
        return 0
    lowest = min(float(walls.lo[k][2]) for k in live)
    plan_lo = np.min([walls.lo[k] for k in live], axis=0)
    plan_hi = np.max([walls.hi[k] for k in live], axis=0)
    pillars = [(b.min, b.max) for b in boxes if b is not None and b.category == "pillar"]
    lowered = 0
    for k in live:
        lo, hi = walls.lo[k], walls.hi[k]
        normal = normal_axis(lo, hi)
        along = 1 - normal
        on_side = (
            lo[normal] - plan_lo[normal] <= FACADE_TOLERANCE_M or plan_hi[normal] - hi[normal] <= FACADE_TOLERANCE_M
        )
        if walls.fixed[k] or lo[2] - lowest <= STILTS_M or not on_side:
            continue
        if any(
            p_lo[2] < lo[2] - PIER_M
            and span_overlap(lo, hi, p_lo, p_hi, normal) >= -PIER_M
            and span_overlap(lo, hi, p_lo, p_hi, along) >= DUPLICATE_SHARE * (hi[along] - lo[along])
            for p_lo, p_hi in [*((walls.lo[j], walls.hi[j]) for j in live if j != k), *pillars]
        ):
            continue
        lo[2] = lowest
        lowered += 1
    return lowered
