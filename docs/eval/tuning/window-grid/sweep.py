"""Val (run from the repository root): the attachment step with and without completing each
wall's grid of window columns and rows (`bb_usd.attachment.windows.complete_window_grids`, step
11), and with windows a little off another row's column lined up first
(`bb_usd.attachment.openings.align_columns_across_rows`, step 6). Best of 8 with two passes as
`generate` samples, on the first N val prompts, seed 0, every other rule as shipped. Besides the
sweep readings, each row gives the windows per layout and the share of their walls' grid places
(columns x rows of the openings on a wall, doors counted) that hold an opening; the first 40 val
buildings: 15.3 windows, 0.84. Arguments: N, then the rows to run (0 neither, 1 grids completed,
2 both, shipped), merged into val.json."""

import json
import sys
from importlib import import_module
from pathlib import Path

import numpy as np

from bb_usd.attachment.tolerances import ALIGN_TOLERANCE_M, COLUMN_TOLERANCE_M
from bb_usd.dataset.build import load_split
from bb_usd.layout import OPENINGS
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep
from bb_usd.rules import gap_distance, wall_normal_axis

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = steps.complete_window_grids, steps.align_columns_across_rows


def groups(values, tolerance):
    values = sorted(values)
    return 1 + sum(b - a > tolerance for a, b in zip(values, values[1:]))


def grid_fill(boxes):
    """Mean over walls with openings of openings / (columns x rows)."""
    walls = [b for b in boxes if b.category == "wall"]
    on_wall = {}
    for opening in (b for b in boxes if b.category in OPENINGS and walls):
        k = min(range(len(walls)), key=lambda k: gap_distance(walls[k], opening))
        on_wall.setdefault(k, []).append(opening)
    fills = [
        len(o)
        / (
            groups([b.center[1 - wall_normal_axis(walls[k])] for b in o], COLUMN_TOLERANCE_M)
            * groups([b.min[2] for b in o], ALIGN_TOLERANCE_M)
        )
        for k, o in on_wall.items()
    ]
    return float(np.mean(fills)) if fills else 0.0


def windows(boxes):
    return {
        "windows_per_layout": float(np.mean([sum(b.category == "window" for b in layout) for layout in boxes])),
        "grid_fill": float(np.mean([grid_fill(layout) for layout in boxes])),
    }


def rules_(complete, columns):
    def setup():
        steps.complete_window_grids, steps.align_columns_across_rows = complete, columns

    return setup


n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
print("val buildings", json.dumps(windows([r.boxes for r in load_split(Path("data/blocks"), "val")[:n]])), flush=True)
run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/window-grid/val.json"),
    {
        "grids as sampled": rules_(lambda *args: [], lambda *args: 0),
        "grids completed": rules_(SHIPPED[0], lambda *args: 0),
        "columns lined up across rows, grids completed (shipped)": rules_(*SHIPPED),
    },
    sys.argv[1:],
    readings=lambda chosen, records: windows([c.settled.boxes for c in chosen]),
)
