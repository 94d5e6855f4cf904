"""Val (run from the repository root): the attachment step without and with two rules found in
the dozen: `lower_high_doors` (a door more than DOOR_SILL_MOST_M up its wall with no balcony at
its sill comes down onto the ground storey's floor) and `stacked_balconies` (a balcony
overlapping a larger one's plan within MIN_STOREY_M of its height is dropped). Best of 8 with
two passes as `generate` samples, on the first N val prompts, seed 0, every other rule as
shipped. The row without them also lacks the rule `stacked_balconies` replaced (a balcony doubling
another's plan by half within 1 m); docs/eval/tuning/tall-storeys/val.json's shipped row is the
code before both. Each row also counts the chosen layouts with such a door and with such a pair
(the grammar's 400 train buildings: none). Arguments: N, then the rows to run (all when none),
merged into val.json (or the file named by BB_SWEEP_REPORT)."""

import os
import sys
from importlib import import_module
from pathlib import Path

from bb_usd.attachment.geometry import Walls, box_gap, host_wall, plan_share
from bb_usd.attachment.tolerances import DOOR_SILL_MOST_M, MIN_STOREY_M, PIER_M
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = (steps.lower_high_doors, steps.stacked_balconies)


def defects(boxes):
    walls = Walls(boxes)
    live = list(range(len(walls.index)))
    high = 0
    for door in (b for b in boxes if b.category == "door"):
        k, _ = host_wall(door, walls, live)
        at_balcony = any(
            b.category == "balcony"
            and abs(float(b.max[2] - door.min[2])) <= PIER_M
            and box_gap(b.min, b.max, door.min, door.max) <= PIER_M
            for b in boxes
        )
        high += k is not None and door.min[2] - walls.lo[k][2] > DOOR_SILL_MOST_M and not at_balcony
    balconies = [b for b in boxes if b.category == "balcony"]
    stacked = sum(
        abs(float(a.max[2] - b.max[2])) < MIN_STOREY_M and max(plan_share(a, b), plan_share(b, a)) > 0
        for n, a in enumerate(balconies)
        for b in balconies[n + 1 :]
    )
    return {"high_door": high, "balconies_within_a_storey": stacked}


def rules(lower, stacked):
    def setup():
        steps.lower_high_doors, steps.stacked_balconies = lower, stacked

    return setup


run_sweep(
    shipped_model(),
    Path(os.environ.get("BB_SWEEP_REPORT", "docs/eval/tuning/doors-and-balconies/val.json")),
    {
        "without the two rules": rules(lambda boxes, hosts, walls, fixed, removed: 0, lambda boxes, fixed, removed: []),
        "with them (shipped)": rules(*SHIPPED),
    },
    sys.argv[1:],
    defects=defects,
)
