"""Val (run from the repository root): the attachment step without and with its rule that
brings windows and doors from a wall inside the building onto the facade before it
(`bb_usd.attachment.openings.bring_openings_to_facades`). Best of 8 with two passes as
`generate` samples, on the first N val prompts, seed 0, every other rule and the verifier as
shipped. Each row also gives the share of openings in walls inside the building and the windows
a layout has. Arguments: N, then the rows to run (all when none), merged into val.json."""

import sys
from importlib import import_module
from pathlib import Path

import numpy as np

import bb_usd.attachment as attachment
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = steps.bring_openings_to_facades


def hidden(boxes):
    return {"hidden_opening": attachment.hidden_openings(boxes)}


def shares(chosen, records):
    boxes = [c.settled.boxes for c in chosen]
    openings = sum(sum(b.category in ("door", "window") for b in layout) for layout in boxes)
    return {
        "hidden_openings_share": sum(attachment.hidden_openings(layout) for layout in boxes) / max(1, openings),
        "windows_per_layout": float(np.mean([sum(b.category == "window" for b in layout) for layout in boxes])),
    }


def row(rule):
    def setup():
        steps.bring_openings_to_facades = rule

    return setup


run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/facade-windows/val.json"),
    {"without bringing openings to the facades": row(lambda *args: 0), "with it (shipped)": row(SHIPPED)},
    sys.argv[1:],
    readings=shares,
    defects=hidden,
)
