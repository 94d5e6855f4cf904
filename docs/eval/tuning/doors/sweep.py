"""Val (run from the repository root): the attachment step without and with its door rules
(`bb_usd.attachment.doors.lead_stairs_to_doors`: a stair against a wall slides onto its door or
gets one; `bb_usd.attachment.doors.add_missing_door`: a layout with windows and no door gets
one), and the verifier without and with its `hidden_openings` part (openings in a wall inside
the building). Best of 8 with two passes as `generate` samples, on the first N val prompts, seed
0, every other rule as shipped. Each row counts the chosen layouts with no door, with a ground
stair no door is near (1 m), and with an opening in an inner wall; the grammar's 400 train
buildings give 0 %, 5.8 % and 1.2 %. Arguments: N, then the rows to run (all when none), merged
into val.json."""

import sys
from importlib import import_module
from pathlib import Path

import numpy as np

import bb_usd.attachment as attachment
import bb_usd.verifier as verifier
from bb_usd.attachment.geometry import box_gap
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = steps.lead_stairs_to_doors, steps.add_missing_door, verifier.HIDDEN_OPENINGS_WEIGHT


def facade_defects(boxes):
    doors = [b for b in boxes if b.category == "door"]
    lonely = [
        s
        for s in boxes
        if s.category == "stair"
        and s.min[2] < 0.3
        and not any(box_gap(s.min, s.max, d.min, d.max) < 1.0 for d in doors)
    ]
    return {
        "no_door": int(not doors),
        "stair_without_door": len(lonely),
        "hidden_opening": attachment.hidden_openings(boxes),
    }


def shares(chosen, records):
    boxes = [c.settled.boxes for c in chosen]
    openings = sum(sum(b.category in ("door", "window") for b in layout) for layout in boxes)
    return {
        "hidden_openings_share": sum(attachment.hidden_openings(layout) for layout in boxes) / max(1, openings),
        "windows_per_layout": float(np.mean([sum(b.category == "window" for b in layout) for layout in boxes])),
    }


def row(doors: bool, weight: float):
    def setup():
        steps.lead_stairs_to_doors = SHIPPED[0] if doors else (lambda *args: (0, []))
        steps.add_missing_door = SHIPPED[1] if doors else (lambda *args: None)
        verifier.HIDDEN_OPENINGS_WEIGHT = weight

    return setup


run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/doors/val.json"),
    {
        "without the door rules or hidden_openings": row(False, 0.0),
        "with the door rules, without hidden_openings": row(True, 0.0),
        "with the door rules and hidden_openings (weight 1)": row(True, 1.0),
        "with the door rules and hidden_openings (weight 0.2, shipped)": row(True, SHIPPED[2]),
    },
    sys.argv[1:],
    readings=shares,
    defects=facade_defects,
)
