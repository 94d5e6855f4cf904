"""Val (run from the repository root): the attachment step without and with its storey rule
(`bb_usd.attachment.windows.repeat_window_rows`: a bare storey of a windowed wall gets the
wall's fullest row). Best of 8 with two passes as `generate` samples, on the first N val
prompts, seed 0, every other rule as shipped. Each row also counts the chosen layouts with a
bare storey on a windowed wall (storeys and hosts as the step reads them; the grammar's 400
train buildings: none) and the share of such storeys that are bare. Arguments: N, then the rows
to run (0 without, 1 with, shipped), merged into val.json."""

import sys
from importlib import import_module
from pathlib import Path

import numpy as np

import bb_usd.attachment as attachment
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep, setting

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = steps.repeat_window_rows


def bare_storey(boxes):
    return {"bare_storey": attachment.bare_storeys(boxes)[1]}


def bare_share(chosen, records):
    counts = [attachment.bare_storeys(c.settled.boxes) for c in chosen]
    return {
        "bare_storeys_share": sum(b for _, b in counts) / max(1, sum(t for t, _ in counts)),
        "windows_per_layout": float(np.mean([sum(b.category == "window" for b in c.settled.boxes) for c in chosen])),
    }


def rule(repeat):
    return setting(steps, "repeat_window_rows", repeat)


run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/storey-rows/val.json"),
    {
        "without the storey rule": rule(lambda boxes, hosts, walls, removed: []),
        "with the storey rule (shipped)": rule(SHIPPED),
    },
    sys.argv[1:],
    readings=bare_share,
    defects=bare_storey,
)
