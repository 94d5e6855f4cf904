"""`settle`: the steps in the package docstring's order (step 0 and the same-category duplicates
of step 8 are here), one pass at a time until a pass changes nothing, with the ids of what was
dropped or added and why.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict

from bb_usd.attachment.attachables import (
    attach_attachables,
    fit_railings,
    porch_roofs,
    rail_bare_balconies,
    seat_balconies_on_faces,
    seat_pillars,
    thin_balconies,
)
from bb_usd.attachment.doors import add_missing_door, lead_stairs_to_doors, lower_high_doors
from bb_usd.attachment.duplicates import (
    ground_balconies,
    stacked_balconies,
    stacked_roofs,
    stacked_slabs,
    stacked_stairs,
)
from bb_usd.attachment.floors import clip_floors, detached_floors, ground_stairs
from bb_usd.attachment.geometry import Walls, box_iou, host_wall
from bb_usd.attachment.openings import (
    align_columns_across_rows,
    align_openings,
    bring_openings_to_facades,
    clear_of_corners,
    clear_overlapping_openings,
    even_row_widths,
    snap_opening,
)
from bb_usd.attachment.roofs import (
    close_roof_edges,
    lift_pierced_roofs,
    reach_roofs_over_walls,
    roof_bare_wings,
    roof_carriers,
    seat_roofs,
    trim_roofs_to_eaves,
)
from bb_usd.attachment.tolerances import DUPLICATE_IOU, GROUND_TOLERANCE_M, MOVED_M, SETTLE_PASSES
from bb_usd.attachment.walls import (
    close_corners,
    close_open_facades,
    close_open_sides,
    ground_raised_facades,
    lower_walls_onto_supports,
    merge_duplicate_walls,
    raise_walls_to_roofs,
    thin_walls,
)
from bb_usd.attachment.windows import complete_window_grids, dress_added_facades, repeat_window_rows, stated_storey_m
from bb_usd.layout import OPENINGS, AddedBox, Box, DropKind, DroppedBox, component_id


class Settled(BaseModel):
    """The settled boxes, the index each had in the sampled layout, and what was dropped."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    boxes: list[Box]
    source_index: list[int]
    dropped: list[DroppedBox]
    added: list[AddedBox] = []
    walls_merged: int = 0
    corners_closed: int = 0
    roofs_seated: int = 0
    boxes_lifted: int = 0
    walls_thinned: int = 0
    openings_snapped: int = 0
    openings_aligned: int = 0
    floors_clipped: int = 0
    sides_added: int = 0
    facades_closed: int = 0
    roofs_widened: int = 0
    roofs_trimmed: int = 0
    walls_raised: int = 0
    walls_lowered: int = 0
    openings_moved: int = 0
    attachables_moved: int = 0
    pillars_seated: int = 0
    roof_edges_closed: int = 0
    stairs_grounded: int = 0
    stairs_led_to_doors: int = 0


def _nearest_wall(gap: float) -> str:
    return "no wall in the layout" if not np.isfinite(gap) else f"{gap:.1f} m from the nearest wall"


def settle(boxes: list[Box], fixed: frozenset[int] | set[int] = frozenset(), storeys: int | None = None) -> Settled:
    """The attachment and alignment step on boxes in metres (see the module docstring), repeated
    until a pass changes nothing (a lengthened wall may make a new duplicate), so that settling a
    settled layout gives it back. Boxes at the indices in `fixed` (a user's, in a completion)
    are never moved, resized or dropped: the others settle around them. `storeys` is the count
    the prompt states, if it states one (step 12 cuts storeys too tall for it)."""
    current, source = list(boxes), list(range(len(boxes)))
    new_index = iter(range(len(boxes), 10**6))  # an added box's index follows every sampled one
    dropped: list[DroppedBox] = []
    added: list[AddedBox] = []
    counts = {name: 0 for name, field in Settled.model_fields.items() if field.annotation is int}
    for _ in range(SETTLE_PASSES):
        held = frozenset(i for i, src in enumerate(source) if src in fixed)
        once, reasons = _settle_once(
            current, [component_id(b.category, source[i]) for i, b in enumerate(current)], held, storeys
        )
        dropped += once.dropped
        moved = {name: getattr(once, name) for name in counts}
        counts = {name: counts[name] + moved[name] for name in counts}
        new_source = []
        for position, i in enumerate(once.source_index):
            new_source.append(source[i] if i < len(source) else next(new_index))
            if i in reasons:
                box = once.boxes[position]
                added.append(
                    AddedBox(id=component_id(box.category, new_source[-1]), category=box.category, reason=reasons[i])
                )
        current, source = once.boxes, new_source
        if not once.dropped and not any(moved.values()) and not reasons:
            break
    gone = {d.id for d in dropped}
    return Settled(
        boxes=current, source_index=source, dropped=dropped, added=[a for a in added if a.id not in gone], **counts
    )


def _ground(boxes: list[Box], fixed: frozenset[int]) -> float:
    """The ground: z = 0, or the lowest fixed box's bottom in a completion."""
    return min((float(boxes[i].min[2]) for i in fixed), default=0.0)


def lift_sunken(boxes: list[Box], fixed: frozenset[int]) -> tuple[list[Box], int]:
    """Step 0: the boxes with every one sunk below the ground lifted onto it, and how many."""
    ground = _ground(boxes, fixed)
    out, lifted = list(boxes), 0
    for i, box in enumerate(boxes):
        sunk = ground - float(box.min[2])
        if i not in fixed and sunk > GROUND_TOLERANCE_M:
            out[i] = Box(
                category=box.category, center=(box.center[0], box.center[1], box.center[2] + sunk), size=box.size
            )
            lifted += 1
    return out, lifted


def _settle_once(
    boxes: list[Box], names: list[str], fixed: frozenset[int], storeys: int | None = None
) -> tuple[Settled, dict[int, str]]:
    """One pass of the steps; `names` are the boxes' ids, for the reasons. Also returns why
    each added box (by its index in this pass's output) was added."""
    boxes, lifted = lift_sunken(boxes, fixed)

    def wall_name(i: int) -> str:
        return names[i] if i < len(names) else "the side wall added there"

    def box_name(i: int) -> str:
        return names[i] if i < len(names) else f"the {out[i].category} added there"

    walls = Walls(boxes, fixed)
    thinned = thin_walls(walls)
    gone = merge_duplicate_walls(walls)
    live = [k for k in range(len(walls.index)) if k not in gone]
    corners = close_corners(walls, live)
    out = list(boxes)
    reasons: dict[int, str] = {}
    sides = close_open_sides(walls, live)
    for k, a, b in sides:
        walls.index[k] = len(out)
        reasons[len(out)] = (
            f"the side wall closing the open end between {names[walls.index[a]]} and {names[walls.index[b]]}"
        )
        out.append(Box.from_bounds("wall", walls.lo[k], walls.hi[k]))  # its final bounds are set below
        live.append(k)
    roof_plans = [(b.min, b.max) for b in out[: len(boxes)] if b.category == "roof"]
    facades, facade_walls = close_open_facades(walls, live, roof_plans)
    for k, a, b in facade_walls:
        walls.index[k] = len(out)
        reasons[len(out)] = (
            f"the wall closing the open facade under the roof between "
            f"{wall_name(walls.index[a])} and {wall_name(walls.index[b])}"
        )
        out.append(Box.from_bounds("wall", walls.lo[k], walls.hi[k]))  # its final bounds are set below
        live.append(k)
    for k in live:
        if walls.index[k] >= len(boxes):
            out[walls.index[k]] = Box.from_bounds("wall", walls.lo[k], walls.hi[k])
    roofs = seat_roofs(out, walls, live, fixed) + lift_pierced_roofs(out, walls, live, fixed)
    widened = reach_roofs_over_walls(out, walls, live, fixed)
    trimmed = trim_roofs_to_eaves(out, walls, live, fixed)
    edges, edge_walls = close_roof_edges(out, walls, live, fixed)
    for k, r in edge_walls:
        walls.index[k] = len(out)
        reasons[len(out)] = f"the facade under the open edge of {names[r]}"
        out.append(Box.from_bounds("wall", walls.lo[k], walls.hi[k]))
        live.append(k)
    if edges or edge_walls:
        corners += close_corners(walls, live)
    for roof, covered in roof_bare_wings(out, walls, live):
        reasons[len(out)] = f"the roof over {', '.join(wall_name(walls.index[k]) for k in covered)}, under none"
        out.append(roof)
    raised = raise_walls_to_roofs(walls, live, [(b.min, b.max) for b in out if b.category == "roof"])
    lowered = lower_walls_onto_supports(out, walls, live, _ground(boxes, fixed)) + ground_raised_facades(
        out, walls, live
    )
    for k in live:
        i = walls.index[k]
        if not (np.allclose(walls.lo[k], out[i].min) and np.allclose(walls.hi[k], out[i].max)):
            out[i] = Box.from_bounds("wall", walls.lo[k], walls.hi[k])
    floors, outside = clip_floors(out, walls, live, fixed)
    dropped: list[DroppedBox] = []
    removed: set[int] = set()

    def drop(i: int, category: str, kind: DropKind, reason: str) -> None:
        """Box i leaves the layout, with what its DroppedBox records."""
        dropped.append(DroppedBox(id=names[i], category=category, kind=kind, reason=reason))
        removed.add(i)

    for k, into in gone.items():
        drop(walls.index[k], "wall", "duplicate", f"a duplicate of {names[walls.index[into]]}, merged into it")
    for i in outside:
        drop(i, "floor", "unattached", "outside the walls' plan")
    for i, nearest in detached_floors(out, walls, live, fixed, removed):
        drop(i, "floor", "unattached", f"touches no wall: {_nearest_wall(nearest)}")
    snapped = 0
    hosts: dict[int, int] = {}
    for i, box in enumerate(out):
        if box.category not in OPENINGS:
            continue
        host, nearest = host_wall(box, walls, live)
        if i in fixed:
            if host is not None:
                hosts[i] = host
            continue
        if host is None:
            drop(i, box.category, "unattached", _nearest_wall(nearest))
            continue
        hosts[i] = host
        snapped_box = clear_of_corners(snap_opening(box, walls.lo[host], walls.hi[host]), walls, live, host)
        if not (
            np.allclose(snapped_box.min, box.min, atol=MOVED_M) and np.allclose(snapped_box.max, box.max, atol=MOVED_M)
        ):
            out[i] = snapped_box
            snapped += 1
    snapped += lower_high_doors(out, hosts, walls, fixed, removed)
    aligned = align_openings(out, hosts, walls, fixed) + align_columns_across_rows(out, hosts, walls, fixed)
    # Doubled stairs go before the rest come down: one standing on a dropped one falls with it.
    for i, within in stacked_stairs(out, fixed, removed):
        drop(i, "stair", "duplicate", f"stands over {names[within]}'s plan")
    stairs = ground_stairs(out, fixed, removed, _ground(boxes, fixed))
    # A side wall added in this pass has no id yet; it stands where no wall met both ends, so it
    # is no duplicate, and a reason naming it says what it is.
    for i, box in enumerate(out[: len(boxes)]):
        if i in removed:
            continue
        twin = next(
            (
                j
                for j in range(i)
                if j not in removed
                and out[j].category == box.category
                and box_iou(out[j], box) > DUPLICATE_IOU
                and not (i in fixed and j in fixed)
            ),
            None,
        )
        if twin is not None:
            copy, kept = (twin, i) if i in fixed else (i, twin)  # a fixed box is the one kept
            drop(copy, box.category, "duplicate", f"a duplicate of {names[kept]}")
    for i, within in stacked_roofs(out, fixed, removed, roof_carriers(out, walls, live)):
        drop(i, "roof", "duplicate", f"stands within {box_name(within)} in plan")
    for i, within in stacked_slabs(out, fixed, removed):
        drop(i, "floor", "duplicate", f"a second slab of {names[within]}'s floor")
    for i, within in stacked_balconies(out, fixed, removed):
        drop(i, "balcony", "duplicate", f"within a storey of {names[within]}, over or under it")
    ground = _ground(boxes, fixed)
    for i in ground_balconies(out, fixed, removed, ground):
        drop(i, "balcony", "unattached", f"starts {out[i].min[2] - ground:.1f} m up, on the ground storey")
    pillars, unseated = seat_pillars(out, fixed, removed, ground)
    roofed = set()
    for roof, carried, k in porch_roofs(out, walls, live, [i for i, _ in unseated]):
        reasons[len(out)] = (
            f"the porch roof on {', '.join(names[i] for i in carried)} in front of {wall_name(walls.index[k])}"
        )
        out.append(roof)
        roofed.update(carried)
    for i, why in unseated:
        if i not in roofed:
            drop(i, "pillar", "unattached", why)
    attached, unattachable = attach_attachables(out, fixed, removed)
    for i, why in unattachable:
        drop(i, out[i].category, "unattached", why)
    attached += (
        seat_balconies_on_faces(out, fixed, removed)
        + thin_balconies(out, fixed, removed)
        + fit_railings(out, fixed, removed)
    )
    for railing, balcony in rail_bare_balconies(out, removed):
        reasons[len(out)] = f"the railing of {box_name(balcony)}, which had none"
        out.append(railing)
    cleared, blocked = clear_overlapping_openings(out, hosts, walls, fixed, removed)
    for i, other in blocked:
        where = wall_name(walls.index[hosts[i]])
        drop(i, out[i].category, "overlapping", f"overlaps {names[other]} on {where}, with no free place on that wall")
    cleared += bring_openings_to_facades(out, hosts, walls, live, fixed, removed)
    aligned += even_row_widths(out, hosts, walls, fixed, removed)
    for k, window, column, row in complete_window_grids(out, hosts, walls, removed):
        reasons[len(out)] = (
            f"completes the window grid of {wall_name(walls.index[k])}: the column of "
            f"{names[column]}, the row of {names[row]}"
        )
        hosts[len(out)] = k
        out.append(window)
    for k, window, repeated, floor in repeat_window_rows(
        out, hosts, walls, removed, stated_storey_m(walls, live, storeys)
    ):
        reasons[len(out)] = (
            f"repeats {box_name(repeated)} on the storey at {floor:.2f} m of {wall_name(walls.index[k])}"
        )
        hosts[len(out)] = k
        out.append(window)
    for k, window, copied in dress_added_facades(out, hosts, walls, removed, [k for k, _ in edge_walls]):
        reasons[len(out)] = f"takes {box_name(copied)} from the facade across, onto {wall_name(walls.index[k])}"
        out.append(window)
    stairs_slid, stair_doors = lead_stairs_to_doors(out, hosts, walls, live, removed, fixed)
    for i, k, stair in stair_doors:
        reasons[i] = f"the door at the top of {box_name(stair)}, on {wall_name(walls.index[k])}"
    missing = add_missing_door(out, hosts, walls, live, removed, fixed, len(boxes))
    if missing is not None:
        k, door, given_up = missing
        reasons[len(out)] = f"the door of a building with none, on {wall_name(walls.index[k])}"
        if given_up is not None:
            drop(given_up, "window", "replaced", f"gave its place to the door on {wall_name(walls.index[k])}")
        hosts[len(out)] = k
        out.append(door)
    keep = [i for i in range(len(out)) if i not in removed]
    return Settled(
        boxes=[out[i] for i in keep],
        source_index=keep,
        dropped=dropped,
        walls_merged=len(gone),
        corners_closed=corners,
        roofs_seated=roofs,
        boxes_lifted=lifted,
        walls_thinned=thinned,
        openings_snapped=snapped,
        openings_aligned=aligned,
        floors_clipped=floors,
        sides_added=len(sides),
        facades_closed=facades,
        roofs_widened=widened,
        roofs_trimmed=trimmed,
        walls_raised=raised,
        walls_lowered=lowered,
        openings_moved=cleared,
        attachables_moved=attached,
        pillars_seated=pillars,
        roof_edges_closed=edges + len(edge_walls),
        stairs_grounded=stairs,
        stairs_led_to_doors=stairs_slid,
    ), reasons
