"""The door rules (the package docstring states each): a door stands at its wall's foot (step 5),
a stair leads to a door (14), and a building with windows has a door (15).
"""

from __future__ import annotations

import numpy as np

from bb_usd.attachment.geometry import Walls, box_gap, is_inner, normal_axis, roof_plans_in, span_overlap
from bb_usd.attachment.openings import free_start
from bb_usd.attachment.tolerances import (
    CORNER_MET_M,
    DOOR_M,
    DOOR_SILL_MOST_M,
    GROUND_TOLERANCE_M,
    MOVED_M,
    PIER_M,
    SLAB_REACH_M,
    STAIR_REACH_M,
    STAIR_SLIDE_M,
)
from bb_usd.layout import Box


def lower_high_doors(
    boxes: list[Box], hosts: dict[int, int], walls: Walls, fixed: frozenset[int], removed: set[int]
) -> int:
    """Step 5, last part, in place: each door, not fixed, whose sill stands more than
    DOOR_SILL_MOST_M above its wall's bottom and that no balcony meets at its sill (its top
    within PIER_M of the sill, within PIER_M of the door) comes down onto its wall's ground
    storey floor (`_ground_floor` within DOOR_SILL_MOST_M). Returns how many came down."""
    lowered = 0
    for i, k in hosts.items():
        door = boxes[i]
        if door.category != "door" or i in fixed or door.min[2] - walls.lo[k][2] <= DOOR_SILL_MOST_M:
            continue
        if any(
            b.category == "balcony"
            and j not in removed
            and abs(float(b.max[2] - door.min[2])) <= PIER_M
            and box_gap(b.min, b.max, door.min, door.max) <= PIER_M
            for j, b in enumerate(boxes)
        ):
            continue
        floor = _ground_floor(boxes, removed, walls.lo[k], walls.hi[k], DOOR_SILL_MOST_M)
        boxes[i] = Box(
            category="door", center=(door.center[0], door.center[1], floor + door.size[2] / 2), size=door.size
        )
        lowered += 1
    return lowered


def _ground_floor(boxes: list[Box], removed: set[int], lo: np.ndarray, hi: np.ndarray, reach: float = PIER_M) -> float:
    """The ground storey's floor at wall lo..hi: the highest top of a slab across or beside it
    (within SLAB_REACH_M) that lies at most `reach` above its bottom, else its bottom."""
    normal = normal_axis(lo, hi)
    return max(
        (
            float(b.max[2])
            for i, b in enumerate(boxes)
            if i not in removed
            and b.category == "floor"
            and lo[2] <= b.max[2] <= lo[2] + reach
            and span_overlap(lo, hi, b.min, b.max, 1 - normal) > 0
            and span_overlap(lo, hi, b.min, b.max, normal) >= -SLAB_REACH_M
        ),
        default=float(lo[2]),
    )


def _outer_walls(boxes: list[Box], walls: Walls, live: list[int], removed: set[int]) -> list[int]:
    """The walls a door may open in: outer ones (not `is_inner`) standing lowest (on the ground,
    or on a plinth slab)."""
    if not live:
        return []
    lowest = min(float(walls.lo[k][2]) for k in live)
    roofs = roof_plans_in(boxes, removed)
    return [k for k in live if walls.lo[k][2] <= lowest + GROUND_TOLERANCE_M and not is_inner(walls, k, live, roofs)]


def _door_on(
    boxes: list[Box],
    hosts: dict[int, int],
    walls: Walls,
    k: int,
    removed: set[int],
    sill: float,
    centre: float,
    givers: list[int] | None,
) -> tuple[Box, int | None] | None:
    """A door (DOOR_M) on wall k from `sill`, at the free place nearest `centre` along the wall,
    PIER_M clear of every opening on it and PIER_M plus its thickness inside its ends, and None
    where there is none. With `givers` (windows), where there is no such place the first of them
    in its row, nearest `centre`, gives its place up: (door, that window)."""
    width, height = DOOR_M
    lo, hi = walls.lo[k].astype(float).copy(), walls.hi[k].astype(float).copy()
    if sill + height > hi[2] - PIER_M:
        return None
    normal = normal_axis(lo, hi)
    along = 1 - normal
    end_margin = PIER_M + float(hi[normal] - lo[normal])
    row = [
        i
        for i, w in hosts.items()
        if w == k and i not in removed and min(boxes[i].max[2], sill + height) - max(boxes[i].min[2], sill) > -PIER_M
    ]
    nearest = sorted((i for i in givers or [] if i in row), key=lambda i: (abs(boxes[i].center[along] - centre), i))
    for given_up in [None, *nearest]:
        wanted = centre if given_up is None else float(boxes[given_up].center[along])
        taken = [(float(boxes[i].min[along]), float(boxes[i].max[along])) for i in row if i != given_up]
        start = free_start(
            float(lo[along]) + end_margin, float(hi[along]) - end_margin, width, wanted - width / 2, taken
        )
        if start is not None:
            lo[along], hi[along] = start, start + width
            lo[2], hi[2] = sill, sill + height
            return Box.from_bounds("door", lo, hi), given_up
    return None


def lead_stairs_to_doors(
    boxes: list[Box], hosts: dict[int, int], walls: Walls, live: list[int], removed: set[int], fixed: frozenset[int]
) -> tuple[int, list[tuple[int, int, int]]]:
    """Step 14, in place: each stair that reaches an outer wall (its plan within STAIR_REACH_M,
    its top at most DOOR_SILL_MOST_M above the wall's bottom) and that no door touches
    (CORNER_MET_M) slides along the wall onto the door in it that it reaches (its sill at most
    PIER_M above the stair's top) whose centre lies within STAIR_SLIDE_M of its own, else gets
    a door at its top, at the free place nearest its middle, appended to `boxes` and `hosts`;
    the largest stair first. Returns how many slid, and (door index, wall, stair) for each door
    added."""
    outer = _outer_walls(boxes, walls, live, removed)
    slid, added = 0, []
    # The largest stair first: it gets the door, and the smaller ones beside it slide onto it.
    stairs = sorted(
        (i for i, b in enumerate(boxes) if b.category == "stair" and i not in removed),
        key=lambda i: (-float(boxes[i].size[0] * boxes[i].size[1]), i),
    )
    for i in stairs:
        stair = boxes[i]
        doors = [j for j, b in enumerate(boxes) if b.category == "door" and j not in removed]
        if any(box_gap(stair.min, stair.max, boxes[j].min, boxes[j].max) <= CORNER_MET_M for j in doors):
            continue
        reach = sorted(
            (box_gap(stair.min, stair.max, walls.lo[k], walls.hi[k]), k)
            for k in outer
            if stair.max[2] - walls.lo[k][2] <= DOOR_SILL_MOST_M
        )
        if not reach or reach[0][0] > STAIR_REACH_M:
            continue
        k = reach[0][1]
        along = 1 - normal_axis(walls.lo[k], walls.hi[k])
        beside = sorted(
            (abs(boxes[j].center[along] - stair.center[along]), j)
            for j in doors
            if hosts.get(j) == k and boxes[j].min[2] <= stair.max[2] + PIER_M
        )
        if beside and beside[0][0] <= STAIR_SLIDE_M:
            if i not in fixed and beside[0][0] > MOVED_M:  # one already centred on it stays
                move = np.zeros(3)
                move[along] = boxes[beside[0][1]].center[along] - stair.center[along]
                boxes[i] = Box.from_bounds("stair", stair.min + move, stair.max + move)
                slid += 1
            continue
        door = _door_on(boxes, hosts, walls, k, removed, float(stair.max[2]), float(stair.center[along]), None)
        if door is not None:
            hosts[len(boxes)] = k
            added.append((len(boxes), k, i))
            boxes.append(door[0])
    return slid, added


def add_missing_door(
    boxes: list[Box],
    hosts: dict[int, int],
    walls: Walls,
    live: list[int],
    removed: set[int],
    fixed: frozenset[int],
    sampled: int,
) -> tuple[int, Box, int | None] | None:
    """Step 15: for a layout with windows and no door, (wall, door, the window it takes the
    place of), or None. The door (DOOR_M, `_door_on`) goes at the ground floor of the outer wall
    with the most windows (the longest of equals), at the free place nearest its middle; where no
    wall has one, the ground-storey window nearest the middle of the first gives its place up, its
    column the door's (a sampled one, not fixed: the boxes before index `sampled`; the window
    rules' own stay)."""
    kept = [b.category for i, b in enumerate(boxes) if i not in removed]
    if "door" in kept or "window" not in kept:
        return None
    outer = _outer_walls(boxes, walls, live, removed)
    windows = {
        k: sum(boxes[i].category == "window" for i, w in hosts.items() if w == k and i not in removed) for k in outer
    }
    fronts = sorted(outer, key=lambda k: (-windows[k], -max((walls.hi[k] - walls.lo[k])[:2]), k))
    givers = [i for i in hosts if boxes[i].category == "window" and i < sampled and i not in fixed and i not in removed]
    for replacing in (False, True):
        for k in fronts:
            lo, hi = walls.lo[k], walls.hi[k]
            along = 1 - normal_axis(lo, hi)
            middle = float(lo[along] + hi[along]) / 2
            door = _door_on(
                boxes,
                hosts,
                walls,
                k,
                removed,
                _ground_floor(boxes, removed, lo, hi),
                middle,
                givers if replacing else None,
            )
            if door is not None:
                return k, door[0], door[1]
    return None
