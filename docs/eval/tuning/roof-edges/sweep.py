"""Val (run from the repository root): the attachment step without and with its roof-edge rule
(`bb_usd.attachment.roofs.close_roof_edges`: a facade under every open stretch of a roof's
edge). Best of 8 with two passes as `generate` samples, on the first N val prompts, seed 0,
every other rule as shipped. Each row also counts the chosen layouts that leave more than a
tenth of their roofs' edges over no wall (`roof_edges_walled` below 0.9; the grammar's 400 train
buildings: none). Arguments: N, then the rows to run (0 without, 1 with, shipped), merged into
val.json."""

import sys
from importlib import import_module
from pathlib import Path

from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep, setting
from bb_usd.metrics.structure import wall_roof_readings

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = steps.close_roof_edges


def open_front(boxes):
    readings = wall_roof_readings(boxes)
    points = readings["roof_edge_points"]
    return {"open_roof_edge": int(points > 0 and readings["roof_edge_points_walled"] < 0.9 * points)}


def rule(close):
    return setting(steps, "close_roof_edges", close)


run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/roof-edges/val.json"),
    {
        "without the roof-edge rule": rule(lambda boxes, walls, live, fixed=frozenset(): (0, [])),
        "with the roof-edge rule (shipped)": rule(SHIPPED),
    },
    sys.argv[1:],
    defects=open_front,
)
