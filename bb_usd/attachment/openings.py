"""Doors and windows on their walls, steps 5, 6 and 9 and the first rule of step 11 (the package
docstring states each): snapped onto their wall and clear of its corners, aligned in sills,
heads and columns, kept from overlapping, brought out from behind the facade, and a row of
windows given one width.
"""

from __future__ import annotations

import numpy as np

from bb_usd.attachment.geometry import (
    Walls,
    box_gap,
    clear_of,
    in_face,
    is_inner,
    normal_axis,
    roof_plans_in,
    span_overlap,
)
from bb_usd.attachment.tolerances import (
    ALIGN_TOLERANCE_M,
    COLUMN_ACROSS_ROWS_M,
    COLUMN_TOLERANCE_M,
    COLUMN_WIDTH_RATIO,
    CORNER_REACH_M,
    MIN_OPENING_M,
    MOVED_M,
    PIER_M,
    ROW_WINDOW_MOST_M,
)
from bb_usd.layout import OPENINGS, Box
from bb_usd.rules import clusters, snap_values


def _open_face(walls: Walls, live: list[int], k: int, bottom: float, top: float) -> tuple[float, float]:
    """The span along wall k's face between the walls meeting its ends at right angles (touching
    it, standing between heights `bottom` and `top`): the part of the face a window shows in."""
    lo, hi = walls.lo[k], walls.hi[k]
    normal = normal_axis(lo, hi)
    along = 1 - normal
    middle = (lo[along] + hi[along]) / 2
    start, end = float(lo[along]), float(hi[along])
    for j in live:
        j_lo, j_hi = walls.lo[j], walls.hi[j]
        if (
            j == k
            or normal_axis(j_lo, j_hi) == normal
            or box_gap(lo, hi, j_lo, j_hi) > MOVED_M
            or min(top, j_hi[2]) <= max(bottom, j_lo[2])
        ):
            continue
        if j_lo[along] <= lo[along] + MOVED_M and j_hi[along] < middle:
            start = max(start, float(j_hi[along]))
        if j_hi[along] >= hi[along] - MOVED_M and j_lo[along] > middle:
            end = min(end, float(j_lo[along]))
    return start, end


def snap_opening(opening: Box, wall_lo: np.ndarray, wall_hi: np.ndarray) -> Box:
    """An opening moved onto a wall's slab, as deep as the wall and as wide as its larger plan
    extent, grown to at least MIN_OPENING_M (wider about its centre, taller from its sill),
    clamped into its face."""
    lo, hi = opening.min.astype(float), opening.max.astype(float)
    axis = normal_axis(wall_lo, wall_hi)
    along = 1 - axis
    # The model draws an opening's two plan extents apart, and 43 % of the openings it drew for
    # 40 val prompts were deeper than wide: the width was put on the wall's normal. The depth
    # is the wall's whatever was sampled, so the larger extent is the width.
    width, centre = float(max(hi[:2] - lo[:2])), (lo[along] + hi[along]) / 2
    lo[along], hi[along] = centre - width / 2, centre + width / 2
    lo[axis], hi[axis] = wall_lo[axis], wall_hi[axis]
    least_width, least_height = MIN_OPENING_M[opening.category]
    for face_axis, least in ((along, least_width), (2, least_height)):
        sampled = hi[face_axis] - lo[face_axis]
        size = min(max(sampled, least), wall_hi[face_axis] - wall_lo[face_axis])
        grown_from = lo[face_axis] - (max(0.0, size - sampled) / 2 if face_axis != 2 else 0.0)
        start = float(np.clip(grown_from, wall_lo[face_axis], wall_hi[face_axis] - size))
        lo[face_axis], hi[face_axis] = start, start + size
    return Box.from_bounds(opening.category, lo, hi)


def clear_of_corners(opening: Box, walls: Walls, live: list[int], k: int) -> Box:
    """A snapped opening on wall k reaching more than CORNER_REACH_M past its open face
    (`_open_face`) moved into it, shortened where the face is shorter (to no less than
    MIN_OPENING_M's width); any other returned as it is."""
    start, end = _open_face(walls, live, k, float(opening.min[2]), float(opening.max[2]))
    along = 1 - normal_axis(walls.lo[k], walls.hi[k])
    lo, hi = opening.min.astype(float), opening.max.astype(float)
    if max(start - lo[along], hi[along] - end) <= CORNER_REACH_M:
        return opening
    size = max(MIN_OPENING_M[opening.category][0], min(hi[along] - lo[along], end - start))
    lo[along] = float(np.clip(lo[along], start, max(start, end - size)))
    hi[along] = lo[along] + size
    return Box.from_bounds(opening.category, lo, hi)


def align_openings(boxes: list[Box], hosts: dict[int, int], walls: Walls, fixed: frozenset[int]) -> int:
    """Step 6 in place: align sills, heads and columns of same-category openings per wall;
    returns how many openings moved. A fixed opening, or one the shared line would push out of
    its wall's face, keeps its place and holds its group's line instead."""
    groups: dict[tuple[int, str], list[int]] = {}
    for i, k in hosts.items():
        groups.setdefault((k, boxes[i].category), []).append(i)
    moved = 0
    for (k, _), members in groups.items():
        if len(members) < 2:
            continue
        w_lo, w_hi = walls.lo[k] - MOVED_M, walls.hi[k] + MOVED_M
        along = 1 - normal_axis(walls.lo[k], walls.hi[k])
        lo = {i: boxes[i].min.astype(float) for i in members}
        hi = {i: boxes[i].max.astype(float) for i in members}
        centre = {i: (lo[i][along] + hi[i][along]) / 2 for i in members}
        held = {i for i in members if i in fixed}
        while True:
            lines = [
                snap_values([feature[i] for i in members], tolerance, frozenset(feature[i] for i in held))
                for feature, tolerance in (
                    ({i: lo[i][2] for i in members}, ALIGN_TOLERANCE_M),
                    ({i: hi[i][2] for i in members}, ALIGN_TOLERANCE_M),
                    (centre, COLUMN_TOLERANCE_M),
                )
            ]
            placed = {}
            for i in members:
                new_lo, new_hi = lo[i].copy(), hi[i].copy()
                new_lo[2], new_hi[2] = lines[0][lo[i][2]], lines[1][hi[i][2]]
                shift = lines[2][centre[i]] - centre[i]
                new_lo[along] += shift
                new_hi[along] += shift
                placed[i] = (new_lo, new_hi)
            stuck = {
                i
                for i, (a, b) in placed.items()
                if i not in held and not (a[2] < b[2] and np.all(a >= w_lo) and np.all(b <= w_hi))
            }
            if not stuck:
                break
            held |= stuck
        for i, (new_lo, new_hi) in placed.items():
            if i in held or (np.allclose(new_lo, lo[i], atol=MOVED_M) and np.allclose(new_hi, hi[i], atol=MOVED_M)):
                continue
            boxes[i] = Box.from_bounds(boxes[i].category, new_lo, new_hi)
            moved += 1
    return moved


def align_columns_across_rows(boxes: list[Box], hosts: dict[int, int], walls: Walls, fixed: frozenset[int]) -> int:
    """Step 6, second part, in place: a window whose centre along its wall lies within
    COLUMN_ACROSS_ROWS_M of a column of another row's windows, of a width within
    COLUMN_WIDTH_RATIO of its own, moves onto that column where it stays PIER_M clear of its
    own row and of every other opening on the wall (a door below: moved onto it, step 9 would
    move it back, pass after pass) and inside the wall's face. Rows are taken fullest first, and their windows' centres
    are the columns; a window that does not move starts a column of its own. Returns how many
    moved."""
    by_wall: dict[int, list[int]] = {}
    for i, k in hosts.items():
        if boxes[i].category == "window":
            by_wall.setdefault(k, []).append(i)
    moved = 0
    for k, members in by_wall.items():
        along = 1 - normal_axis(walls.lo[k], walls.hi[k])
        rows = sorted(
            clusters(members, ALIGN_TOLERANCE_M, key=lambda i: float(boxes[i].min[2])),
            key=lambda row: (-len(row), float(boxes[row[0]].min[2])),
        )
        if len(rows) < 2:
            continue
        columns: list[tuple[float, float]] = []  # (centre, width) of the windows placed
        for row in rows:
            placed: list[int] = []
            for i in sorted(row, key=lambda i: (i not in fixed, i)):
                lo, hi = boxes[i].min.astype(float), boxes[i].max.astype(float)
                width, centre = hi[along] - lo[along], (lo[along] + hi[along]) / 2
                near = [
                    c
                    for c, w in columns
                    if abs(c - centre) <= COLUMN_ACROSS_ROWS_M and max(w, width) <= COLUMN_WIDTH_RATIO * min(w, width)
                ]
                target = min(near, key=lambda c: abs(c - centre)) if near and i not in fixed else centre
                lo[along], hi[along] = target - width / 2, target + width / 2
                fits = (
                    lo[along] >= walls.lo[k][along] - MOVED_M
                    and hi[along] <= walls.hi[k][along] + MOVED_M
                    and all(
                        span_overlap(lo, hi, boxes[j].min, boxes[j].max, along) <= -PIER_M + MOVED_M for j in placed
                    )
                    and clear_of(
                        lo,
                        hi,
                        [(boxes[j].min, boxes[j].max) for j, w in hosts.items() if w == k and j not in row],
                        along,
                    )
                )
                if abs(target - centre) > MOVED_M and fits:
                    boxes[i] = Box.from_bounds("window", lo, hi)
                    moved += 1
                else:
                    target = centre
                placed.append(i)
                columns.append((target, width))
    return moved


def free_start(
    first: float,
    last: float,
    width: float,
    wanted: float,
    taken: list[tuple[float, float]],
    candidates_only: bool = False,
) -> float | None:
    """Where along a wall an opening `width` wide starts, nearest `wanted` (ties to the lower),
    inside first..last and PIER_M clear of each (lo, hi) in `taken`, or None. The places tried
    are `wanted` itself (unless `candidates_only`) and those just clear of a taken one."""
    starts = [s for lo, hi in taken for s in (lo - PIER_M - width, hi + PIER_M)]
    if not candidates_only:
        starts.append(float(np.clip(wanted, first, last - width)))
    free = [
        s
        for s in starts
        if first - MOVED_M <= s
        and s + width <= last + MOVED_M
        and all(s + width <= lo - PIER_M + MOVED_M or s >= hi + PIER_M - MOVED_M for lo, hi in taken)
    ]
    return min(free, key=lambda s: (abs(s - wanted), s)) if free else None


def clear_overlapping_openings(
    boxes: list[Box], hosts: dict[int, int], walls: Walls, fixed: frozenset[int], removed: set[int]
) -> tuple[int, list[tuple[int, int]]]:
    """Step 9 in place: move each opening that overlaps a larger one on its wall to the nearest
    free place along it (fixed openings and larger ones are placed first, and a moved one lands
    clear of every other in its row); returns how many moved, and (opening to drop, the kept
    opening it overlaps) for those with no free place."""
    by_wall: dict[int, list[int]] = {}
    for i, k in hosts.items():
        if i not in removed:
            by_wall.setdefault(k, []).append(i)
    moved, out = 0, []
    for k, members in by_wall.items():
        w_lo, w_hi = walls.lo[k], walls.hi[k]
        normal = normal_axis(w_lo, w_hi)
        along = 1 - normal
        end_margin = PIER_M + float(w_hi[normal] - w_lo[normal])
        area = {i: float(boxes[i].size[along] * boxes[i].size[2]) for i in members}
        kept: list[int] = []
        dropped: set[int] = set()
        for i in sorted(members, key=lambda i: (i not in fixed, -area[i], i)):
            lo, hi = boxes[i].min.astype(float), boxes[i].max.astype(float)
            other = next(
                (
                    j
                    for j in kept
                    if all(span_overlap(lo, hi, boxes[j].min, boxes[j].max, a) > MOVED_M for a in (along, 2))
                ),
                None,
            )
            if other is None or i in fixed:
                kept.append(i)
                continue
            # Clear of every other opening in its row, placed or not: it lands on none of them.
            same_row = [
                j
                for j in members
                if j != i and j not in dropped and span_overlap(lo, hi, boxes[j].min, boxes[j].max, 2) > MOVED_M
            ]
            place = None
            drawn = hi[along] - lo[along]
            taken = [(float(boxes[j].min[along]), float(boxes[j].max[along])) for j in same_row]
            for width in dict.fromkeys((drawn, min(drawn, MIN_OPENING_M[boxes[i].category][0]))):
                start = free_start(
                    w_lo[along] + end_margin,
                    w_hi[along] - end_margin,
                    width,
                    (lo[along] + hi[along] - width) / 2,
                    taken,
                    candidates_only=True,
                )
                if start is not None:
                    place = start, width
                    break
            if place is None:
                out.append((i, other))
                dropped.add(i)
                continue
            start, width = place
            hi[along], lo[along] = start + width, start
            boxes[i] = Box.from_bounds(boxes[i].category, lo, hi)
            kept.append(i)
            moved += 1
    return moved, out


def bring_openings_to_facades(
    boxes: list[Box], hosts: dict[int, int], walls: Walls, live: list[int], fixed: frozenset[int], removed: set[int]
) -> int:
    """Step 9, in place: each window or door, not fixed, in a wall inside the building (`is_inner`) moves
    onto the nearest outer wall parallel to it whose face spans its place along and its height,
    at that place, where it stays PIER_M clear of every opening there and PIER_M plus the wall's
    thickness inside its ends. Returns how many moved. The model drew a second skin of walls
    behind its facades and put its windows in it: 29 % of the openings best of 8 chose for 40 val
    prompts, against the grammar's 0.4 %."""
    roofs = roof_plans_in(boxes, removed)
    inner = {k for k in live if is_inner(walls, k, live, roofs)}
    outer = [k for k in live if k not in inner]
    moved = 0
    for i in sorted(hosts):
        k = hosts[i]
        if k not in inner or i in fixed or i in removed or boxes[i].category not in OPENINGS:
            continue
        lo, hi = boxes[i].min.astype(float).copy(), boxes[i].max.astype(float).copy()
        normal = normal_axis(walls.lo[k], walls.hi[k])
        along = 1 - normal
        facades = sorted(
            (abs(float((walls.lo[j][normal] + walls.hi[j][normal]) - (lo[normal] + hi[normal]))) / 2, j)
            for j in outer
            if normal_axis(walls.lo[j], walls.hi[j]) == normal
        )
        for _, j in facades:
            f_lo, f_hi = walls.lo[j], walls.hi[j]
            end_margin = PIER_M + float(f_hi[normal] - f_lo[normal])
            if in_face(lo, hi, f_lo, f_hi, along, end_margin) and clear_of(
                lo, hi, [(boxes[o].min, boxes[o].max) for o, w in hosts.items() if w == j and o not in removed], along
            ):
                lo[normal], hi[normal] = f_lo[normal], f_hi[normal]
                boxes[i] = Box.from_bounds(boxes[i].category, lo, hi)
                hosts[i] = j
                moved += 1
                break
    return moved


def even_row_widths(
    boxes: list[Box], hosts: dict[int, int], walls: Walls, fixed: frozenset[int], removed: set[int]
) -> int:
    """Step 11, first part, in place: each window of a row (windows on one wall whose sills lie
    within ALIGN_TOLERANCE_M, the widest under ROW_WINDOW_MOST_M) narrower than the row's
    widest widens about its centre to it, where it stays PIER_M clear of every other opening on
    the wall and PIER_M plus the wall's thickness inside its ends. Returns how many widened."""
    by_wall: dict[int, list[int]] = {}
    for i, k in hosts.items():
        if i not in removed:
            by_wall.setdefault(k, []).append(i)
    widened = 0
    for k, members in by_wall.items():
        w_lo, w_hi = walls.lo[k], walls.hi[k]
        normal = normal_axis(w_lo, w_hi)
        along = 1 - normal
        end_margin = PIER_M + float(w_hi[normal] - w_lo[normal])
        windows = [i for i in members if boxes[i].category == "window"]
        for row in clusters(windows, ALIGN_TOLERANCE_M, key=lambda i: float(boxes[i].min[2])):
            widest = max(float(boxes[i].size[along]) for i in row)
            if widest >= ROW_WINDOW_MOST_M:
                continue
            for i in row:
                if i in fixed or boxes[i].size[along] >= widest - MOVED_M:
                    continue
                lo, hi = boxes[i].min.astype(float), boxes[i].max.astype(float)
                centre = (lo[along] + hi[along]) / 2
                lo[along], hi[along] = centre - widest / 2, centre + widest / 2
                others = [(boxes[j].min, boxes[j].max) for j in members if j != i]
                if in_face(lo, hi, w_lo, w_hi, along, end_margin) and clear_of(lo, hi, others, along):
                    boxes[i] = Box.from_bounds("window", lo, hi)
                    widened += 1
    return widened
