"""Step 4's roofs (the package docstring states each rule): seated on their walls, raised where
walls pierce them, widened over walls just beyond their edge, trimmed to their eaves, their open
edges stood on facades, and bare wings roofed.
"""

from __future__ import annotations

import numpy as np

from bb_usd.attachment.geometry import (
    Walls,
    append_wall,
    box_gap,
    host_wall,
    normal_axis,
    plan_share,
    span_overlap,
    under_roofs,
)
from bb_usd.attachment.tolerances import (
    CARRIED_M,
    CORNER_MET_M,
    DUPLICATE_SHARE,
    EAVES_M,
    EDGE_STEP_M,
    FACADE_SEARCH_M,
    GROUND_TOLERANCE_M,
    MIN_STOREY_M,
    MIN_WALL_LENGTH_M,
    MOVED_M,
    PARAPET_M,
    PILLAR_SPAN_M,
    PORCH_ROOF_M,
    ROOF_EDGE_REACH_M,
    ROOF_INSIDE_SHARE,
    ROOF_TOLERANCE_M,
    SHARED_EDGE_M,
    WALL_M,
)
from bb_usd.layout import OPENINGS, Box
from bb_usd.rules import ATTACH_TARGETS


def _capped_by_terrace(k: int, boxes: list[Box], walls: Walls, live: list[int]) -> bool:
    """Whether wall k is a terrace's parapet: a floor slab along at least half its length tops
    out within PARAPET_M below its top, and another wall stands on that slab."""
    lo, hi = walls.lo[k], walls.hi[k]
    along = 1 - normal_axis(lo, hi)
    for slab in (b for b in boxes if b.category == "floor"):
        if not (
            hi[2] - PARAPET_M <= slab.max[2] <= hi[2]
            and span_overlap(lo, hi, slab.min, slab.max, along) >= DUPLICATE_SHARE * (hi[along] - lo[along])
        ):
            continue
        if any(
            j != k
            and abs(walls.lo[j][2] - slab.max[2]) <= GROUND_TOLERANCE_M
            and span_overlap(walls.lo[j], walls.hi[j], slab.min, slab.max, 0) > 0
            and span_overlap(walls.lo[j], walls.hi[j], slab.min, slab.max, 1) > 0
            for j in live
        ):
            return True
    return False


def reach_roofs_over_walls(boxes: list[Box], walls: Walls, live: list[int], fixed: frozenset[int]) -> int:
    """Widen every roof, in place, over the walls that stand just beyond its edge under no roof
    and are no terrace's parapet; returns how many roofs widened."""
    roofs = [i for i, b in enumerate(boxes) if b.category == "roof"]
    plans = [(boxes[i].min, boxes[i].max) for i in roofs]
    widened = 0
    for i in roofs:
        if i in fixed:
            continue
        lo, hi = boxes[i].min.astype(float), boxes[i].max.astype(float)
        for k in live:
            normal = normal_axis(walls.lo[k], walls.hi[k])
            along = 1 - normal
            w_lo, w_hi = walls.lo[k], walls.hi[k]
            if span_overlap(w_lo, w_hi, lo, hi, along) < DUPLICATE_SHARE * (w_hi[along] - w_lo[along]) or under_roofs(
                w_lo, w_hi, normal, plans
            ):
                continue
            beyond = max(w_lo[normal] - hi[normal], lo[normal] - w_hi[normal])  # from its inner face
            if not CORNER_MET_M < beyond <= ROOF_TOLERANCE_M or _capped_by_terrace(k, boxes, walls, live):
                continue
            if w_lo[normal] > hi[normal]:
                hi[normal] = w_hi[normal]
            else:
                lo[normal] = w_lo[normal]
        if not (np.allclose(lo, boxes[i].min) and np.allclose(hi, boxes[i].max)):
            boxes[i] = Box.from_bounds("roof", lo, hi)
            widened += 1
    return widened


def trim_roofs_to_eaves(boxes: list[Box], walls: Walls, live: list[int], fixed: frozenset[int]) -> int:
    """Trim every roof, in place, to EAVES_M beyond the plan of the walls and pillars that carry
    it (those whose plan touches its own, to CORNER_MET_M, and whose bottom is below its base);
    returns how many were trimmed. A roof that nothing carries is left as it is."""
    trimmed = 0
    carriers = roof_carriers(boxes, walls, live)
    for i, roof in enumerate(boxes):
        if roof.category != "roof" or i in fixed:
            continue
        lo, hi = roof.min.astype(float), roof.max.astype(float)
        under = [
            (c_lo, c_hi)
            for c_lo, c_hi in carriers
            if c_lo[2] <= lo[2] + CORNER_MET_M
            and span_overlap(lo, hi, c_lo, c_hi, 0) >= -CORNER_MET_M
            and span_overlap(lo, hi, c_lo, c_hi, 1) >= -CORNER_MET_M
        ]
        if not under:
            continue
        eaves_lo = np.min([c_lo[:2] for c_lo, _ in under], axis=0) - EAVES_M
        eaves_hi = np.max([c_hi[:2] for _, c_hi in under], axis=0) + EAVES_M
        if np.all(lo[:2] >= eaves_lo - MOVED_M) and np.all(hi[:2] <= eaves_hi + MOVED_M):
            continue  # within its eaves, to float32 rounding
        lo[:2], hi[:2] = np.maximum(lo[:2], eaves_lo), np.minimum(hi[:2], eaves_hi)
        boxes[i] = Box.from_bounds("roof", lo, hi)
        trimmed += 1
    return trimmed


def _edge_runs(covered: np.ndarray, ts: np.ndarray) -> list[tuple[float, float]]:
    """The stretches (from, to) of the sample positions `ts` that `covered` leaves uncovered."""
    runs, start = [], None
    for t, hit in zip(ts, covered):
        if not hit and start is None:
            start = t
        elif hit and start is not None:
            runs.append((start, t))
            start = None
    if start is not None:
        runs.append((start, float(ts[-1])))
    return [(a, b) for a, b in runs if b - a >= MIN_WALL_LENGTH_M]


def _carried_by(boxes: list[Box], k: int, walls: Walls, live: list[int], side: int) -> list[int]:
    """What moves with wall slot k when it moves out to its facade on `side` (0 low, 1 high): the
    doors and windows that attach to it, and what hangs on its outer face (a balcony, awning,
    pipe or accessory within CARRIED_M of it, beyond its centre line, and the railings on such
    a balcony)."""
    lo, hi = walls.lo[k], walls.hi[k]
    normal = normal_axis(lo, hi)
    middle = (lo[normal] + hi[normal]) / 2
    carried = []
    for i, b in enumerate(boxes):
        if b is None:
            continue
        if b.category in OPENINGS:
            if host_wall(b, walls, live)[0] == k:
                carried.append(i)
        elif (
            "wall" in ATTACH_TARGETS.get(b.category, ())
            and box_gap(b.min, b.max, lo, hi) <= CARRIED_M
            and (b.center[normal] > middle if side == 1 else b.center[normal] < middle)
        ):
            carried.append(i)
    balconies = [boxes[i] for i in carried if boxes[i].category == "balcony"]
    carried += [
        i
        for i, b in enumerate(boxes)
        if b is not None
        and b.category == "railing"
        and any(box_gap(b.min, b.max, c.min, c.max) <= CORNER_MET_M for c in balconies)
    ]
    return carried


def _facade_walls(
    walls: Walls, under: list[int], lo: np.ndarray, hi: np.ndarray, normal: int, side: int, reach: float
) -> list[int]:
    """The walls of `under` facing along `normal` whose outer face lies from ROOF_EDGE_REACH_M
    outside the roof lo..hi's edge on `side` (0 low, 1 high) to `reach` inside it."""
    edge = (lo if side == 0 else hi)[normal]
    return [
        k
        for k in under
        if normal_axis(walls.lo[k], walls.hi[k]) == normal
        and -ROOF_EDGE_REACH_M <= _inset(walls, k, normal, side, edge) <= reach
    ]


def _inset(walls: Walls, k: int, normal: int, side: int, edge: float) -> float:
    """How far wall slot k's outer face on `side` lies inside a roof edge at `edge`."""
    return float((walls.lo[k][normal] - edge) if side == 0 else (edge - walls.hi[k][normal]))


def _roof_eaves(walls: Walls, under: list[int], lo: np.ndarray, hi: np.ndarray) -> dict[tuple[int, int], float]:
    """{(normal, side): how far the roof lo..hi reaches beyond the outer face of the walls along
    that edge (their median; negative where it sits inside a parapet)}, for the edges with walls."""
    eaves = {}
    for normal in (0, 1):
        for side in (0, 1):
            edge = (lo if side == 0 else hi)[normal]
            insets = [
                _inset(walls, k, normal, side, edge)
                for k in _facade_walls(walls, under, lo, hi, normal, side, ROOF_EDGE_REACH_M)
            ]
            if insets:
                eaves[normal, side] = float(np.median(insets))
    return eaves


def _move_wall_out(
    boxes: list[Box], walls: Walls, live: list[int], k: int, side: int, line: float, fixed: frozenset[int]
) -> bool:
    """Move wall slot k along its normal until its outer face on `side` lies on `line`, with what
    it carries; False where it, or something it carries, is fixed, or it is already there."""
    normal = normal_axis(walls.lo[k], walls.hi[k])
    shift = line - (walls.lo[k] if side == 0 else walls.hi[k])[normal]
    carried = _carried_by(boxes, k, walls, live, side)
    if walls.fixed[k] or abs(shift) <= CORNER_MET_M or fixed & set(carried):
        return False
    for i in carried:
        centre = np.asarray(boxes[i].center, dtype=float)
        centre[normal] += shift
        boxes[i] = Box(category=boxes[i].category, center=tuple(centre.tolist()), size=boxes[i].size)
    walls.lo[k][normal] += shift
    walls.hi[k][normal] += shift
    return True


def close_roof_edges(
    boxes: list[Box], walls: Walls, live: list[int], fixed: frozenset[int] = frozenset()
) -> tuple[int, list[tuple[int, int]]]:
    """Stand a facade under every open stretch of a roof's edge, in place. Returns how many walls
    moved or lengthened and, per wall added, (its slot, the roof's index in `boxes`); added slots
    are appended to `walls`, with index None until placed."""
    roofs = [i for i, b in enumerate(boxes) if b is not None and b.category == "roof"]
    pillars = [(b.min, b.max, PILLAR_SPAN_M) for b in boxes if b is not None and b.category == "pillar"]
    changed, added = 0, []
    for r in roofs:
        lo, hi = boxes[r].min.astype(float), boxes[r].max.astype(float)
        under = [
            k
            for k in live
            if walls.lo[k][2] < lo[2]
            and walls.hi[k][2] >= lo[2] - ROOF_TOLERANCE_M
            and min(span_overlap(walls.lo[k], walls.hi[k], lo, hi, axis) for axis in (0, 1)) >= -ROOF_EDGE_REACH_M
        ]
        eaves = _roof_eaves(walls, under, lo, hi)
        if len(under) < 2 or not eaves:
            continue  # a porch's roof, or a roof on nothing
        usual = float(np.median(list(eaves.values())))
        beside = pillars + [(boxes[o].min, boxes[o].max, SHARED_EDGE_M) for o in roofs if o != r]
        for normal, side in ((0, 0), (0, 1), (1, 0), (1, 1)):
            along = 1 - normal
            start = lo[along] + eaves.get((along, 0), usual)
            stop = hi[along] - eaves.get((along, 1), usual)
            if stop - start < MIN_WALL_LENGTH_M:
                continue
            ts = np.linspace(start, stop, max(2, int(np.ceil((stop - start) / EDGE_STEP_M)) + 1))
            edge = (lo if side == 0 else hi)[normal]
            line = edge + eaves.get((normal, side), usual) * (1 if side == 0 else -1)  # the facade's outer face
            points = np.zeros((len(ts), 2))
            points[:, normal], points[:, along] = edge, ts

            def open_runs() -> list[tuple[float, float]]:
                hit = np.zeros(len(ts), dtype=bool)
                for k in _facade_walls(walls, under, lo, hi, normal, side, ROOF_EDGE_REACH_M):
                    hit |= (ts >= walls.lo[k][along] - ROOF_EDGE_REACH_M) & (
                        ts <= walls.hi[k][along] + ROOF_EDGE_REACH_M
                    )
                for b_lo, b_hi, grow in beside:
                    hit |= np.all((points >= b_lo[:2] - grow) & (points <= b_hi[:2] + grow), axis=1)
                return _edge_runs(hit, ts)

            if not open_runs():
                continue
            set_back = _facade_walls(walls, under, lo, hi, normal, side, FACADE_SEARCH_M)
            changed += sum(_move_wall_out(boxes, walls, live, k, side, line, fixed) for k in set_back)
            thickness = (
                float(np.median([walls.hi[k][normal] - walls.lo[k][normal] for k in set_back])) if set_back else WALL_M
            )
            for run_lo, run_hi in open_runs():
                run_lo = start if run_lo - start < ROOF_EDGE_REACH_M else run_lo
                run_hi = stop if stop - run_hi < ROOF_EDGE_REACH_M else run_hi
                facade = [
                    k
                    for k in _facade_walls(walls, under, lo, hi, normal, side, ROOF_EDGE_REACH_M)
                    if not walls.fixed[k]
                ]
                before = [k for k in facade if abs(walls.hi[k][along] - run_lo) <= 2 * ROOF_EDGE_REACH_M]
                after = [k for k in facade if abs(walls.lo[k][along] - run_hi) <= 2 * ROOF_EDGE_REACH_M]
                if before:
                    walls.hi[before[0]][along] = run_hi
                    changed += 1
                elif after:
                    walls.lo[after[0]][along] = run_lo
                    changed += 1
                elif lo[2] - min(walls.lo[k][2] for k in under) >= MIN_STOREY_M:
                    w_lo, w_hi = np.zeros(3), np.zeros(3)
                    w_lo[along], w_hi[along] = run_lo, run_hi
                    w_lo[normal], w_hi[normal] = (line, line + thickness) if side == 0 else (line - thickness, line)
                    w_lo[2], w_hi[2] = min(walls.lo[k][2] for k in under), lo[2]
                    added.append((append_wall(walls, w_lo, w_hi), r))
                    under.append(added[-1][0])
    return changed, added


def roof_bare_wings(boxes: list[Box], walls: Walls, live: list[int]) -> list[tuple[Box, list[int]]]:
    """(roof to add, the wall slots it covers) for each group of two or more walls that touch one
    another (to CARRIED_M) and stand under no roof (nor are a terrace's parapet), in a layout
    with a roof: a flat roof PORCH_ROOF_M thick over the rectangle of their plans, at the
    highest of their tops."""
    roofs = [(b.min, b.max) for b in boxes if b is not None and b.category == "roof"]
    if not roofs:
        return []  # a layout with no roof at all (a user's shell) gets none
    bare = [
        k
        for k in live
        if not under_roofs(walls.lo[k], walls.hi[k], normal_axis(walls.lo[k], walls.hi[k]), roofs)
        and not _capped_by_terrace(k, boxes, walls, live)
    ]
    groups: list[list[int]] = []
    for k in bare:
        touching = [
            g
            for g in groups
            if any(box_gap(walls.lo[k], walls.hi[k], walls.lo[j], walls.hi[j]) <= CARRIED_M for j in g)
        ]
        merged = [k] + [j for g in touching for j in g]
        groups = [g for g in groups if g not in touching] + [merged]
    out: list[tuple[Box, list[int]]] = []
    for group in (g for g in groups if len(g) >= 2):
        lo = np.min([walls.lo[k] for k in group], axis=0)
        hi = np.max([walls.hi[k] for k in group], axis=0)
        lo[2], hi[2] = hi[2], hi[2] + PORCH_ROOF_M
        roof = Box.from_bounds("roof", lo, hi)
        if all(
            plan_share(roof, other) <= ROOF_INSIDE_SHARE and plan_share(other, roof) <= ROOF_INSIDE_SHARE
            for other in [*(Box.from_bounds("roof", r_lo, r_hi) for r_lo, r_hi in roofs), *(r for r, _ in out)]
        ):
            out.append((roof, sorted(group)))  # no roof it adds stands within another, nor one within it
    return out


def roof_carriers(boxes: list[Box], walls: Walls, live: list[int]) -> list[tuple[np.ndarray, np.ndarray]]:
    """What a roof rests on: the walls and porch pillars."""
    return [(walls.lo[k], walls.hi[k]) for k in live] + [(b.min, b.max) for b in boxes if b.category == "pillar"]


def highest_under(roof: Box, carriers: list[tuple[np.ndarray, np.ndarray]]) -> float | None:
    """The highest top of the carriers under a roof; boxes that only touch its edge in plan are
    not under it."""
    lo, hi = roof.min, roof.max
    under = [
        float(c_hi[2])
        for c_lo, c_hi in carriers
        if span_overlap(lo, hi, c_lo, c_hi, 0) > CORNER_MET_M and span_overlap(lo, hi, c_lo, c_hi, 1) > CORNER_MET_M
    ]
    return max(under) if under else None


def seat_roofs(boxes: list[Box], walls: Walls, live: list[int], fixed: frozenset[int] = frozenset()) -> int:
    """Seat roofs on the highest wall (or porch pillar) under them, in place: a hovering roof comes
    down, one that walls pierce goes up. Returns how many moved."""
    carriers = roof_carriers(boxes, walls, live)
    seated = 0
    for i, roof in enumerate(boxes):
        if roof.category != "roof" or i in fixed:
            continue
        top = highest_under(roof, carriers)
        if top is None:
            continue
        drop = float(roof.min[2]) - top
        if CORNER_MET_M < abs(drop) <= ROOF_TOLERANCE_M:
            shift = np.array([0.0, 0.0, -drop])
            boxes[i] = Box.from_bounds("roof", roof.min + shift, roof.max + shift)
            seated += 1
    return seated


def lift_pierced_roofs(boxes: list[Box], walls: Walls, live: list[int], fixed: frozenset[int]) -> int:
    """Raise each roof, not fixed, that walls under its plan (`under_roofs`, not grown) pierce by more
    than seating reaches: walls that start below its base and stand more than ROOF_TOLERANCE_M
    above it. It goes onto their highest top. Returns how many moved."""
    lifted = 0
    for i, roof in enumerate(boxes):
        if roof.category != "roof" or i in fixed:
            continue
        plan = [(roof.min, roof.max)]
        tops = [
            float(walls.hi[k][2])
            for k in live
            if walls.lo[k][2] < roof.min[2]
            and walls.hi[k][2] > roof.max[2]
            and under_roofs(walls.lo[k], walls.hi[k], normal_axis(walls.lo[k], walls.hi[k]), plan, grow=0.0)
        ]
        if tops and max(tops) - float(roof.min[2]) > ROOF_TOLERANCE_M:
            shift = np.array([0.0, 0.0, max(tops) - float(roof.min[2])])
            boxes[i] = Box.from_bounds("roof", roof.min + shift, roof.max + shift)
            lifted += 1
    return lifted
