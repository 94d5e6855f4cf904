"""The verifier: how far a settled candidate layout falls short, as a penalty (lower is better)
made of named parts, so a user can read why one candidate beat another.

Structure (each a share in [0, 1], weight 1 unless stated):
- `dropped_openings`: sampled openings the attachment step dropped, as unattachable or as
  overlapping another with no free place on its wall, weight DROPPED_OPENINGS_WEIGHT;
- `open_wall_ends`: wall ends that meet no other wall (1 when there are no walls), weight
  OPEN_ENDS_WEIGHT: a building standing open on one side is the worst a user can see;
- `stub_walls`: walls shorter than STUB_WALL_M (the grammar's are at least 3.1 m long, over 400
  train buildings), weight STUB_WALLS_WEIGHT: what is left of a wall the attachment step cut
  onto a wall it crossed, or one sampled as a post;
- `unsupported`: boxes resting on nothing (`bb_usd.metrics.structure.supported_mask`);
- `roof_gap`: the share of the walls' plan no roof covers;
- `shallow_plan`: 1 when the walls' plan is shallower than SHALLOWEST_PLAN_M on its shorter
  side (the grammar's shallowest is 3.58 m, over its 1,600 train buildings): a block of flats
  2.75 m deep is a wall, not a building;
- `hidden_openings`: the share of the openings that open in a wall standing inside the building
  (`bb_usd.attachment.hidden_openings`), weight HIDDEN_OPENINGS_WEIGHT: a window no one sees
  is one missing from a facade;
- `bare_walls`: how far the windows' share of the walls' faces (`bb_usd.metrics.structure.glazing`)
  falls short of LEAST_GLAZED, as a fraction of it, weight BARE_WALLS_WEIGHT: the grammar's
  buildings glaze a median 10 % of their walls and only a tenth of them under 4 % (600 train
  buildings), while the model's glaze half what the grammar's do, so among candidates the bare
  ones lose.

Faithfulness to what the prompt states (`bb_usd.prompt.parse_prompt`; absent when not stated):
- `storeys`: storeys read from the boxes against the stated count, one per storey off;
- `roof`: 1 when a roof is stated and there is none;
- `balconies`, `chimneys`: one per box off the stated count; balconies asked for with no count
  (`wants_balconies`: "with balconies", "balconies on every floor"), 1 when there are none;
- `porch`, `stair`: 1 when presence differs from what is stated; a porch is a pillar standing
  clear of every wall (`clear_pillars`): one inside a wall's slab is hidden in it, and the
  grammar's 688 pillars (400 train buildings) all stand clear.

The weights were chosen on the val split (100 prompts, 8 cached candidates each); the README
gives the measurement. The roof's kind (gable, hip, ...) is not scored: boxes do not show it, the planner's roof style
does (from the same prompt), and the only box-level reading, the layout encoder, is what the
eval judges with, so choosing by it would grade the verifier by itself.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from bb_usd.attachment import Settled, hidden_openings
from bb_usd.dataset.measure import measured_storeys
from bb_usd.layout import OPENINGS, Box, Verdict
from bb_usd.metrics.structure import glazing, supported_mask, wall_roof_readings
from bb_usd.prompt import PromptAttributes

COUNT_WEIGHT = 1.0
OPEN_ENDS_WEIGHT = 2.0
DROPPED_OPENINGS_WEIGHT = 1.0
STUB_WALLS_WEIGHT = 1.0
STUB_WALL_M = 1.0
HIDDEN_OPENINGS_WEIGHT = 0.2
SHALLOWEST_PLAN_M = 3.5
LEAST_GLAZED = 0.04
BARE_WALLS_WEIGHT = 1.0
DROPPED_KINDS = frozenset({"unattached", "overlapping"})


def clear_pillars(boxes: list[Box]) -> int:
    """The pillars whose plan centre lies in no wall's plan at their height."""
    walls = [b for b in boxes if b.category == "wall"]

    def buried(pillar: Box) -> bool:
        return any(
            np.all(w.min[:2] <= pillar.center[:2])
            and np.all(pillar.center[:2] <= w.max[:2])
            and pillar.min[2] < w.max[2]
            and pillar.max[2] > w.min[2]
            for w in walls
        )

    return sum(b.category == "pillar" and not buried(b) for b in boxes)


def penalty_parts(settled: Settled, sampled_openings: int, stated: PromptAttributes) -> dict[str, float]:
    """The verifier's parts for one settled candidate (see the module docstring)."""
    boxes = settled.boxes
    dropped = sum(d.kind in DROPPED_KINDS and d.category in OPENINGS for d in settled.dropped)
    readings = wall_roof_readings(boxes)
    walls = [b for b in boxes if b.category == "wall"]
    parts = {
        "dropped_openings": DROPPED_OPENINGS_WEIGHT * dropped / sampled_openings if sampled_openings else 0.0,
        "open_wall_ends": OPEN_ENDS_WEIGHT
        * (1 - readings["wall_ends_met"] / readings["wall_ends"] if readings["wall_ends"] else 1.0),
        "stub_walls": STUB_WALLS_WEIGHT * float(np.mean([max(b.size[:2]) < STUB_WALL_M for b in walls]))
        if walls
        else 0.0,
        "unsupported": float(1 - np.mean(supported_mask(boxes))) if boxes else 1.0,
        "roof_gap": 1 - readings["roof_cover"] if readings["roof_cover"] is not None else 1.0,
    }
    if walls:
        plan = np.max([b.max[:2] for b in walls], axis=0) - np.min([b.min[:2] for b in walls], axis=0)
        parts["shallow_plan"] = float(min(plan) < SHALLOWEST_PLAN_M)
    openings = sum(b.category in OPENINGS for b in boxes)
    parts["hidden_openings"] = HIDDEN_OPENINGS_WEIGHT * hidden_openings(boxes) / openings if openings else 0.0
    if walls:
        parts["bare_walls"] = BARE_WALLS_WEIGHT * max(0.0, 1 - glazing(boxes)[1] / LEAST_GLAZED)
    counts = Counter(b.category for b in boxes)
    if stated.storeys is not None:
        parts["storeys"] = float(abs(measured_storeys(boxes) - stated.storeys))
    if stated.roof is not None:
        parts["roof"] = float(counts["roof"] == 0)
    if stated.balconies is not None:
        parts["balconies"] = COUNT_WEIGHT * abs(counts["balcony"] - stated.balconies)
    elif stated.wants_balconies:
        parts["balconies"] = COUNT_WEIGHT * float(counts["balcony"] == 0)
    if stated.chimneys is not None:
        parts["chimneys"] = COUNT_WEIGHT * abs(counts["chimney"] - stated.chimneys)
    if stated.has_porch is not None:
        parts["porch"] = float((clear_pillars(boxes) > 0) != stated.has_porch)
    if stated.has_stair is not None:
        parts["stair"] = float((counts["stair"] > 0) != stated.has_stair)
    return {name: round(value, 6) for name, value in parts.items()}


def choose(candidates: list[tuple[Settled, int]], stated: PromptAttributes) -> tuple[int, Verdict]:
    """The best of (settled candidate, its sampled opening count); ties go to the first."""
    if not candidates:
        raise ValueError("choose: no candidates")
    parts = [penalty_parts(settled, openings, stated) for settled, openings in candidates]
    penalties = [round(sum(p.values()), 6) for p in parts]
    best = int(np.argmin(penalties))
    return best, Verdict(
        candidates=len(candidates), chosen=best, penalty=penalties[best], parts=parts[best], penalties=penalties
    )
