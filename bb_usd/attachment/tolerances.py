"""Every threshold of the attachment steps, beside the measurement that chose it: the grammar's
400 train buildings, or the val split where a value was tuned (docs/eval/tuning). The steps
import them by name, so a sweep that tries another value sets it on the module that reads it.
"""

from __future__ import annotations

from bb_usd.rules import DOOR_HEIGHT_M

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
