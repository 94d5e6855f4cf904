"""Windows over whole facades (the package docstring states each rule): grids completed
(step 11), every storey of a windowed wall given windows (12), a facade added under an open roof
edge dressed like the one across (13); and the two readings the verifier counts, hidden openings
and bare storeys.
"""

from __future__ import annotations

import numpy as np

from bb_usd.attachment.geometry import (
    Walls,
    clear_of,
    host_wall,
    in_face,
    is_inner,
    normal_axis,
    roof_plans_in,
    span_overlap,
)
from bb_usd.attachment.tolerances import (
    ALIGN_TOLERANCE_M,
    COLUMN_TOLERANCE_M,
    MIN_STOREY_M,
    MOVED_M,
    PIER_M,
    SIDE_MIN_M,
    SLAB_REACH_M,
    TALL_STOREY_SHARE,
)
from bb_usd.layout import OPENINGS, Box
from bb_usd.rules import clusters


def complete_window_grids(
    boxes: list[Box], hosts: dict[int, int], walls: Walls, removed: set[int]
) -> list[tuple[int, Box, int, int]]:
    """Step 11: (wall, window to add, its column's first window, its row's first window) for each
    empty place in the grid of a wall's window columns and rows, where a window of its column's
    width and its row's sill and head fits: PIER_M clear of every opening on that wall, and
    PIER_M plus the wall's thickness inside its ends. A wall with one column or one row has no
    grid to complete."""
    by_wall: dict[int, list[int]] = {}
    for i, k in hosts.items():
        if i not in removed and boxes[i].category == "window":
            by_wall.setdefault(k, []).append(i)
    out = []
    for k, members in by_wall.items():
        w_lo, w_hi = walls.lo[k], walls.hi[k]
        normal = normal_axis(w_lo, w_hi)
        along = 1 - normal
        columns = clusters(members, COLUMN_TOLERANCE_M, key=lambda i: float(boxes[i].center[along]))
        rows = clusters(members, ALIGN_TOLERANCE_M, key=lambda i: float(boxes[i].min[2]))
        if len(columns) < 2 or len(rows) < 2:
            continue
        openings = [(boxes[i].min, boxes[i].max) for i, h in hosts.items() if h == k and i not in removed]
        end_margin = PIER_M + float(w_hi[normal] - w_lo[normal])
        for column in columns:
            centre = float(np.median([boxes[i].center[along] for i in column]))
            width = float(np.median([boxes[i].size[along] for i in column]))
            for row in rows:
                if set(column) & set(row):
                    continue
                lo, hi = w_lo.astype(float).copy(), w_hi.astype(float).copy()
                lo[along], hi[along] = centre - width / 2, centre + width / 2
                lo[2], hi[2] = np.median([boxes[i].min[2] for i in row]), np.median([boxes[i].max[2] for i in row])
                if in_face(lo, hi, w_lo, w_hi, along, end_margin) and clear_of(lo, hi, openings, along):
                    openings.append((lo, hi))
                    out.append((k, Box.from_bounds("window", lo, hi), column[0], row[0]))
    return out


def _storeys(
    boxes: list[Box], removed: set[int], lo: np.ndarray, hi: np.ndarray, storey_m: float | None = None
) -> list[tuple[float, float]]:
    """The storeys of the wall lo..hi, as (floor, ceiling) heights: its bottom and the tops of
    the floor slabs across it or beside it (within SLAB_REACH_M of its slab), a
    level only where it stands MIN_STOREY_M above the one below; the last storey reaches the
    wall's top. A storey lower than MIN_STOREY_M is none. With `storey_m` (the walls' height
    over the storeys the prompt states), one at least TALL_STOREY_SHARE times that tall is cut
    into round(its height / storey_m) equal storeys."""
    normal = normal_axis(lo, hi)
    tops = sorted(
        float(b.max[2])
        for i, b in enumerate(boxes)
        if i not in removed
        and b.category == "floor"
        and lo[2] + MIN_STOREY_M <= b.max[2] <= hi[2] - MIN_STOREY_M
        and span_overlap(lo, hi, b.min, b.max, 1 - normal) > 0
        and span_overlap(lo, hi, b.min, b.max, normal) >= -SLAB_REACH_M
    )
    levels = [float(lo[2])]
    for top in tops:
        if top - levels[-1] >= MIN_STOREY_M:
            levels.append(top)
    bands = [(a, b) for a, b in zip(levels, levels[1:] + [float(hi[2])]) if b - a >= MIN_STOREY_M]
    if storey_m is None:
        return bands
    out = []
    for a, b in bands:
        parts = max(1, round((b - a) / storey_m)) if b - a >= TALL_STOREY_SHARE * storey_m else 1
        out += [(a + (b - a) * j / parts, a + (b - a) * (j + 1) / parts) for j in range(parts)]
    return out


def repeat_window_rows(
    boxes: list[Box], hosts: dict[int, int], walls: Walls, removed: set[int], storey_m: float | None = None
) -> list[tuple[int, Box, int, float]]:
    """Step 12: (wall, window to add, the window it repeats, the storey's floor height) for each
    storey of a wall with windows that has no opening: its fullest row of windows (the highest
    of equals) is repeated there, each window that fits below the storey's ceiling, PIER_M clear
    of every opening on the wall and PIER_M plus the wall's thickness inside its ends. The row
    goes at the sill of the building's windows on that storey nearest the height it had above
    its own floor (storeys line up round the building), or at that height where no window of
    the building stands on the storey; as high as fits below the ceiling. `storey_m` cuts tall
    storeys as `_storeys` says."""
    by_wall: dict[int, list[int]] = {}
    for i, k in hosts.items():
        if i not in removed:
            by_wall.setdefault(k, []).append(i)
    sills = [float(boxes[i].min[2]) for i in hosts if i not in removed and boxes[i].category == "window"]
    out = []
    for k, members in by_wall.items():
        w_lo, w_hi = walls.lo[k], walls.hi[k]
        storeys = _storeys(boxes, removed, w_lo, w_hi, storey_m)
        windows = [i for i in members if boxes[i].category == "window"]
        if len(storeys) < 2 or not windows:
            continue
        normal = normal_axis(w_lo, w_hi)
        along = 1 - normal
        rows = clusters(windows, ALIGN_TOLERANCE_M, key=lambda i: float(boxes[i].min[2]))
        template = max(rows, key=lambda row: (len(row), float(np.median([boxes[i].min[2] for i in row]))))
        sill = float(np.median([boxes[i].min[2] for i in template]))
        tallest = max(float(boxes[i].size[2]) for i in template)
        floor = max((a for a, _ in storeys if a <= sill + MOVED_M), default=storeys[0][0])
        openings = [(boxes[i].min, boxes[i].max) for i in members]
        end_margin = PIER_M + float(w_hi[normal] - w_lo[normal])
        for a, b in storeys:
            if any(min(b, o_hi[2]) - max(a, o_lo[2]) > PIER_M for o_lo, o_hi in openings):  # not bare
                continue
            # Where floors are missing a row's storey reads tall, its sill standing higher above
            # that floor than the storey repeated into allows: it goes as high as fits.
            wanted = a + min(sill - floor, b - a - tallest - PIER_M)
            fitting = [z for z in sills if a <= z <= b - tallest - PIER_M + MOVED_M]
            row_sill = min(fitting, key=lambda z: abs(z - wanted)) if fitting else wanted
            for i in template:
                lo, hi = boxes[i].min.astype(float).copy(), boxes[i].max.astype(float).copy()
                lo[2], hi[2] = row_sill + (lo[2] - sill), row_sill + (hi[2] - sill)
                # A window the face clamps against an end still repeats, moved inside the margin;
                # a band too long for the margins repeats where it runs (step 5 keeps it out of
                # the corners).
                margins = (w_lo[along] + end_margin, w_hi[along] - end_margin)
                if hi[along] - lo[along] > margins[1] - margins[0]:
                    margins = (min(margins[0], lo[along]), max(margins[1], hi[along]))
                shift = max(0.0, margins[0] - lo[along]) - max(0.0, hi[along] - margins[1])
                lo[along] += shift
                hi[along] += shift
                inside = (
                    lo[2] >= a - MOVED_M
                    and hi[2] <= b - PIER_M + MOVED_M
                    and lo[along] >= margins[0] - MOVED_M
                    and hi[along] <= margins[1] + MOVED_M
                )
                if inside and clear_of(lo, hi, openings, along):
                    openings.append((lo, hi))
                    sills.append(float(lo[2]))
                    out.append((k, Box.from_bounds("window", lo, hi), i, a))
    return out


def dress_added_facades(
    boxes: list[Box], hosts: dict[int, int], walls: Walls, removed: set[int], added: list[int]
) -> list[tuple[int, Box, int]]:
    """Step 13: (wall, window to add, the window it copies) for each wall slot in `added` (the
    walls this pass stood under open roof edges) that has no opening: the windows of the facade across
    from it (the parallel wall at least SIDE_MIN_M away whose span along overlaps its own most,
    among those with windows), each at its place along and its sill and head, where it stays
    PIER_M clear of the others and PIER_M plus the wall's thickness inside its ends."""
    by_wall: dict[int, list[int]] = {}
    for i, k in hosts.items():
        if i not in removed:
            by_wall.setdefault(k, []).append(i)
    out = []
    for k in added:
        if by_wall.get(k):
            continue
        lo, hi = walls.lo[k], walls.hi[k]
        normal = normal_axis(lo, hi)
        along = 1 - normal
        across = [
            j
            for j, members in by_wall.items()
            if j != k
            and normal_axis(walls.lo[j], walls.hi[j]) == normal
            and -span_overlap(lo, hi, walls.lo[j], walls.hi[j], normal) >= SIDE_MIN_M
            and any(boxes[i].category == "window" for i in members)
        ]
        if not across:
            continue
        j = max(across, key=lambda j: span_overlap(lo, hi, walls.lo[j], walls.hi[j], along))
        end_margin = PIER_M + float(hi[normal] - lo[normal])
        placed: list[tuple[np.ndarray, np.ndarray]] = []
        for i in sorted(i for i in by_wall[j] if boxes[i].category == "window"):
            w_lo, w_hi = boxes[i].min.astype(float).copy(), boxes[i].max.astype(float).copy()
            w_lo[normal], w_hi[normal] = lo[normal], hi[normal]
            if in_face(w_lo, w_hi, lo, hi, along, end_margin) and clear_of(w_lo, w_hi, placed, along):
                placed.append((w_lo, w_hi))
                out.append((k, Box.from_bounds("window", w_lo, w_hi), i))
    return out


def hidden_openings(boxes: list[Box]) -> int:
    """How many doors and windows among `boxes` open in a wall standing inside the building
    (`is_inner`), where no one sees them: the grammar's 400 buildings have 0.35 such walls each and
    0.05 openings on them (0.4 % of their openings)."""
    walls = Walls(boxes)
    live = list(range(len(walls.index)))
    roofs = roof_plans_in(boxes)
    inner = {k for k in live if is_inner(walls, k, live, roofs)}
    return sum(host_wall(b, walls, live)[0] in inner for b in boxes if b.category in OPENINGS) if inner else 0


def stated_storey_m(walls: Walls, live: list[int], storeys: int | None) -> float | None:
    """The walls' height over the storeys a prompt states, or None where it states none."""
    if not storeys or not live:
        return None
    return (max(float(walls.hi[k][2]) for k in live) - min(float(walls.lo[k][2]) for k in live)) / storeys


def bare_storeys(boxes: list[Box], storeys: int | None = None) -> tuple[int, int]:
    """(storeys of the walls with a window, how many of them have no door or window), storeys
    read as step 12 reads them (tall ones cut for `storeys`, the count a prompt states): what
    the val sweeps of that step count. The grammar's 400 buildings have none bare."""
    walls = Walls(boxes)
    live = list(range(len(walls.index)))
    storey_m = stated_storey_m(walls, live, storeys)
    hosted: dict[int, list[Box]] = {}
    for b in boxes:
        if b.category in OPENINGS:
            k, _ = host_wall(b, walls, live)
            if k is not None:
                hosted.setdefault(k, []).append(b)
    total = bare = 0
    for k, openings in hosted.items():
        bands = _storeys(boxes, set(), walls.lo[k], walls.hi[k], storey_m)
        if len(bands) < 2 or not any(o.category == "window" for o in openings):
            continue
        for bottom, top in bands:
            total += 1
            bare += not any(min(top, o.max[2]) - max(bottom, o.min[2]) > PIER_M for o in openings)
    return total, bare
