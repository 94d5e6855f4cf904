"""Step 8's pillars and porch roofs, and step 10 (the package docstring states each rule):
attachables moved against what carries them, balconies seated flush on their wall and thinned,
railings fitted to their balcony or added where one has none.
"""

from __future__ import annotations

import numpy as np

from bb_usd.attachment.geometry import Walls, box_gap, box_iou, normal_axis, span_overlap, support_height
from bb_usd.attachment.tolerances import (
    ATTACHABLE_TOLERANCE_M,
    BALCONY_M,
    BALCONY_MOST_M,
    CORNER_MET_M,
    DUPLICATE_IOU,
    GROUND_TOLERANCE_M,
    MOVED_M,
    PILLAR_REACH_M,
    PORCH_CLEAR_M,
    PORCH_DEPTH_M,
    PORCH_ROOF_M,
    RAILING_HEIGHT_M,
    UNDER_ROOF_M,
)
from bb_usd.layout import Box
from bb_usd.rules import ATTACH_TARGETS


def _shift_with_railings(boxes: list[Box], i: int, move: np.ndarray, fixed: frozenset[int], removed: set[int]) -> None:
    """In place: box i moved by `move`, with the railings (not fixed) that touch it."""
    carried = [
        j
        for j, r in enumerate(boxes)
        if r.category == "railing"
        and j not in fixed
        and j not in removed
        and box_gap(r.min, r.max, boxes[i].min, boxes[i].max) <= CORNER_MET_M
    ]
    for j in [i, *carried]:
        boxes[j] = Box.from_bounds(boxes[j].category, boxes[j].min + move, boxes[j].max + move)


def seat_pillars(
    boxes: list[Box], fixed: frozenset[int], removed: set[int], ground: float
) -> tuple[int, list[tuple[int, str]]]:
    """In place: each pillar, not fixed, whose top lies within PILLAR_REACH_M of the base of a roof
    over it (its plan centre under the roof's plan grown by UNDER_ROOF_M; the roof whose base is
    nearest its top) is stretched or cut to that base, the roof's plan grows over it, and a
    pillar hovering above the ground is lowered onto the highest floor or stair top under it, or
    the ground. Returns how many pillars changed, and (pillar to drop, why) for the others:
    under no roof, or with every roof over it too far to carry. Under a fixed roof (a first
    pass's, in the second), the pillar moves in under its plan instead."""
    roofs = [i for i, b in enumerate(boxes) if b.category == "roof" and i not in removed]
    seated, out = 0, []
    for i, pillar in enumerate(boxes):
        if pillar.category != "pillar" or i in fixed or i in removed:
            continue
        over = [
            j
            for j in roofs
            if np.all(boxes[j].min[:2] - UNDER_ROOF_M <= pillar.center[:2])
            and np.all(pillar.center[:2] <= boxes[j].max[:2] + UNDER_ROOF_M)
        ]
        if not over:
            out.append((i, "under no roof"))
            continue
        j = min(over, key=lambda j: abs(float(boxes[j].min[2] - pillar.max[2])))
        gap = float(boxes[j].min[2] - pillar.max[2])
        if abs(gap) > PILLAR_REACH_M or pillar.max[2] + gap <= pillar.min[2]:
            out.append(
                (
                    i,
                    f"carries no roof: the nearest roof over it starts {abs(gap):.1f} m "
                    f"{'above' if gap > 0 else 'below'} its top",
                )
            )
            continue
        lo, hi = pillar.min.astype(float), pillar.max.astype(float)
        hi[2] += gap
        if j in fixed:  # a held roof cannot grow over it: it steps in under the roof
            move = _into_plan(pillar, boxes[j])
            lo, hi = lo + move, hi + move
        standing_on = support_height(boxes, pillar.center, float(lo[2]), ground, ("floor", "stair"), set())
        if lo[2] - standing_on > GROUND_TOLERANCE_M:
            lo[2] = standing_on
        if not (np.allclose(lo, pillar.min, atol=CORNER_MET_M) and np.allclose(hi, pillar.max, atol=CORNER_MET_M)):
            boxes[i] = Box.from_bounds("pillar", lo, hi)
            seated += 1
        roof = boxes[j]
        if j not in fixed and (
            np.any(lo[:2] < roof.min[:2] - CORNER_MET_M) or np.any(hi[:2] > roof.max[:2] + CORNER_MET_M)
        ):
            r_lo, r_hi = roof.min.astype(float), roof.max.astype(float)
            r_lo[:2], r_hi[:2] = np.minimum(r_lo[:2], lo[:2]), np.maximum(r_hi[:2], hi[:2])
            boxes[j] = Box.from_bounds("roof", r_lo, r_hi)
    return seated, out


def porch_roofs(
    boxes: list[Box], walls: Walls, live: list[int], pillars: list[int]
) -> list[tuple[Box, list[int], int]]:
    """In place, for `pillars` that carry no roof: (porch roof to add, the pillars it rests on,
    the wall it abuts) for each group of at least two standing in front of one wall's outer
    face (centre along the wall within its length, far face at most PORCH_DEPTH_M out). The roof
    reaches from that face over the pillars, PORCH_ROOF_M thick, at their median top, which
    each pillar is stretched or cut to; a pillar starting less than PORCH_CLEAR_M under that top
    leaves the group, and a group left with fewer than two is left alone."""
    fronts: dict[tuple[int, bool], list[int]] = {}
    for i in pillars:
        pillar, reaches = boxes[i], []
        for k in live:
            normal = normal_axis(walls.lo[k], walls.hi[k])
            if not walls.lo[k][1 - normal] <= pillar.center[1 - normal] <= walls.hi[k][1 - normal]:
                continue
            if pillar.min[normal] >= walls.hi[k][normal] - MOVED_M:
                reaches.append((float(pillar.max[normal] - walls.hi[k][normal]), k, True))
            elif pillar.max[normal] <= walls.lo[k][normal] + MOVED_M:
                reaches.append((float(walls.lo[k][normal] - pillar.min[normal]), k, False))
        reach, k, outward = min(reaches, default=(np.inf, -1, True))
        if reach <= PORCH_DEPTH_M:
            fronts.setdefault((k, outward), []).append(i)
    out = []
    for (k, outward), group in fronts.items():
        if len(group) < 2:
            continue
        normal = normal_axis(walls.lo[k], walls.hi[k])
        along = 1 - normal
        top = float(np.median([boxes[i].max[2] for i in group]))
        # A pillar starting within PORCH_CLEAR_M under the roof's base (one drawn high up) would
        # be cut to nothing: it is left out, to be dropped with the others that carry nothing.
        group = [i for i in group if top - float(boxes[i].min[2]) >= PORCH_CLEAR_M]
        if len(group) < 2:
            continue
        for i in group:
            hi = boxes[i].max.astype(float)
            hi[2] = top
            boxes[i] = Box.from_bounds("pillar", boxes[i].min, hi)
        lo, hi = np.zeros(3), np.zeros(3)
        lo[along] = min(float(boxes[i].min[along]) for i in group)
        hi[along] = max(float(boxes[i].max[along]) for i in group)
        if outward:
            lo[normal], hi[normal] = walls.hi[k][normal], max(float(boxes[i].max[normal]) for i in group)
        else:
            lo[normal], hi[normal] = min(float(boxes[i].min[normal]) for i in group), walls.lo[k][normal]
        lo[2], hi[2] = top, top + PORCH_ROOF_M
        out.append((Box.from_bounds("roof", lo, hi), sorted(group), k))
    return out


def _touching_move(box: Box, target: Box) -> np.ndarray:
    """The shortest move, axis by axis, that brings `box` against `target` (zero where they
    already overlap along an axis)."""
    below, above = target.min - box.max, target.max - box.min
    return np.where(below > 0, below, np.where(above < 0, above, 0.0))


def _into_plan(box: Box, target: Box, axes: tuple[int, ...] = (0, 1)) -> np.ndarray:
    """The move along `axes` (horizontal by default) that puts `box` inside `target`, on each
    axis where it fits."""
    move = np.zeros(3)
    for axis in axes:
        if box.size[axis] <= target.size[axis]:
            move[axis] = max(0.0, target.min[axis] - box.min[axis]) + min(0.0, target.max[axis] - box.max[axis])
    return move


def attach_attachables(boxes: list[Box], fixed: frozenset[int], removed: set[int]) -> tuple[int, list[tuple[int, str]]]:
    """Every attachable box (ATTACH_TARGETS), not fixed, that touches none of its targets (to
    CORNER_MET_M) is moved, in place, against the nearest target within ATTACHABLE_TOLERANCE_M
    of the first category, in its order of preference, that has one; a chimney moves on into
    its roof's plan, and a balcony takes its railings along. Returns how many moved, and
    (index, why) for each with no target that near."""
    moved, unattached = 0, []
    for category, names in ATTACH_TARGETS.items():  # balconies before the railings they carry
        for i, box in enumerate(boxes):
            if box.category != category or i in fixed or i in removed:
                continue
            targets = [j for j, t in enumerate(boxes) if t.category in names and j not in removed and j != i]
            gaps = [box_gap(box.min, box.max, boxes[j].min, boxes[j].max) for j in targets]
            if gaps and min(gaps) <= CORNER_MET_M:
                continue
            if not gaps or min(gaps) > ATTACHABLE_TOLERANCE_M:
                where = " or ".join(names)
                unattached.append(
                    (i, f"no {where} in the layout" if not gaps else f"{min(gaps):.1f} m from the nearest {where}")
                )
                continue
            # The first category in order of preference with one that near: a downpipe goes to
            # its wall, not to the eaves above it.
            within = {j: gap for j, gap in zip(targets, gaps) if gap <= ATTACHABLE_TOLERANCE_M}
            preferred = next(name for name in names if any(boxes[j].category == name for j in within))
            target = boxes[min((j for j in within if boxes[j].category == preferred), key=lambda j: within[j])]
            move = _touching_move(box, target)
            if category == "chimney":
                move += _into_plan(Box.from_bounds(category, box.min + move, box.max + move), target)
            if category == "balcony":
                _shift_with_railings(boxes, i, move, fixed, removed)
            else:
                boxes[i] = Box.from_bounds(category, box.min + move, box.max + move)
            moved += 1
    return moved, unattached


def _walled_in(walls: list[Box], wall: Box, side: int, box: Box) -> bool:
    """Whether another wall parallel to `wall` stands on its `side` (+1 or -1 along its normal)
    across `box`'s span along it and height: that side of the wall is inside the building."""
    normal = normal_axis(wall.min, wall.max)
    return any(
        w is not wall
        and normal_axis(w.min, w.max) == normal
        and (w.min[normal] >= wall.max[normal] - MOVED_M if side > 0 else w.max[normal] <= wall.min[normal] + MOVED_M)
        and span_overlap(box.min, box.max, w.min, w.max, 1 - normal) > 0
        and span_overlap(box.min, box.max, w.min, w.max, 2) > 0
        for w in walls
    )


def seat_balconies_on_faces(boxes: list[Box], fixed: frozenset[int], removed: set[int]) -> int:
    """In place: each balcony, not fixed, on a wall (touching it, to CORNER_MET_M, along its
    length; the wall it runs along furthest) comes out of the wall's slab to stand flush on its
    face, on the side its centre lies, or on the other where that side is inside the building
    (`_walled_in`) and the other is not, and slides along the face to lie within it (centred on
    it where it is wider), the railings on it along. Returns how many moved. The grammar's
    balconies all stand flush on the outer face of their wall, within it (400 buildings); the
    model sinks some into the wall or hangs them inside the building, and the shortest move onto
    a wall can leave one past its end."""
    walls = [b for j, b in enumerate(boxes) if b.category == "wall" and j not in removed]
    moved = 0
    for i, balcony in enumerate(boxes):
        if balcony.category != "balcony" or i in fixed or i in removed:
            continue
        runs = [
            (span_overlap(balcony.min, balcony.max, w.min, w.max, 1 - normal_axis(w.min, w.max)), j)
            for j, w in enumerate(walls)
            if box_gap(balcony.min, balcony.max, w.min, w.max) <= CORNER_MET_M
        ]
        runs = [(run, j) for run, j in runs if run > 0]
        if not runs:
            continue
        wall = walls[max(runs)[1]]
        normal = normal_axis(wall.min, wall.max)
        along = 1 - normal
        move = _into_plan(balcony, wall, (along,))
        if balcony.size[along] > wall.size[along]:
            move[along] = wall.center[along] - balcony.center[along]
        side = 1 if balcony.center[normal] >= wall.center[normal] else -1
        if _walled_in(walls, wall, side, balcony) and not _walled_in(walls, wall, -side, balcony):
            side = -side  # it hung inside the building: out onto the facade
        if side > 0:
            move[normal] = wall.max[normal] - balcony.min[normal]
        else:
            move[normal] = wall.min[normal] - balcony.max[normal]
        if side * move[normal] < 0:  # standing off the face is the attach step's, not this one's
            move[normal] = 0.0
        if np.all(np.abs(move) <= MOVED_M):
            continue
        _shift_with_railings(boxes, i, move, fixed, removed)
        moved += 1
    return moved


def fit_railings(boxes: list[Box], fixed: frozenset[int], removed: set[int]) -> int:
    """In place: each railing, not fixed, whose nearest balcony lies within CORNER_MET_M takes
    that balcony's plan and stands on its top, its height clamped into RAILING_HEIGHT_M.
    Returns how many changed. Every one of the grammar's 331 railings (400 buildings) is its
    balcony's plan, standing on it; the model draws them askew and deep, which the railing
    asset builds as a dark shelf beside the balcony."""
    balconies = [b for j, b in enumerate(boxes) if b.category == "balcony" and j not in removed]
    fitted = 0
    for i, railing in enumerate(boxes):
        if railing.category != "railing" or i in fixed or i in removed or not balconies:
            continue
        balcony = min(balconies, key=lambda b: box_gap(railing.min, railing.max, b.min, b.max))
        if box_gap(railing.min, railing.max, balcony.min, balcony.max) > CORNER_MET_M:
            continue
        lo, hi = balcony.min.astype(float).copy(), balcony.max.astype(float).copy()
        lo[2] = hi[2]
        hi[2] = lo[2] + float(np.clip(railing.size[2], *RAILING_HEIGHT_M))
        if not (np.allclose(lo, railing.min, atol=MOVED_M) and np.allclose(hi, railing.max, atol=MOVED_M)):
            boxes[i] = Box.from_bounds("railing", lo, hi)
            fitted += 1
    return fitted


def thin_balconies(boxes: list[Box], fixed: frozenset[int], removed: set[int]) -> int:
    """In place: each balcony, not fixed, thicker than BALCONY_MOST_M keeps its top (the floor
    its door opens onto) and is BALCONY_M thick below it. Returns how many changed."""
    thinned = 0
    for i, balcony in enumerate(boxes):
        if balcony.category == "balcony" and i not in fixed and i not in removed and balcony.size[2] > BALCONY_MOST_M:
            lo, hi = balcony.min.astype(float).copy(), balcony.max.astype(float)
            lo[2] = hi[2] - BALCONY_M
            boxes[i] = Box.from_bounds("balcony", lo, hi)
            thinned += 1
    return thinned


def rail_bare_balconies(boxes: list[Box], removed: set[int]) -> list[tuple[Box, int]]:
    """(railing, balcony index) for each balcony no railing touches (to CORNER_MET_M): the
    balcony's plan on its top, as tall as the grammar's shortest railing (RAILING_HEIGHT_M),
    unless a railing already stands there (IoU above DUPLICATE_IOU)."""
    railings = [r for j, r in enumerate(boxes) if r.category == "railing" and j not in removed]
    out = []
    for i, balcony in enumerate(boxes):
        if balcony.category != "balcony" or i in removed:
            continue
        if any(box_gap(r.min, r.max, balcony.min, balcony.max) <= CORNER_MET_M for r in railings):
            continue
        lo, hi = balcony.min.astype(float).copy(), balcony.max.astype(float).copy()
        lo[2] = hi[2]
        hi[2] = lo[2] + RAILING_HEIGHT_M[0]
        railing = Box.from_bounds("railing", lo, hi)
        if not any(box_iou(railing, r) > DUPLICATE_IOU for r in railings):  # step 8 would drop it again
            out.append((railing, i))
    return out
