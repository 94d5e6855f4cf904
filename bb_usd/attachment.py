"""The paper's attachment and alignment step, made strong: a sampled layout in metres becomes one
whose parts hold together, and every box that cannot be placed is dropped and reported.

`settle(boxes)` applies, in order:

0. **Nothing sinks into the ground.** A box whose bottom lies more than GROUND_TOLERANCE_M below
   the ground (z = 0, or the lowest fixed box's bottom in a completion) is lifted onto it.
   Sampled layouts put their lowest box at z = 0, so this only acts on what a completion adds.
1. **Walls keep a wall's thickness.** A wall thicker than MAX_WALL_M (the grammar's are at most
   0.45 m, over 400 buildings) is thinned to the median thickness of the walls within it
   (WALL_M when there are none), keeping its face farther from the walls' centre: the facade
   stays where it was sampled.
2. **Duplicate walls merge.** Two walls with the same normal whose slabs overlap, and which
   overlap over at least DUPLICATE_SHARE of the shorter one's length and of the lower one's
   height, become one: the union of their extents, at their mean position along the normal, as
   thick as the thicker. (Terraced units' walls abut end to end and stay two.)
3. **Corners close, and open sides too.** A wall end that no other wall meets (within CORNER_MET_M) is moved onto the
   nearest wall within CORNER_TOLERANCE_M of it: to the far face of a perpendicular wall, as the
   grammar builds corners (lengthening that wall too if the corner lies beyond its end), or onto
   the end of a collinear one, unless that leaves the wall shorter than MIN_WALL_LENGTH_M (the
   grammar's walls are at least 3.1 m long): a wall crossing another is not cut onto it at
   both ends.
   **Facades under a roof close.** On each side of the walls' plan (the bounding rectangle of
   their outer faces), the walls along it (outer face within FACADE_TOLERANCE_M of the side)
   and the ends of the walls that reach it stop the facade. A stretch between two stops that
   lies under a roof (its plan grown by UNDER_ROOF_M) is closed: the wall along the side
   beside it is lengthened across it, or a wall is added there when both stops are ends of
   walls that reach the side. Over 400 grammar buildings no side has such a stretch; a U's
   notch is not under a roof, and a T's wing joins the main bar away from the sides.
4. **Roofs seat.** A roof whose bottom lies within ROOF_TOLERANCE_M of the highest top of the
   walls (and porch pillars) under it is moved onto that top, down when it hovers, up when the
   walls pierce it: the grammar seats every roof exactly there. A roof that walls under it (at
   least half their length, and their centre line, inside its plan) pierce by more than
   ROOF_TOLERANCE_M is raised onto their top: the walls, with their windows, say how tall the
   building is. (A porch roof against a taller facade is not over that facade's centre line.)
   **Roofs reach over their walls.** A wall under no roof that stands beyond a roof's edge (its
   inner face more than CORNER_MET_M and at most ROOF_TOLERANCE_M out, at least half its length
   along the roof) widens the roof to its outer face, unless it is a terrace's parapet (a slab
   topping out within PARAPET_M below its top, with another wall standing on it). Over 400
   grammar buildings the only such walls are setback podiums' parapets (80), all capped so.
   **Roofs stop at their eaves.** A roof whose plan reaches more than EAVES_M beyond the
   bounding rectangle of its carriers (the walls and pillars that touch its plan and start
   below its base) is trimmed to that rectangle grown by EAVES_M: a dome 4 m wider than its
   walls on each side is a hat, not a roof. The grammar's eaves reach at most 0.69 m.
   **Roof edges stand on facades.** Along each edge of a roof that at least two walls carry, the
   stretches over no wall (its outer face within ROOF_EDGE_REACH_M of the edge), no pillar
   (PILLAR_SPAN_M) and no other roof (SHARED_EDGE_M, the seam between two wings) are open fronts:
   the walls along that side set back by up to FACADE_SEARCH_M come out to the facade's line (the
   roof's edge less its median eaves on the other sides), bringing their doors and windows and
   what hangs on their outer face (CARRIED_M), and the wall beside an open stretch is lengthened
   across it, or a wall is added there. Corners then close again. Over 400 grammar buildings no
   roof edge is open; of what best of 8 chose for 40 val prompts, 13.4 % of the roof edges'
   length was.
   **Wings have a roof.** In a layout with a roof, two or more walls that touch one another and
   stand under no roof (nor are a terrace's parapet) get a flat roof PORCH_ROOF_M thick over their plans' rectangle, at
   the highest of their tops: a wing the model drew without its roof. Over 400 grammar
   buildings every wall stands under a roof; of what best of 8 chose for 40 val prompts, 12 %
   had walls under none.
   **Walls reach their roof and stand on something.** A wall under a roof (at least half its
   length, and its centre line, inside the roof's plan grown by UNDER_ROOF_M) whose top is
   below the lowest such roof's base is raised to it. A wall whose bottom is above the ground
   and on nothing (no floor or wall under at least half its length whose top it stands on, or
   whose height it starts within, to GROUND_TOLERANCE_M) is lowered onto the highest such top
   below it, or the ground. Over 400 grammar buildings no wall is below its roof, and every
   wall stands on the ground, a floor or a wall. A facade that stands on a slab more than
   STILTS_M above the lowest walls, on a side of the walls' plan (its outer face within
   FACADE_TOLERANCE_M of it), with no wall or pillar under it (at least half its length, within
   PIER_M of its slab) comes down to the lowest walls' bottom: a glass tower stood its front on
   the first floor's slab with nothing under it. The grammar's 400 buildings have no such wall;
   of what best of 8 chose for 40 val prompts, 10 % had one.
5. **Openings attach and snap.** A door or window attaches to the nearest wall within
   OPENING_TOLERANCE_M (of those it touches, the one whose slab centre is nearest its own). It
   is moved onto that wall's slab, takes the wall's thickness as its depth and its larger plan
   extent as its width (a model draws the two apart and often puts the width on the wall's
   normal; the grammar's openings are wider than their walls are thick), is grown to the
   grammar's smallest opening where it is smaller (MIN_OPENING_M: wider about its centre, taller
   from its sill; a 0.2 m slit is no window), and is clamped into the face (shrunk where it is
   larger). One reaching more than CORNER_REACH_M into a wall that meets its wall's end at a
   right angle is moved out of it, or shortened, to stop at that wall's face (`clear_of_corners`).
   An opening with no wall that near is dropped. **A door stands at its wall's foot**
   (`lower_high_doors`): one whose sill lies more than DOOR_SILL_MOST_M above its wall's bottom,
   with no balcony at its sill, comes down onto the ground storey's floor (a slab top across the
   wall at most DOOR_SILL_MOST_M up, else the wall's bottom). The grammar's doors stand at most
   1.4 m up (512 doors, 400 buildings); 11 of the 60 doors best of 8 chose for 40 val prompts
   stood 1.55 to 3.25 m up a facade, over nothing.
6. **Openings align.** Openings of one category on one wall whose sills (or heads) lie within
   ALIGN_TOLERANCE_M of each other take one sill (head); those whose centres along the face lie
   within COLUMN_TOLERANCE_M take one column (the rules' `snap_values`: the group's median, or
   the line of a box that must stay, a fixed one or one the median would push off its wall).
   The grammar's sills on one wall are equal or a storey apart, its heads at least 0.98 m
   apart and its columns at least 0.145 m apart (300 buildings), so it is left alone.
   Then windows line up across rows: one within COLUMN_ACROSS_ROWS_M of a column of another
   row's windows, of a width within COLUMN_WIDTH_RATIO of its own, moves onto it where it stays
   clear of its own row (rows taken fullest first; their windows' centres are the columns).
7. **Upper floors stay inside.** A floor slab above the ground that reaches out of the walls'
   plan (the bounding rectangle of their outer faces, less the thinnest wall's thickness) is
   clipped to it; one left narrower than MIN_FLOOR_M is dropped. The grammar's upper slabs
   always lie inside that rectangle. A slab, at any height, farther than DETACHED_SLAB_M from
   every wall is dropped: a deck or plinth standing apart from the building. The grammar's
   2,171 slabs over 400 buildings all touch a wall; a completion's slabs sampled 0.1 m inside
   the drawn walls are nearer than that, and stay.
   **Stairs stand on something.** A stair whose bottom is above the ground and on nothing (no
   floor, roof, balcony or stair top under its plan centre) is lowered onto the highest such top
   below it, or the ground: the grammar's 205 stairs (400 buildings) all stand on one, and the
   shipped demo's townhouse had one 2.7 m up its facade.
8. **Duplicates go.** A box of the same category as an earlier one, at 3-D IoU above
   DUPLICATE_IOU after the steps above, is dropped (the metrics' same-class duplicate); so is a
   roof with more than ROOF_INSIDE_SHARE of its plan inside another roof's, at any height (the
   grammar's: at most 0.35, over 400 buildings). Of the two, the one resting on the walls is
   kept, else the larger. A floor slab with more than STACKED_SLAB_SHARE of its plan inside a
   larger slab's, its top within SLAB_GAP_M of that slab's, is a second slab of one floor and is
   dropped (the grammar's slabs that overlap in plan lie level or at least 2.7 m apart, 400
   buildings). A balcony whose plan overlaps a larger balcony's at all, its top less than
   MIN_STOREY_M from that one's, is dropped too: the grammar's balconies that overlap in plan
   stand at least 2.71 m apart (269 pairs, 400 buildings); the model stacked up to four within
   2.4 m on one wall. A balcony whose base is less than LOWEST_BALCONY_M above the ground is
   dropped: the grammar's balconies all start at least 2.64 m up (331 over 400 train buildings),
   and a low bungalow of the dozen prompts had one at 1.8 m on its only storey. A stair with
   more than DUPLICATE_SHARE of its plan inside a larger stair's is dropped, before stairs come
   down (step 7), so one standing on a dropped one falls with it: the grammar's stairs never
   overlap in plan, and the model drew one entrance as two to four stairs stepping over each
   other. A pillar carries a roof: one whose top lies within PILLAR_REACH_M of the base of a
   roof over it (its centre under the roof's plan grown by UNDER_ROOF_M) is stretched or cut to
   that base, stands on the ground (or the floor or stair under it) and under the roof's plan,
   which grows over it where it pokes out. Two or more of the others standing in front of one
   wall (at most PORCH_DEPTH_M out) get a porch roof, as the grammar builds one: from the wall's
   face over them, at their median top. The rest, under no roof or with every roof over them
   farther than that, are dropped. The grammar's 568 pillars, over 400 buildings, all touch the
   base of the roof over them.
9. **Openings on one wall never overlap.** Of two doors or windows whose rectangles on one
   wall's face overlap, the smaller moves along the wall to the nearest place, at its own sill
   and head, that leaves PIER_M to every opening it shares a row with and PIER_M plus the wall's
   thickness to the wall's ends (the grammar's piers and end margins are at least 0.3 m, over
   300 buildings). Where the wall has no such place at its width, it tries again narrowed to
   the grammar's smallest (MIN_OPENING_M), and where there is none at that either it is
   dropped. A fixed opening never moves, and the edit layer refuses an opening that would
   overlap.
   **Openings behind the facade come out to it.** A window or door in a wall inside the building (another
   wall on both its sides, under a roof on both, `_inner`) moves onto the nearest outer wall
   parallel to it whose face spans its place and height, where it stays clear of the openings
   there: the model drew a second skin of walls behind its facades and put a quarter of its
   openings in it (26 % of what best of 8 chose for 40 val prompts; the grammar's courtyard and
   notch walls face open sky, so none of its 400 buildings changes).
10. **Attachables touch what carries them.** A balcony, awning, pipe, railing, chimney or
   accessory that touches none of the boxes it attaches to (the rules' ATTACH_TARGETS, to
   CORNER_MET_M) is moved against the nearest of them within ATTACHABLE_TOLERANCE_M, by the
   shortest move along each axis; a chimney moves on into its roof's plan, and a balcony takes
   the railings standing on it along. One with none that near is dropped. The grammar's
   attachables all touch their boxes (400 buildings), so it is left alone. A railing touching a
   balcony then takes the balcony's plan and stands on its top, 1.0 to 1.1 m tall, as every
   one of the grammar's railings does. A balcony on a wall comes out of its slab to stand flush
   on its outer face (the side its centre lies, unless only that side is inside the building),
   and one reaching past the wall's end slides along the face into it, as every grammar
   balcony stands. A balcony thicker
   than BALCONY_MOST_M is thinned from
   below to BALCONY_M, and one with no railing on it gets one: the grammar's 331 balconies (400
   buildings) are 0.15 to 0.25 m slabs, each with its railing; the model drew 0.6 m blocks
   with none, which read as a box stuck on the facade.
11. **Window grids complete.** A wall whose windows stand in at least two columns (centres within
   COLUMN_TOLERANCE_M) and two rows (sills within ALIGN_TOLERANCE_M) gets a window in each
   empty place of that grid, at its column's centre and width and its row's sill and head,
   where it stays PIER_M clear of every opening on the wall and PIER_M plus the wall's
   thickness inside its ends (a door below, a shop front or a band blocks it). The model leaves
   places empty that the grammar fills: the windows of its best of 8 filled 60 % of their
   walls' grids against the val buildings' 84 %, doors counted (40 val prompts). No new row or
   column is made, so the storeys the windows show stay as sampled. Over 400 grammar
   buildings nothing is added. Before that, **a row of windows takes one width**: a window
   narrower than the widest of its row (windows on one wall with sills within
   ALIGN_TOLERANCE_M, the widest narrower than ROW_WINDOW_MOST_M) widens about its centre to
   it, where it stays PIER_M clear of every opening on the wall and inside the wall's ends. The
   grammar's rows of such windows are all of one width (1,072 rows of two or more, 400
   buildings; wider ones are shop fronts and ribbons, which share rows with windows); 77 % of
   the rows best of 8 chose for 40 val prompts were not.
12. **Every storey of a windowed wall has windows.** A wall's storeys run between its bottom and
   the tops of the floor slabs across or beside it (at least MIN_STOREY_M apart) and up to its
   top. A storey of a wall with windows that has no door or window gets the wall's fullest row
   (the highest of equals) at the sill of the building's windows on that storey nearest the
   height it had above its own floor, else at that height, or as high as fits below its
   ceiling, each window that stays PIER_M clear of every opening and inside the wall's ends
   (moved in where the face had clamped it against one). The grammar leaves no storey of a
   windowed wall bare (400 buildings); best of 8 left 34 % of them bare (40 val prompts).
   Where the prompt states the storeys (`settle(..., storeys=N)`), a storey at least
   TALL_STOREY_SHARE times the walls' height over N tall is a run of missing floor slabs: it is
   cut into that many equal storeys, round(its height / (height over N)). The grammar's storeys
   reach at most 1.39 times its walls' height over its storeys (400 buildings, 6,966 storeys);
   of what best of 8 chose for the 28 of 40 val prompts stating storeys, 31 % reached 1.5 times.
13. **A facade stood under an open roof edge has windows.** A wall added under a roof's open
   edge (step 4) takes the windows of the facade across from it (the parallel wall at least
   SIDE_MIN_M away that overlaps it most, among those with windows), each at its place along
   the wall and its sill and head, where it fits clear of the others and inside the wall's
   ends. Not the walls steps 3 adds across an open side: those can stand where a facade of
   windows already runs (a glass tower's copies overlaid its curtain wall). The grammar needs
   no wall added, so nothing is.
14. **A stair leads to a door.** A stair that reaches an outer wall (not `_inner`: no wall
   stands on both its sides; its plan within STAIR_REACH_M, its top at most DOOR_SILL_MOST_M
   above the wall's bottom) and that no door touches slides along the wall onto the wall's door
   it reaches whose centre lies within STAIR_SLIDE_M of its own, else gets a door (DOOR_M, a single door)
   at its top, at the free place nearest its middle. The grammar's stairs that reach a wall all
   touch their door (400 buildings); of what best of 8 chose for 40 val prompts, 27.5 % had a
   stair no door was near.
15. **A building with windows has a door.** A layout with windows and no door gets one at the
   ground floor of the outer wall standing lowest with the most windows, at the free place
   nearest its middle. Where no wall has one, the sampled ground-storey window nearest the
   middle gives its place up (dropped as `replaced`). The grammar's 400 buildings all have
   doors; of what best of 8 chose for 40 val prompts, 22.5 % had none.

Every step leaves a box that already satisfies it exactly as it was, so `settle` is idempotent
and leaves the grammar's buildings unchanged. The tolerances were chosen on the val split
(`bb-usd eval --split val --chain`); the README gives the measurement.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict

from bb_usd.layout import OPENINGS, AddedBox, Box, DroppedBox, component_id
from bb_usd.rules import ATTACH_TARGETS, DOOR_HEIGHT_M, clusters, overlap_volume, snap_values

CORNER_MET_M = 0.05
CORNER_TOLERANCE_M = 4.0
MIN_WALL_LENGTH_M = 1.0
ROOF_TOLERANCE_M = 3.0
OPENING_TOLERANCE_M = 2.0
ALIGN_TOLERANCE_M = 0.25
COLUMN_TOLERANCE_M = 0.1
# Windows of different rows whose centres lie this near, and whose widths are within this
# ratio, share a column: the grammar's windows off another row's column by 0.6 m or less are
# all bands or shop fronts at least 2.86 times as wide (400 train buildings), while 27 % of the
# model's best-of-8 windows were 0.1 to 0.6 m off one of equal width (40 val prompts).
COLUMN_ACROSS_ROWS_M = 0.6
COLUMN_WIDTH_RATIO = 2.0
MOVED_M = 5e-4
DUPLICATE_SHARE = 0.5
DUPLICATE_GAP_M = 1.0
CORNER_PASSES = 4
SIDE_MIN_M = 2.0
SIDE_MAX_M = 30.0
DUPLICATE_IOU = 0.5
ROOF_INSIDE_SHARE = 0.5
STACKED_SLAB_SHARE = 0.5
SLAB_GAP_M = 1.0
DETACHED_SLAB_M = 0.5
GROUND_TOLERANCE_M = 0.05
MAX_WALL_M = 0.6
WALL_M = 0.3
MIN_FLOOR_M = 0.5
PIER_M = 0.3
SETTLE_PASSES = 8
FACADE_TOLERANCE_M = 0.5
# Grown by this, a roof's plan covers the walls a flat roof sits inside (the grammar insets it by
# a wall's thickness) and a few decimetres of sampling noise; grown by 1.0 m it would take in a
# setback's podium walls, which no roof covers (400 grammar buildings: none at 0.9 m, two at 1.0 m).
UNDER_ROOF_M = 0.75
PARAPET_M = 1.5
# How far a roof's plan may reach beyond the walls and pillars that carry it: the grammar's eaves
# reach at most 0.69 m (400 buildings; a porch roof is carried by its pillars and the wall it
# abuts, so it reaches nothing).
EAVES_M = 0.75
# The attachables best of 8 left apart from their boxes lay 0.5 to 2.3 m from the nearest, mostly
# along one axis (20 val prompts); a pipe 3.5 m out stands alone in the yard.
ATTACHABLE_TOLERANCE_M = 2.5
# Every grammar pillar's top touches the base of the roof over it (568 over 400 buildings). Of the
# 34 pillars best of 8 chose for 40 val prompts, 21 stopped 0.05 to 1.06 m short of one and 13
# stood 3.2 to 12 m below the nearest: free-standing posts beside a house, carrying nothing.
PILLAR_REACH_M = 1.5
# The grammar's porches: 2 or 4 pillars 1.5 to 3 m out from the facade, under a roof 0.25 to
# 0.35 m thick (flat) reaching from the facade over them, at least 2.5 m up.
PORCH_DEPTH_M = 3.5
PORCH_ROOF_M = 0.3
PORCH_CLEAR_M = 2.2
# A roof's edge stands over a facade: a wall under it (its top within ROOF_TOLERANCE_M below the
# roof's base, which raising walls to their roof closes) whose outer face lies within
# ROOF_EDGE_REACH_M of the edge, a pillar within PILLAR_SPAN_M (a colonnade's), or another roof
# within SHARED_EDGE_M (the seam between two wings: the grammar's lie up to 0.82 m apart). Over
# 400 train buildings all of the grammar's roof edges do; of what best of 8 chose for 40 val
# prompts, 86.6 % of the edges' length, and 37.5 % of the layouts left more than a tenth of a
# roof's edge open: an open front under a roof, floors showing. A wall set back from the facade
# by up to FACADE_SEARCH_M comes onto it.
ROOF_EDGE_REACH_M = 1.0
PILLAR_SPAN_M = 2.0
SHARED_EDGE_M = 1.0
FACADE_SEARCH_M = 2.5
CARRIED_M = 0.5
EDGE_STEP_M = 0.25
# A storey is at least this tall (the grammar's: 2.7 m and more, 400 train buildings), and a floor
# slab this far off a wall's slab still marks its storeys (slabs stop at the walls' inner faces).
MIN_STOREY_M = 2.4
# Under the grammar's lowest balcony base (2.64 m above the ground, 331 balconies over 400 train
# buildings): a balcony starting lower stands on the ground storey.
LOWEST_BALCONY_M = 2.5
TALL_STOREY_SHARE = 1.6
# A facade on the plan's side standing this far above the lowest walls with nothing under it is
# on stilts (step 4).
STILTS_M = 1.0
SLAB_REACH_M = 0.5
# The grammar's railings stand 1.0 to 1.1 m tall (331 over 400 buildings).
RAILING_HEIGHT_M = (1.0, 1.1)
# The grammar's balconies are 0.15 to 0.25 m thick, 0.2 m at the median (331 over 400 buildings).
BALCONY_MOST_M = 0.3
BALCONY_M = 0.2
# A wall stands inside the building when another wall stands on both sides of it at more than
# half of this many points along it (at its first storey's mid height).
INNER_SAMPLES = 7
# The door a building without one gets: the grammar's single doors are 0.9 to 1.2 m wide (221 of
# its 443 doors, 400 buildings; the rest are double doors and shop fronts), DOOR_HEIGHT_M tall.
DOOR_M = (1.0, DOOR_HEIGHT_M)
# A door opens onto a stair whose plan comes this near its wall and whose top stands at most
# DOOR_SILL_MOST_M above the wall's bottom (the grammar's doors stand at most 1.4 m up).
STAIR_REACH_M = 0.5
DOOR_SILL_MOST_M = 1.5
# A stair slides along its wall onto a door whose centre is at most this far from its own.
STAIR_SLIDE_M = 3.0
# An opening reaching further than this into a wall that meets its own wall's end stops at that
# wall's face: the grammar's reach at most 0.136 m into one (3.9 % of its 5,465 openings, 400
# buildings); 16 % of what best of 8 chose for 40 val prompts reached in, 0.38 m at the median (a
# ribbon window ran on through the corner).
CORNER_REACH_M = 0.15
# The grammar's windows up to this wide come in rows of one width; its wider ones (shop fronts,
# ribbons: none between 2.5 and 3 m, 400 buildings) share rows with them.
ROW_WINDOW_MOST_M = 2.5
# (width along the face, height): the grammar's smallest window and door, over 400 train buildings.
MIN_OPENING_M = {"window": (0.8, 1.0), "door": (0.9, 2.1)}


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


def _box(category: str, lo: np.ndarray, hi: np.ndarray) -> Box:
    return Box(category=category, center=tuple(float(v) for v in (lo + hi) / 2), size=tuple(float(v) for v in hi - lo))


def _normal(lo: np.ndarray, hi: np.ndarray) -> int:
    """A wall's normal: its thinner horizontal axis (0 = x, 1 = y)."""
    size = hi - lo
    return 0 if size[0] <= size[1] else 1


def _gap(lo_a, hi_a, lo_b, hi_b) -> float:
    return float(np.linalg.norm(np.maximum(0.0, np.maximum(lo_a - hi_b, lo_b - hi_a))))


def _iou(a: Box, b: Box) -> float:
    inter = overlap_volume(a, b)
    union = float(np.prod(a.size) + np.prod(b.size)) - inter
    return inter / union if union > 0 else 0.0


def _overlap(lo_a, hi_a, lo_b, hi_b, axis: int) -> float:
    return float(min(hi_a[axis], hi_b[axis]) - max(lo_a[axis], lo_b[axis]))


def _clear_of(lo: np.ndarray, hi: np.ndarray, others, along: int) -> bool:
    """Whether the opening lo..hi stays PIER_M clear, along its wall or in height, of every
    (lo, hi) in `others`."""
    return all(
        _overlap(lo, hi, o_lo, o_hi, along) <= -PIER_M + MOVED_M or _overlap(lo, hi, o_lo, o_hi, 2) <= -PIER_M + MOVED_M
        for o_lo, o_hi in others
    )


def _in_face(lo: np.ndarray, hi: np.ndarray, w_lo: np.ndarray, w_hi: np.ndarray, along: int, end_margin: float) -> bool:
    """Whether the opening lo..hi lies inside wall w_lo..w_hi's face: `end_margin` inside its
    ends, within its bottom and top."""
    return (
        lo[along] >= w_lo[along] + end_margin - MOVED_M
        and hi[along] <= w_hi[along] - end_margin + MOVED_M
        and lo[2] >= w_lo[2] - MOVED_M
        and hi[2] <= w_hi[2] + MOVED_M
    )


def _shift_with_railings(boxes: list[Box], i: int, move: np.ndarray, fixed: frozenset[int], removed: set[int]) -> None:
    """In place: box i moved by `move`, with the railings (not fixed) that touch it."""
    carried = [
        j
        for j, r in enumerate(boxes)
        if r.category == "railing"
        and j not in fixed
        and j not in removed
        and _gap(r.min, r.max, boxes[i].min, boxes[i].max) <= CORNER_MET_M
    ]
    for j in [i, *carried]:
        boxes[j] = _box(boxes[j].category, boxes[j].min + move, boxes[j].max + move)


class _Walls:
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
            if j == k or _overlap(lo, hi, self.lo[j], self.hi[j], 2) <= 0:
                continue
            if corners_only and (
                _normal(self.lo[j], self.hi[j]) != axis
                and _overlap(lo, hi, self.lo[j], self.hi[j], 1 - axis) <= 0
                or not self.may_close(k, axis, end, j)
            ):
                continue
            gap = _gap(lo, hi, self.lo[j], self.hi[j])
            if gap <= tolerance and (best is None or gap < best[0]):
                best = (gap, j)
        return None if best is None else best[1]

    def close_target(self, axis: int, end: int, j: int) -> float:
        """Where a wall's end (0 low, 1 high, along `axis`) goes to meet wall j: a perpendicular
        wall's far face, as the grammar builds corners, or a collinear one's near end."""
        lo, hi = self.lo[j], self.hi[j]
        if _normal(lo, hi) == axis:
            return float(lo[axis] if end == 0 else hi[axis])
        return float(hi[axis] if end == 0 else lo[axis])

    def may_close(self, k: int, axis: int, end: int, j: int) -> bool:
        """Whether wall k's end may close onto wall j: not when that leaves wall k shorter than
        MIN_WALL_LENGTH_M, as closing both ends of a wall onto one wall it crosses would."""
        target = self.close_target(axis, end, j)
        other_end = (self.hi[k] if end == 0 else self.lo[k])[axis]
        return (other_end - target if end == 0 else target - other_end) >= MIN_WALL_LENGTH_M


def thin_walls(walls: _Walls) -> int:
    """Step 1, in place: thin every wall thicker than MAX_WALL_M; returns how many."""
    thickness = [float((hi - lo)[_normal(lo, hi)]) for lo, hi in zip(walls.lo, walls.hi)]
    usual = [t for t in thickness if t <= MAX_WALL_M]
    target = float(np.median(usual)) if usual else WALL_M
    centre = (np.min(walls.lo, axis=0) + np.max(walls.hi, axis=0)) / 2 if walls.lo else None
    thinned = 0
    for k, t in enumerate(thickness):
        if t <= MAX_WALL_M or walls.fixed[k]:
            continue
        axis = _normal(walls.lo[k], walls.hi[k])
        if walls.hi[k][axis] - centre[axis] >= centre[axis] - walls.lo[k][axis]:  # outer face: the high one
            walls.lo[k][axis] = walls.hi[k][axis] - target
        else:
            walls.hi[k][axis] = walls.lo[k][axis] + target
        thinned += 1
    return thinned


def merge_duplicate_walls(walls: _Walls) -> dict[int, int]:
    """Merge duplicate walls in place; returns {wall slot merged away: the slot it merged into}."""
    gone: dict[int, int] = {}
    for k in range(len(walls.index)):
        if k in gone:
            continue
        for j in range(k + 1, len(walls.index)):
            if j in gone:
                continue
            a_lo, a_hi, b_lo, b_hi = walls.lo[k], walls.hi[k], walls.lo[j], walls.hi[j]
            axis = _normal(a_lo, a_hi)
            if axis != _normal(b_lo, b_hi):
                continue
            along = 1 - axis
            lower = min(a_hi[2] - a_lo[2], b_hi[2] - b_lo[2])
            shorter = min(a_hi[along] - a_lo[along], b_hi[along] - b_lo[along])
            if (
                _overlap(a_lo, a_hi, b_lo, b_hi, axis) < -DUPLICATE_GAP_M
                or _overlap(a_lo, a_hi, b_lo, b_hi, along) < DUPLICATE_SHARE * shorter
                or _overlap(a_lo, a_hi, b_lo, b_hi, 2) < DUPLICATE_SHARE * lower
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


def close_corners(walls: _Walls, live: list[int]) -> int:
    """Move open wall ends onto the nearest wall, until every end that can close has; returns
    the number of moves."""
    moved = 0
    for _ in range(CORNER_PASSES):
        moved_this_pass = 0
        for k in live:
            if walls.fixed[k]:
                continue
            axis = 1 - _normal(walls.lo[k], walls.hi[k])  # along the wall's length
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


def _close(walls: _Walls, k: int, axis: int, end: int, j: int) -> None:
    """Move wall k's end (0 low, 1 high, along `axis`) onto wall j."""
    lo, hi = walls.lo[j], walls.hi[j]
    target = walls.close_target(axis, end, j)
    if _normal(lo, hi) == axis and not walls.fixed[j]:
        # The corner must lie on the other wall: lengthen it over this wall's slab.
        normal = 1 - axis
        lo[normal] = min(lo[normal], walls.lo[k][normal])
        hi[normal] = max(hi[normal], walls.hi[k][normal])
    if end == 0:
        walls.lo[k][axis] = min(target, walls.hi[k][axis] - CORNER_MET_M)
    else:
        walls.hi[k][axis] = max(target, walls.lo[k][axis] + CORNER_MET_M)


def close_open_sides(walls: _Walls, live: list[int]) -> list[tuple[int, int, int]]:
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
            normal = _normal(a_lo, a_hi)
            along = 1 - normal
            shorter = min(a_hi[along] - a_lo[along], b_hi[along] - b_lo[along])
            apart = -_overlap(a_lo, a_hi, b_lo, b_hi, normal)
            if (
                normal != _normal(b_lo, b_hi)
                or _overlap(a_lo, a_hi, b_lo, b_hi, along) < DUPLICATE_SHARE * shorter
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
                added.append((_append_wall(walls, lo, hi), a, b))
    return added


def _append_wall(walls: _Walls, lo: np.ndarray, hi: np.ndarray) -> int:
    """A wall slot for a wall the step adds (index None until placed in the layout)."""
    walls.index.append(None)
    walls.lo.append(lo)
    walls.hi.append(hi)
    walls.fixed.append(False)
    return len(walls.index) - 1


def _under(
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


def close_open_facades(
    walls: _Walls, live: list[int], roofs: list[tuple[np.ndarray, np.ndarray]]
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
                return _normal(walls.lo[k], walls.hi[k]) == normal and abs(outer - face) <= FACADE_TOLERANCE_M

            def reaches(k: int) -> bool:
                if _normal(walls.lo[k], walls.hi[k]) != along:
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
                if not _under(lo, hi, normal, roofs):
                    continue
                if extend := [k for k in left if k in line and not walls.fixed[k]]:
                    walls.hi[extend[0]][along] = gap_hi
                elif extend := [k for k in right if k in line and not walls.fixed[k]]:
                    walls.lo[extend[0]][along] = gap_lo
                else:
                    added.append((_append_wall(walls, lo, hi), left[0], right[0]))
                closed += 1
    return closed, added


def _capped_by_terrace(k: int, boxes: list[Box], walls: _Walls, live: list[int]) -> bool:
    """Whether wall k is a terrace's parapet: a floor slab along at least half its length tops
    out within PARAPET_M below its top, and another wall stands on that slab."""
    lo, hi = walls.lo[k], walls.hi[k]
    along = 1 - _normal(lo, hi)
    for slab in (b for b in boxes if b.category == "floor"):
        if not (
            hi[2] - PARAPET_M <= slab.max[2] <= hi[2]
            and _overlap(lo, hi, slab.min, slab.max, along) >= DUPLICATE_SHARE * (hi[along] - lo[along])
        ):
            continue
        if any(
            j != k
            and abs(walls.lo[j][2] - slab.max[2]) <= GROUND_TOLERANCE_M
            and _overlap(walls.lo[j], walls.hi[j], slab.min, slab.max, 0) > 0
            and _overlap(walls.lo[j], walls.hi[j], slab.min, slab.max, 1) > 0
            for j in live
        ):
            return True
    return False


def reach_roofs_over_walls(boxes: list[Box], walls: _Walls, live: list[int], fixed: frozenset[int]) -> int:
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
            normal = _normal(walls.lo[k], walls.hi[k])
            along = 1 - normal
            w_lo, w_hi = walls.lo[k], walls.hi[k]
            if _overlap(w_lo, w_hi, lo, hi, along) < DUPLICATE_SHARE * (w_hi[along] - w_lo[along]) or _under(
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
            boxes[i] = _box("roof", lo, hi)
            widened += 1
    return widened


def trim_roofs_to_eaves(boxes: list[Box], walls: _Walls, live: list[int], fixed: frozenset[int]) -> int:
    """Trim every roof, in place, to EAVES_M beyond the plan of the walls and pillars that carry
    it (those whose plan touches its own, to CORNER_MET_M, and whose bottom is below its base);
    returns how many were trimmed. A roof that nothing carries is left as it is."""
    trimmed = 0
    carriers = _carriers(boxes, walls, live)
    for i, roof in enumerate(boxes):
        if roof.category != "roof" or i in fixed:
            continue
        lo, hi = roof.min.astype(float), roof.max.astype(float)
        under = [
            (c_lo, c_hi)
            for c_lo, c_hi in carriers
            if c_lo[2] <= lo[2] + CORNER_MET_M
            and _overlap(lo, hi, c_lo, c_hi, 0) >= -CORNER_MET_M
            and _overlap(lo, hi, c_lo, c_hi, 1) >= -CORNER_MET_M
        ]
        if not under:
            continue
        eaves_lo = np.min([c_lo[:2] for c_lo, _ in under], axis=0) - EAVES_M
        eaves_hi = np.max([c_hi[:2] for _, c_hi in under], axis=0) + EAVES_M
        if np.all(lo[:2] >= eaves_lo - MOVED_M) and np.all(hi[:2] <= eaves_hi + MOVED_M):
            continue  # within its eaves, to float32 rounding
        lo[:2], hi[:2] = np.maximum(lo[:2], eaves_lo), np.minimum(hi[:2], eaves_hi)
        boxes[i] = _box("roof", lo, hi)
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


def _carried_by(boxes: list[Box], k: int, walls: _Walls, live: list[int], side: int) -> list[int]:
    """What moves with wall slot k when it moves out to its facade on `side` (0 low, 1 high): the
    doors and windows that attach to it, and what hangs on its outer face (a balcony, awning,
    pipe or accessory within CARRIED_M of it, beyond its centre line, and the railings on such
    a balcony)."""
    lo, hi = walls.lo[k], walls.hi[k]
    normal = _normal(lo, hi)
    middle = (lo[normal] + hi[normal]) / 2
    carried = []
    for i, b in enumerate(boxes):
        if b is None:
            continue
        if b.category in OPENINGS:
            if _host(b, walls, live)[0] == k:
                carried.append(i)
        elif (
            "wall" in ATTACH_TARGETS.get(b.category, ())
            and _gap(b.min, b.max, lo, hi) <= CARRIED_M
            and (b.center[normal] > middle if side == 1 else b.center[normal] < middle)
        ):
            carried.append(i)
    balconies = [boxes[i] for i in carried if boxes[i].category == "balcony"]
    carried += [
        i
        for i, b in enumerate(boxes)
        if b is not None
        and b.category == "railing"
        and any(_gap(b.min, b.max, c.min, c.max) <= CORNER_MET_M for c in balconies)
    ]
    return carried


def _facade_walls(
    walls: _Walls, under: list[int], lo: np.ndarray, hi: np.ndarray, normal: int, side: int, reach: float
) -> list[int]:
    """The walls of `under` facing along `normal` whose outer face lies from ROOF_EDGE_REACH_M
    outside the roof lo..hi's edge on `side` (0 low, 1 high) to `reach` inside it."""
    edge = (lo if side == 0 else hi)[normal]
    return [
        k
        for k in under
        if _normal(walls.lo[k], walls.hi[k]) == normal
        and -ROOF_EDGE_REACH_M <= _inset(walls, k, normal, side, edge) <= reach
    ]


def _inset(walls: _Walls, k: int, normal: int, side: int, edge: float) -> float:
    """How far wall slot k's outer face on `side` lies inside a roof edge at `edge`."""
    return float((walls.lo[k][normal] - edge) if side == 0 else (edge - walls.hi[k][normal]))


def _roof_eaves(walls: _Walls, under: list[int], lo: np.ndarray, hi: np.ndarray) -> dict[tuple[int, int], float]:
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
    boxes: list[Box], walls: _Walls, live: list[int], k: int, side: int, line: float, fixed: frozenset[int]
) -> bool:
    """Move wall slot k along its normal until its outer face on `side` lies on `line`, with what
    it carries; False where it, or something it carries, is fixed, or it is already there."""
    normal = _normal(walls.lo[k], walls.hi[k])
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
    boxes: list[Box], walls: _Walls, live: list[int], fixed: frozenset[int] = frozenset()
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
            and min(_overlap(walls.lo[k], walls.hi[k], lo, hi, axis) for axis in (0, 1)) >= -ROOF_EDGE_REACH_M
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
                    added.append((_append_wall(walls, w_lo, w_hi), r))
                    under.append(added[-1][0])
    return changed, added


def roof_bare_wings(boxes: list[Box], walls: _Walls, live: list[int]) -> list[tuple[Box, list[int]]]:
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
        if not _under(walls.lo[k], walls.hi[k], _normal(walls.lo[k], walls.hi[k]), roofs)
        and not _capped_by_terrace(k, boxes, walls, live)
    ]
    groups: list[list[int]] = []
    for k in bare:
        touching = [
            g for g in groups if any(_gap(walls.lo[k], walls.hi[k], walls.lo[j], walls.hi[j]) <= CARRIED_M for j in g)
        ]
        merged = [k] + [j for g in touching for j in g]
        groups = [g for g in groups if g not in touching] + [merged]
    out = []
    for group in (g for g in groups if len(g) >= 2):
        lo = np.min([walls.lo[k] for k in group], axis=0)
        hi = np.max([walls.hi[k] for k in group], axis=0)
        lo[2], hi[2] = hi[2], hi[2] + PORCH_ROOF_M
        roof = _box("roof", lo, hi)
        if all(
            _plan_share(roof, other) <= ROOF_INSIDE_SHARE and _plan_share(other, roof) <= ROOF_INSIDE_SHARE
            for other in [*(_box("roof", r_lo, r_hi) for r_lo, r_hi in roofs), *(r for r, _ in out)]
        ):
            out.append((roof, sorted(group)))  # no roof it adds stands within another, nor one within it
    return out


def raise_walls_to_roofs(walls: _Walls, live: list[int], roofs: list[tuple[np.ndarray, np.ndarray]]) -> int:
    """Raise every wall under a roof whose top is below the lowest such roof's base, in place;
    returns how many."""
    raised = 0
    for k in live:
        over = _under(walls.lo[k], walls.hi[k], _normal(walls.lo[k], walls.hi[k]), roofs)
        if walls.fixed[k] or not over:
            continue
        base = min(float(roofs[r][0][2]) for r in over)
        if walls.hi[k][2] < base - CORNER_MET_M:
            walls.hi[k][2] = base
            raised += 1
    return raised


def lower_walls_onto_supports(boxes: list[Box], walls: _Walls, live: list[int], ground: float) -> int:
    """Lower every wall that stands on nothing onto the highest floor or wall top below it (or
    the ground), in place; returns how many."""
    floors = [(b.min, b.max) for b in boxes if b.category == "floor"]
    lowered = 0
    for k in live:
        lo, hi = walls.lo[k], walls.hi[k]
        if walls.fixed[k] or lo[2] - ground <= GROUND_TOLERANCE_M:
            continue
        along = 1 - _normal(lo, hi)
        under = [
            (t_lo, t_hi)
            for t_lo, t_hi in floors + [(walls.lo[j], walls.hi[j]) for j in live if j != k]
            if _overlap(lo, hi, t_lo, t_hi, along) >= DUPLICATE_SHARE * (hi[along] - lo[along])
            and _overlap(lo, hi, t_lo, t_hi, 1 - along) > 0
        ]
        if any(t_lo[2] - GROUND_TOLERANCE_M <= lo[2] <= t_hi[2] + GROUND_TOLERANCE_M for t_lo, t_hi in under):
            continue  # it stands on that, or in it
        lo[2] = max([ground, *(float(t_hi[2]) for _, t_hi in under if t_hi[2] < lo[2])])
        lowered += 1
    return lowered


def ground_raised_facades(boxes: list[Box], walls: _Walls, live: list[int]) -> int:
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
        normal = _normal(lo, hi)
        along = 1 - normal
        on_side = (
            lo[normal] - plan_lo[normal] <= FACADE_TOLERANCE_M or plan_hi[normal] - hi[normal] <= FACADE_TOLERANCE_M
        )
        if walls.fixed[k] or lo[2] - lowest <= STILTS_M or not on_side:
            continue
        if any(
            p_lo[2] < lo[2] - PIER_M
            and _overlap(lo, hi, p_lo, p_hi, normal) >= -PIER_M
            and _overlap(lo, hi, p_lo, p_hi, along) >= DUPLICATE_SHARE * (hi[along] - lo[along])
            for p_lo, p_hi in [*((walls.lo[j], walls.hi[j]) for j in live if j != k), *pillars]
        ):
            continue
        lo[2] = lowest
        lowered += 1
    return lowered


def _carriers(boxes: list[Box], walls: _Walls, live: list[int]) -> list[tuple[np.ndarray, np.ndarray]]:
    """What a roof rests on: the walls and porch pillars."""
    return [(walls.lo[k], walls.hi[k]) for k in live] + [(b.min, b.max) for b in boxes if b.category == "pillar"]


def _highest_under(roof: Box, carriers: list[tuple[np.ndarray, np.ndarray]]) -> float | None:
    """The highest top of the carriers under a roof; boxes that only touch its edge in plan are
    not under it."""
    lo, hi = roof.min, roof.max
    under = [
        float(c_hi[2])
        for c_lo, c_hi in carriers
        if _overlap(lo, hi, c_lo, c_hi, 0) > CORNER_MET_M and _overlap(lo, hi, c_lo, c_hi, 1) > CORNER_MET_M
    ]
    return max(under) if under else None


def seat_roofs(boxes: list[Box], walls: _Walls, live: list[int], fixed: frozenset[int] = frozenset()) -> int:
    """Seat roofs on the highest wall (or porch pillar) under them, in place: a hovering roof comes
    down, one that walls pierce goes up. Returns how many moved."""
    carriers = _carriers(boxes, walls, live)
    seated = 0
    for i, roof in enumerate(boxes):
        if roof.category != "roof" or i in fixed:
            continue
        top = _highest_under(roof, carriers)
        if top is None:
            continue
        drop = float(roof.min[2]) - top
        if CORNER_MET_M < abs(drop) <= ROOF_TOLERANCE_M:
            shift = np.array([0.0, 0.0, -drop])
            boxes[i] = _box("roof", roof.min + shift, roof.max + shift)
            seated += 1
    return seated


def lift_pierced_roofs(boxes: list[Box], walls: _Walls, live: list[int], fixed: frozenset[int]) -> int:
    """Raise each roof, not fixed, that walls under its plan (`_under`, not grown) pierce by more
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
            and _under(walls.lo[k], walls.hi[k], _normal(walls.lo[k], walls.hi[k]), plan, grow=0.0)
        ]
        if tops and max(tops) - float(roof.min[2]) > ROOF_TOLERANCE_M:
            shift = np.array([0.0, 0.0, max(tops) - float(roof.min[2])])
            boxes[i] = _box("roof", roof.min + shift, roof.max + shift)
            lifted += 1
    return lifted


def clip_floors(boxes: list[Box], walls: _Walls, live: list[int], fixed: frozenset[int]) -> tuple[int, list[int]]:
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
        boxes[i] = _box("floor", lo, hi)
        clipped += 1
    return clipped, outside


def detached_floors(
    boxes: list[Box], walls: _Walls, live: list[int], fixed: frozenset[int], removed: set[int]
) -> list[tuple[int, float]]:
    """(index, gap to the nearest wall in metres) of each floor slab, not fixed, farther than
    DETACHED_SLAB_M from every wall."""
    out = []
    for i, box in enumerate(boxes):
        if box.category != "floor" or i in fixed or i in removed:
            continue
        nearest = min((_gap(box.min, box.max, walls.lo[k], walls.hi[k]) for k in live), default=np.inf)
        if nearest > DETACHED_SLAB_M:
            out.append((i, nearest))
    return out


def _nearest_wall(gap: float) -> str:
    return "no wall in the layout" if not np.isfinite(gap) else f"{gap:.1f} m from the nearest wall"


def _open_face(walls: _Walls, live: list[int], k: int, bottom: float, top: float) -> tuple[float, float]:
    """The span along wall k's face between the walls meeting its ends at right angles (touching
    it, standing between heights `bottom` and `top`): the part of the face a window shows in."""
    lo, hi = walls.lo[k], walls.hi[k]
    normal = _normal(lo, hi)
    along = 1 - normal
    middle = (lo[along] + hi[along]) / 2
    start, end = float(lo[along]), float(hi[along])
    for j in live:
        j_lo, j_hi = walls.lo[j], walls.hi[j]
        if (
            j == k
            or _normal(j_lo, j_hi) == normal
            or _gap(lo, hi, j_lo, j_hi) > MOVED_M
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
    axis = _normal(wall_lo, wall_hi)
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
    return _box(opening.category, lo, hi)


def clear_of_corners(opening: Box, walls: _Walls, live: list[int], k: int) -> Box:
    """A snapped opening on wall k reaching more than CORNER_REACH_M past its open face
    (`_open_face`) moved into it, shortened where the face is shorter (to no less than
    MIN_OPENING_M's width); any other returned as it is."""
    start, end = _open_face(walls, live, k, float(opening.min[2]), float(opening.max[2]))
    along = 1 - _normal(walls.lo[k], walls.hi[k])
    lo, hi = opening.min.astype(float), opening.max.astype(float)
    if max(start - lo[along], hi[along] - end) <= CORNER_REACH_M:
        return opening
    size = max(MIN_OPENING_M[opening.category][0], min(hi[along] - lo[along], end - start))
    lo[along] = float(np.clip(lo[along], start, max(start, end - size)))
    hi[along] = lo[along] + size
    return _box(opening.category, lo, hi)


def lower_high_doors(
    boxes: list[Box], hosts: dict[int, int], walls: _Walls, fixed: frozenset[int], removed: set[int]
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
            and _gap(b.min, b.max, door.min, door.max) <= PIER_M
            for j, b in enumerate(boxes)
        ):
            continue
        floor = _ground_floor(boxes, removed, walls.lo[k], walls.hi[k], DOOR_SILL_MOST_M)
        boxes[i] = Box(
            category="door", center=(door.center[0], door.center[1], floor + door.size[2] / 2), size=door.size
        )
        lowered += 1
    return lowered


def align_openings(boxes: list[Box], hosts: dict[int, int], walls: _Walls, fixed: frozenset[int]) -> int:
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
        along = 1 - _normal(walls.lo[k], walls.hi[k])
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
            boxes[i] = _box(boxes[i].category, new_lo, new_hi)
            moved += 1
    return moved


def align_columns_across_rows(boxes: list[Box], hosts: dict[int, int], walls: _Walls, fixed: frozenset[int]) -> int:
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
        along = 1 - _normal(walls.lo[k], walls.hi[k])
        rows = sorted(
            clusters(members, ALIGN_TOLERANCE_M, key=lambda i: float(boxes[i].min[2])),
            key=lambda row: (-len(row), float(boxes[row[0]].min[2])),
        )
        if len(rows) < 2:
            continue
        columns: list[tuple[float, float]] = []  # (centre, width) of the windows placed
        for row in rows:
            placed = []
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
                    and all(_overlap(lo, hi, boxes[j].min, boxes[j].max, along) <= -PIER_M + MOVED_M for j in placed)
                    and _clear_of(
                        lo,
                        hi,
                        [(boxes[j].min, boxes[j].max) for j, w in hosts.items() if w == k and j not in row],
                        along,
                    )
                )
                if abs(target - centre) > MOVED_M and fits:
                    boxes[i] = _box("window", lo, hi)
                    moved += 1
                else:
                    target = centre
                placed.append(i)
                columns.append((target, width))
    return moved


def stacked_roofs(
    boxes: list[Box], fixed: frozenset[int], removed: set[int], carriers: list[tuple[np.ndarray, np.ndarray]]
) -> list[tuple[int, int]]:
    """(roof to drop, the roof it stands within) for each roof, not fixed, more than
    ROOF_INSIDE_SHARE of whose plan lies inside a roof judged before it: roofs resting on the
    walls first, then larger ones, so a dropped roof hides nothing."""

    def resting(i: int) -> bool:
        top = _highest_under(boxes[i], carriers)
        return top is not None and abs(float(boxes[i].min[2]) - top) <= CORNER_MET_M

    roofs = sorted(
        (i for i, b in enumerate(boxes) if b.category == "roof" and i not in removed),
        key=lambda i: (not resting(i), -float(boxes[i].size[0] * boxes[i].size[1]), i),
    )
    return _within_earlier(boxes, roofs, fixed, lambda i, j: _plan_share(boxes[i], boxes[j]) > ROOF_INSIDE_SHARE)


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
    return _within_earlier(
        boxes,
        slabs,
        fixed,
        lambda i, j: abs(float(boxes[i].max[2] - boxes[j].max[2])) < gap and _plan_share(boxes[i], boxes[j]) > share,
    )


def stacked_stairs(boxes: list[Box], fixed: frozenset[int], removed: set[int]) -> list[tuple[int, int]]:
    """(stair to drop, the stair it doubles) for each stair, not fixed, more than DUPLICATE_SHARE
    of whose plan lies inside a larger stair's, at any height: the grammar's stairs never
    overlap in plan (400 buildings), the model draws one entrance as two to four."""
    stairs = sorted(
        (i for i, b in enumerate(boxes) if b.category == "stair" and i not in removed),
        key=lambda i: (-float(boxes[i].size[0] * boxes[i].size[1]), i),
    )
    return _within_earlier(boxes, stairs, fixed, lambda i, j: _plan_share(boxes[i], boxes[j]) > DUPLICATE_SHARE)


def _plan_share(box: Box, other: Box) -> float:
    """The share of `box`'s plan that lies inside `other`'s."""
    plan = float(box.size[0] * box.size[1])
    inside = max(0.0, _overlap(box.min, box.max, other.min, other.max, 0)) * max(
        0.0, _overlap(box.min, box.max, other.min, other.max, 1)
    )
    return inside / plan if plan > 0 else 0.0


def _within_earlier(boxes: list[Box], order: list[int], fixed: frozenset[int], doubles) -> list[tuple[int, int]]:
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


def _standing_on(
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


def ground_stairs(boxes: list[Box], fixed: frozenset[int], removed: set[int], ground: float) -> int:
    """In place: each stair, not fixed, whose bottom lies above the ground and on nothing (no
    floor, roof, balcony or other stair top under its plan centre within GROUND_TOLERANCE_M) is
    lowered onto the highest such top below it, or the ground, keeping its height. Returns how
    many moved. The grammar's 205 stairs over 400 buildings all stand on one."""
    lowered = 0
    for i, stair in enumerate(boxes):
        if stair.category != "stair" or i in fixed or i in removed:
            continue
        standing_on = _standing_on(
            boxes, stair.center, float(stair.min[2]), ground, ("floor", "roof", "balcony", "stair"), removed | {i}
        )
        if stair.min[2] - standing_on > GROUND_TOLERANCE_M:
            centre = np.asarray(stair.center, dtype=float)
            centre[2] -= float(stair.min[2]) - standing_on
            boxes[i] = Box(category="stair", center=tuple(centre.tolist()), size=stair.size)
            lowered += 1
    return lowered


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
        standing_on = _standing_on(boxes, pillar.center, float(lo[2]), ground, ("floor", "stair"), set())
        if lo[2] - standing_on > GROUND_TOLERANCE_M:
            lo[2] = standing_on
        if not (np.allclose(lo, pillar.min, atol=CORNER_MET_M) and np.allclose(hi, pillar.max, atol=CORNER_MET_M)):
            boxes[i] = _box("pillar", lo, hi)
            seated += 1
        roof = boxes[j]
        if j not in fixed and (
            np.any(lo[:2] < roof.min[:2] - CORNER_MET_M) or np.any(hi[:2] > roof.max[:2] + CORNER_MET_M)
        ):
            r_lo, r_hi = roof.min.astype(float), roof.max.astype(float)
            r_lo[:2], r_hi[:2] = np.minimum(r_lo[:2], lo[:2]), np.maximum(r_hi[:2], hi[:2])
            boxes[j] = _box("roof", r_lo, r_hi)
    return seated, out


def porch_roofs(
    boxes: list[Box], walls: _Walls, live: list[int], pillars: list[int]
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
            normal = _normal(walls.lo[k], walls.hi[k])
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
        normal = _normal(walls.lo[k], walls.hi[k])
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
            boxes[i] = _box("pillar", boxes[i].min, hi)
        lo, hi = np.zeros(3), np.zeros(3)
        lo[along] = min(float(boxes[i].min[along]) for i in group)
        hi[along] = max(float(boxes[i].max[along]) for i in group)
        if outward:
            lo[normal], hi[normal] = walls.hi[k][normal], max(float(boxes[i].max[normal]) for i in group)
        else:
            lo[normal], hi[normal] = min(float(boxes[i].min[normal]) for i in group), walls.lo[k][normal]
        lo[2], hi[2] = top, top + PORCH_ROOF_M
        out.append((_box("roof", lo, hi), sorted(group), k))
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
            gaps = [_gap(box.min, box.max, boxes[j].min, boxes[j].max) for j in targets]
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
            target = boxes[min((j for j in within if boxes[j].category == preferred), key=within.get)]
            move = _touching_move(box, target)
            if category == "chimney":
                move += _into_plan(_box(category, box.min + move, box.max + move), target)
            if category == "balcony":
                _shift_with_railings(boxes, i, move, fixed, removed)
            else:
                boxes[i] = _box(category, box.min + move, box.max + move)
            moved += 1
    return moved, unattached


def _walled_in(walls: list[Box], wall: Box, side: int, box: Box) -> bool:
    """Whether another wall parallel to `wall` stands on its `side` (+1 or -1 along its normal)
    across `box`'s span along it and height: that side of the wall is inside the building."""
    normal = _normal(wall.min, wall.max)
    return any(
        w is not wall
        and _normal(w.min, w.max) == normal
        and (w.min[normal] >= wall.max[normal] - MOVED_M if side > 0 else w.max[normal] <= wall.min[normal] + MOVED_M)
        and _overlap(box.min, box.max, w.min, w.max, 1 - normal) > 0
        and _overlap(box.min, box.max, w.min, w.max, 2) > 0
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
            (_overlap(balcony.min, balcony.max, w.min, w.max, 1 - _normal(w.min, w.max)), j)
            for j, w in enumerate(walls)
            if _gap(balcony.min, balcony.max, w.min, w.max) <= CORNER_MET_M
        ]
        runs = [(run, j) for run, j in runs if run > 0]
        if not runs:
            continue
        wall = walls[max(runs)[1]]
        normal = _normal(wall.min, wall.max)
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
        balcony = min(balconies, key=lambda b: _gap(railing.min, railing.max, b.min, b.max))
        if _gap(railing.min, railing.max, balcony.min, balcony.max) > CORNER_MET_M:
            continue
        lo, hi = balcony.min.astype(float).copy(), balcony.max.astype(float).copy()
        lo[2] = hi[2]
        hi[2] = lo[2] + float(np.clip(railing.size[2], *RAILING_HEIGHT_M))
        if not (np.allclose(lo, railing.min, atol=MOVED_M) and np.allclose(hi, railing.max, atol=MOVED_M)):
            boxes[i] = _box("railing", lo, hi)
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
            boxes[i] = _box("balcony", lo, hi)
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
        if any(_gap(r.min, r.max, balcony.min, balcony.max) <= CORNER_MET_M for r in railings):
            continue
        lo, hi = balcony.min.astype(float).copy(), balcony.max.astype(float).copy()
        lo[2] = hi[2]
        hi[2] = lo[2] + RAILING_HEIGHT_M[0]
        railing = _box("railing", lo, hi)
        if not any(_iou(railing, r) > DUPLICATE_IOU for r in railings):  # step 8 would drop it again
            out.append((railing, i))
    return out


def _free_start(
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
    boxes: list[Box], hosts: dict[int, int], walls: _Walls, fixed: frozenset[int], removed: set[int]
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
        normal = _normal(w_lo, w_hi)
        along = 1 - normal
        end_margin = PIER_M + float(w_hi[normal] - w_lo[normal])
        area = {i: float(boxes[i].size[along] * boxes[i].size[2]) for i in members}
        kept: list[int] = []
        dropped: set[int] = set()
        for i in sorted(members, key=lambda i: (i not in fixed, -area[i], i)):
            lo, hi = boxes[i].min.astype(float), boxes[i].max.astype(float)
            other = next(
                (j for j in kept if all(_overlap(lo, hi, boxes[j].min, boxes[j].max, a) > MOVED_M for a in (along, 2))),
                None,
            )
            if other is None or i in fixed:
                kept.append(i)
                continue
            # Clear of every other opening in its row, placed or not: it lands on none of them.
            same_row = [
                j
                for j in members
                if j != i and j not in dropped and _overlap(lo, hi, boxes[j].min, boxes[j].max, 2) > MOVED_M
            ]
            place = None
            drawn = hi[along] - lo[along]
            taken = [(float(boxes[j].min[along]), float(boxes[j].max[along])) for j in same_row]
            for width in dict.fromkeys((drawn, min(drawn, MIN_OPENING_M[boxes[i].category][0]))):
                start = _free_start(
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
            boxes[i] = _box(boxes[i].category, lo, hi)
            kept.append(i)
            moved += 1
    return moved, out


def bring_openings_to_facades(
    boxes: list[Box], hosts: dict[int, int], walls: _Walls, live: list[int], fixed: frozenset[int], removed: set[int]
) -> int:
    """Step 9, in place: each window or door, not fixed, in a wall inside the building (`_inner`) moves
    onto the nearest outer wall parallel to it whose face spans its place along and its height,
    at that place, where it stays PIER_M clear of every opening there and PIER_M plus the wall's
    thickness inside its ends. Returns how many moved. The model drew a second skin of walls
    behind its facades and put its windows in it: 29 % of the openings best of 8 chose for 40 val
    prompts, against the grammar's 0.4 %."""
    roofs = _roof_plans(boxes, removed)
    inner = {k for k in live if _inner(walls, k, live, roofs)}
    outer = [k for k in live if k not in inner]
    moved = 0
    for i in sorted(hosts):
        k = hosts[i]
        if k not in inner or i in fixed or i in removed or boxes[i].category not in OPENINGS:
            continue
        lo, hi = boxes[i].min.astype(float).copy(), boxes[i].max.astype(float).copy()
        normal = _normal(walls.lo[k], walls.hi[k])
        along = 1 - normal
        facades = sorted(
            (abs(float((walls.lo[j][normal] + walls.hi[j][normal]) - (lo[normal] + hi[normal]))) / 2, j)
            for j in outer
            if _normal(walls.lo[j], walls.hi[j]) == normal
        )
        for _, j in facades:
            f_lo, f_hi = walls.lo[j], walls.hi[j]
            end_margin = PIER_M + float(f_hi[normal] - f_lo[normal])
            if _in_face(lo, hi, f_lo, f_hi, along, end_margin) and _clear_of(
                lo, hi, [(boxes[o].min, boxes[o].max) for o, w in hosts.items() if w == j and o not in removed], along
            ):
                lo[normal], hi[normal] = f_lo[normal], f_hi[normal]
                boxes[i] = _box(boxes[i].category, lo, hi)
                hosts[i] = j
                moved += 1
                break
    return moved


def even_row_widths(
    boxes: list[Box], hosts: dict[int, int], walls: _Walls, fixed: frozenset[int], removed: set[int]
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
        normal = _normal(w_lo, w_hi)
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
                if _in_face(lo, hi, w_lo, w_hi, along, end_margin) and _clear_of(lo, hi, others, along):
                    boxes[i] = _box("window", lo, hi)
                    widened += 1
    return widened


def complete_window_grids(
    boxes: list[Box], hosts: dict[int, int], walls: _Walls, removed: set[int]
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
        normal = _normal(w_lo, w_hi)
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
                if _in_face(lo, hi, w_lo, w_hi, along, end_margin) and _clear_of(lo, hi, openings, along):
                    openings.append((lo, hi))
                    out.append((k, _box("window", lo, hi), column[0], row[0]))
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
    normal = _normal(lo, hi)
    tops = sorted(
        float(b.max[2])
        for i, b in enumerate(boxes)
        if i not in removed
        and b.category == "floor"
        and lo[2] + MIN_STOREY_M <= b.max[2] <= hi[2] - MIN_STOREY_M
        and _overlap(lo, hi, b.min, b.max, 1 - normal) > 0
        and _overlap(lo, hi, b.min, b.max, normal) >= -SLAB_REACH_M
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
    boxes: list[Box], hosts: dict[int, int], walls: _Walls, removed: set[int], storey_m: float | None = None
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
        normal = _normal(w_lo, w_hi)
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
                if inside and _clear_of(lo, hi, openings, along):
                    openings.append((lo, hi))
                    sills.append(float(lo[2]))
                    out.append((k, _box("window", lo, hi), i, a))
    return out


def dress_added_facades(
    boxes: list[Box], hosts: dict[int, int], walls: _Walls, removed: set[int], added: list[int]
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
        normal = _normal(lo, hi)
        along = 1 - normal
        across = [
            j
            for j, members in by_wall.items()
            if j != k
            and _normal(walls.lo[j], walls.hi[j]) == normal
            and -_overlap(lo, hi, walls.lo[j], walls.hi[j], normal) >= SIDE_MIN_M
            and any(boxes[i].category == "window" for i in members)
        ]
        if not across:
            continue
        j = max(across, key=lambda j: _overlap(lo, hi, walls.lo[j], walls.hi[j], along))
        end_margin = PIER_M + float(hi[normal] - lo[normal])
        placed: list[tuple[np.ndarray, np.ndarray]] = []
        for i in sorted(i for i in by_wall[j] if boxes[i].category == "window"):
            w_lo, w_hi = boxes[i].min.astype(float).copy(), boxes[i].max.astype(float).copy()
            w_lo[normal], w_hi[normal] = lo[normal], hi[normal]
            if _in_face(w_lo, w_hi, lo, hi, along, end_margin) and _clear_of(w_lo, w_hi, placed, along):
                placed.append((w_lo, w_hi))
                out.append((k, _box("window", w_lo, w_hi), i))
    return out


def _roof_plans(boxes: list[Box], removed: set[int] = frozenset()) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(b.min, b.max) for i, b in enumerate(boxes) if b is not None and b.category == "roof" and i not in removed]


def _inner(walls: _Walls, k: int, live: list[int], roofs: list[tuple[np.ndarray, np.ndarray]]) -> bool:
    """Whether wall k stands inside the building: at more than half of INNER_SAMPLES points along
    it, at its first storey's mid height, another wall overlapping that point stands on each
    side of it along its normal, with a roof over the space between on both sides where the
    layout has a roof. (A courtyard's walls, and a U's in its notch, have walls beyond them
    across open sky; with no roof at all the walls alone decide, so that leaving the roof out
    never hides nothing.)"""
    lo, hi = walls.lo[k], walls.hi[k]
    normal = _normal(lo, hi)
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


def hidden_openings(boxes: list[Box]) -> int:
    """How many doors and windows among `boxes` open in a wall standing inside the building
    (`_inner`), where no one sees them: the grammar's 400 buildings have 0.35 such walls each and
    0.05 openings on them (0.4 % of their openings)."""
    walls = _Walls(boxes)
    live = list(range(len(walls.index)))
    roofs = _roof_plans(boxes)
    inner = {k for k in live if _inner(walls, k, live, roofs)}
    return sum(_host(b, walls, live)[0] in inner for b in boxes if b.category in OPENINGS) if inner else 0


def _storey_m(walls: _Walls, live: list[int], storeys: int | None) -> float | None:
    """The walls' height over the storeys a prompt states, or None where it states none."""
    if not storeys or not live:
        return None
    return (max(float(walls.hi[k][2]) for k in live) - min(float(walls.lo[k][2]) for k in live)) / storeys


def bare_storeys(boxes: list[Box], storeys: int | None = None) -> tuple[int, int]:
    """(storeys of the walls with a window, how many of them have no door or window), storeys
    read as step 12 reads them (tall ones cut for `storeys`, the count a prompt states): what
    the val sweeps of that step count. The grammar's 400 buildings have none bare."""
    walls = _Walls(boxes)
    live = list(range(len(walls.index)))
    storey_m = _storey_m(walls, live, storeys)
    hosted: dict[int, list[Box]] = {}
    for b in boxes:
        if b.category in OPENINGS:
            k, _ = _host(b, walls, live)
            if k is not None:
                hosted.setdefault(k, []).append(b)
    total = bare = 0
    for k, openings in hosted.items():
        bands = _storeys(boxes, set(), walls.lo[k], walls.hi[k], storey_m)
        if len(bands) < 2 or not any(o.category == "window" for o in openings):
            continue
        for a, b in bands:
            total += 1
            bare += not any(min(b, o.max[2]) - max(a, o.min[2]) > PIER_M for o in openings)
    return total, bare


def _ground_floor(boxes: list[Box], removed: set[int], lo: np.ndarray, hi: np.ndarray, reach: float = PIER_M) -> float:
    """The ground storey's floor at wall lo..hi: the highest top of a slab across or beside it
    (within SLAB_REACH_M) that lies at most `reach` above its bottom, else its bottom."""
    normal = _normal(lo, hi)
    return max(
        (
            float(b.max[2])
            for i, b in enumerate(boxes)
            if i not in removed
            and b.category == "floor"
            and lo[2] <= b.max[2] <= lo[2] + reach
            and _overlap(lo, hi, b.min, b.max, 1 - normal) > 0
            and _overlap(lo, hi, b.min, b.max, normal) >= -SLAB_REACH_M
        ),
        default=float(lo[2]),
    )


def _outer_walls(boxes: list[Box], walls: _Walls, live: list[int], removed: set[int]) -> list[int]:
    """The walls a door may open in: outer ones (not `_inner`) standing lowest (on the ground,
    or on a plinth slab)."""
    if not live:
        return []
    lowest = min(float(walls.lo[k][2]) for k in live)
    roofs = _roof_plans(boxes, removed)
    return [k for k in live if walls.lo[k][2] <= lowest + GROUND_TOLERANCE_M and not _inner(walls, k, live, roofs)]


def _door_on(
    boxes: list[Box],
    hosts: dict[int, int],
    walls: _Walls,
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
    normal = _normal(lo, hi)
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
        start = _free_start(
            float(lo[along]) + end_margin, float(hi[along]) - end_margin, width, wanted - width / 2, taken
        )
        if start is not None:
            lo[along], hi[along] = start, start + width
            lo[2], hi[2] = sill, sill + height
            return _box("door", lo, hi), given_up
    return None


def lead_stairs_to_doors(
    boxes: list[Box], hosts: dict[int, int], walls: _Walls, live: list[int], removed: set[int], fixed: frozenset[int]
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
        if any(_gap(stair.min, stair.max, boxes[j].min, boxes[j].max) <= CORNER_MET_M for j in doors):
            continue
        reach = sorted(
            (_gap(stair.min, stair.max, walls.lo[k], walls.hi[k]), k)
            for k in outer
            if stair.max[2] - walls.lo[k][2] <= DOOR_SILL_MOST_M
        )
        if not reach or reach[0][0] > STAIR_REACH_M:
            continue
        k = reach[0][1]
        along = 1 - _normal(walls.lo[k], walls.hi[k])
        beside = sorted(
            (abs(boxes[j].center[along] - stair.center[along]), j)
            for j in doors
            if hosts.get(j) == k and boxes[j].min[2] <= stair.max[2] + PIER_M
        )
        if beside and beside[0][0] <= STAIR_SLIDE_M:
            if i not in fixed and beside[0][0] > MOVED_M:  # one already centred on it stays
                move = np.zeros(3)
                move[along] = boxes[beside[0][1]].center[along] - stair.center[along]
                boxes[i] = _box("stair", stair.min + move, stair.max + move)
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
    walls: _Walls,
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
            along = 1 - _normal(lo, hi)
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


def _host(opening: Box, walls: _Walls, live: list[int]) -> tuple[int | None, float]:
    """The wall slot an opening attaches to (the nearest within OPENING_TOLERANCE_M, nearest
    slab first among those it touches), and its distance to the nearest wall."""
    lo, hi = opening.min, opening.max
    ranked = []
    for k in live:
        w_lo, w_hi = walls.lo[k], walls.hi[k]
        axis = _normal(w_lo, w_hi)
        off_slab = abs((lo[axis] + hi[axis]) / 2 - (w_lo[axis] + w_hi[axis]) / 2)
        ranked.append((_gap(lo, hi, w_lo, w_hi), off_slab, k))
    if not ranked:
        return None, np.inf
    gap, _, k = min(ranked)
    return (k if gap <= OPENING_TOLERANCE_M else None), gap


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

    walls = _Walls(boxes, fixed)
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
        out.append(None)
        live.append(k)
    roof_plans = [(b.min, b.max) for b in out[: len(boxes)] if b.category == "roof"]
    facades, facade_walls = close_open_facades(walls, live, roof_plans)
    for k, a, b in facade_walls:
        walls.index[k] = len(out)
        reasons[len(out)] = (
            f"the wall closing the open facade under the roof between "
            f"{wall_name(walls.index[a])} and {wall_name(walls.index[b])}"
        )
        out.append(None)
        live.append(k)
    for k in live:
        if walls.index[k] >= len(boxes):
            out[walls.index[k]] = _box("wall", walls.lo[k], walls.hi[k])
    roofs = seat_roofs(out, walls, live, fixed) + lift_pierced_roofs(out, walls, live, fixed)
    widened = reach_roofs_over_walls(out, walls, live, fixed)
    trimmed = trim_roofs_to_eaves(out, walls, live, fixed)
    edges, edge_walls = close_roof_edges(out, walls, live, fixed)
    for k, r in edge_walls:
        walls.index[k] = len(out)
        reasons[len(out)] = f"the facade under the open edge of {names[r]}"
        out.append(_box("wall", walls.lo[k], walls.hi[k]))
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
            out[i] = _box("wall", walls.lo[k], walls.hi[k])
    floors, outside = clip_floors(out, walls, live, fixed)
    dropped: list[DroppedBox] = []
    removed = {walls.index[k] for k in gone}
    for k, into in gone.items():
        dropped.append(
            DroppedBox(
                id=names[walls.index[k]],
                category="wall",
                kind="duplicate",
                reason=f"a duplicate of {names[walls.index[into]]}, merged into it",
            )
        )
    for i in outside:
        dropped.append(DroppedBox(id=names[i], category="floor", kind="unattached", reason="outside the walls' plan"))
        removed.add(i)
    for i, nearest in detached_floors(out, walls, live, fixed, removed):
        dropped.append(
            DroppedBox(
                id=names[i], category="floor", kind="unattached", reason=f"touches no wall: {_nearest_wall(nearest)}"
            )
        )
        removed.add(i)
    snapped = 0
    hosts: dict[int, int] = {}
    for i, box in enumerate(out):
        if box.category not in OPENINGS:
            continue
        host, nearest = _host(box, walls, live)
        if i in fixed:
            if host is not None:
                hosts[i] = host
            continue
        if host is None:
            dropped.append(
                DroppedBox(id=names[i], category=box.category, kind="unattached", reason=_nearest_wall(nearest))
            )
            removed.add(i)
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
        dropped.append(
            DroppedBox(id=names[i], category="stair", kind="duplicate", reason=f"stands over {names[within]}'s plan")
        )
        removed.add(i)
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
                and _iou(out[j], box) > DUPLICATE_IOU
                and not (i in fixed and j in fixed)
            ),
            None,
        )
        if twin is not None:
            copy, kept = (twin, i) if i in fixed else (i, twin)  # a fixed box is the one kept
            dropped.append(
                DroppedBox(
                    id=names[copy], category=box.category, kind="duplicate", reason=f"a duplicate of {names[kept]}"
                )
            )
            removed.add(copy)
    for i, within in stacked_roofs(out, fixed, removed, _carriers(out, walls, live)):
        dropped.append(
            DroppedBox(
                id=names[i], category="roof", kind="duplicate", reason=f"stands within {box_name(within)} in plan"
            )
        )
        removed.add(i)
    for i, within in stacked_slabs(out, fixed, removed):
        dropped.append(
            DroppedBox(
                id=names[i], category="floor", kind="duplicate", reason=f"a second slab of {names[within]}'s floor"
            )
        )
        removed.add(i)
    for i, within in stacked_balconies(out, fixed, removed):
        dropped.append(
            DroppedBox(
                id=names[i],
                category="balcony",
                kind="duplicate",
                reason=f"within a storey of {names[within]}, over or under it",
            )
        )
        removed.add(i)
    ground = _ground(boxes, fixed)
    for i in ground_balconies(out, fixed, removed, ground):
        dropped.append(
            DroppedBox(
                id=names[i],
                category="balcony",
                kind="unattached",
                reason=f"starts {out[i].min[2] - ground:.1f} m up, on the ground storey",
            )
        )
        removed.add(i)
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
            dropped.append(DroppedBox(id=names[i], category="pillar", kind="unattached", reason=why))
            removed.add(i)
    attached, unattachable = attach_attachables(out, fixed, removed)
    for i, why in unattachable:
        dropped.append(DroppedBox(id=names[i], category=out[i].category, kind="unattached", reason=why))
        removed.add(i)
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
        dropped.append(
            DroppedBox(
                id=names[i],
                category=out[i].category,
                kind="overlapping",
                reason=f"overlaps {names[other]} on {wall_name(walls.index[hosts[i]])}, "
                "with no free place on that wall",
            )
        )
        removed.add(i)
    cleared += bring_openings_to_facades(out, hosts, walls, live, fixed, removed)
    aligned += even_row_widths(out, hosts, walls, fixed, removed)
    for k, window, column, row in complete_window_grids(out, hosts, walls, removed):
        reasons[len(out)] = (
            f"completes the window grid of {wall_name(walls.index[k])}: the column of "
            f"{names[column]}, the row of {names[row]}"
        )
        hosts[len(out)] = k
        out.append(window)
    for k, window, repeated, floor in repeat_window_rows(out, hosts, walls, removed, _storey_m(walls, live, storeys)):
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
            dropped.append(
                DroppedBox(
                    id=names[given_up],
                    category="window",
                    kind="replaced",
                    reason=f"gave its place to the door on {wall_name(walls.index[k])}",
                )
            )
            removed.add(given_up)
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
