"""Val (run from the repository root): pillars dropped only when under no roof (the last rule)
against pillars that must carry a roof (`bb_usd.attachment.attachables.seat_pillars`: one within
PILLAR_REACH_M of the base of a roof over it reaches that base, the others are dropped), and
against that with a porch roof added on two or more of the others in front of one wall
(`bb_usd.attachment.attachables.porch_roofs`). Best of 8 with two passes as `generate` samples,
on the first N val prompts, seed 0, every other rule as shipped. Each row also counts the chosen
layouts with a pillar whose top is more than 0.05 m from the base of every roof over it.
Arguments: N, then the rows to run (0 the last rule, 1 pillars carry a roof, 2 and porch roofs,
shipped), merged into val.json."""

import sys
from importlib import import_module
from pathlib import Path

import numpy as np

from bb_usd.attachment.tolerances import UNDER_ROOF_M
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = steps.seat_pillars, steps.porch_roofs


def roofs_over(pillar, boxes):
    return [
        r
        for r in boxes
        if r.category == "roof"
        and np.all(r.min[:2] - UNDER_ROOF_M <= pillar.center[:2])
        and np.all(pillar.center[:2] <= r.max[:2] + UNDER_ROOF_M)
    ]


def under_no_roof(boxes, fixed, removed):
    """The last rule: drop the pillars under no roof, move none."""
    kept = [b for i, b in enumerate(boxes) if i not in removed]
    return 0, [
        (i, "under no roof")
        for i, b in enumerate(boxes)
        if b.category == "pillar" and i not in fixed and i not in removed and not roofs_over(b, kept)
    ]


def carrying_nothing(boxes):
    return {
        "pillar_carrying_nothing": sum(
            b.category == "pillar" and all(abs(r.min[2] - b.max[2]) > 0.05 for r in roofs_over(b, boxes)) for b in boxes
        )
    }


def rules_(seat, porches):
    def setup():
        steps.seat_pillars, steps.porch_roofs = seat, porches

    return setup


def pillars(chosen, records):
    return {
        "pillars_per_layout": float(np.mean([sum(b.category == "pillar" for b in c.settled.boxes) for c in chosen]))
    }


run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/pillars/val.json"),
    {
        "pillars under a roof kept": rules_(under_no_roof, lambda *args: []),
        "pillars carry a roof": rules_(SHIPPED[0], lambda *args: []),
        "pillars carry a roof, porch roofs added (shipped)": rules_(*SHIPPED),
    },
    sys.argv[1:],
    readings=pillars,
    defects=carrying_nothing,
)
