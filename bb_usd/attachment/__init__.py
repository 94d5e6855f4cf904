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
   wall on both its sides, under a roof on both, `is_inner`) moves onto the nearest outer wall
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
14. **A stair leads to a door.** A stair that reaches an outer wall (not `is_inner`: no wall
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

The steps live by what they act on, each module a family of them: `walls` (steps 1 to 3, and the
walls of step 4), `roofs` (4), `openings` (5, 6, 9), `doors` (5's doors, 14, 15), `windows` (11
to 13), `floors` (7), `duplicates` and `attachables` (8, 10), with `settle` running them in order
and `tolerances` holding every threshold named here. `geometry` has the helpers they share.
"""

from bb_usd.attachment.settle import Settled, settle
from bb_usd.attachment.windows import bare_storeys, hidden_openings

__all__ = ["Settled", "bare_storeys", "hidden_openings", "settle"]
