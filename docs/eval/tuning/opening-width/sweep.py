"""Val (run from the repository root): an opening's width on its wall, the extent the model drew
along the wall (the last rule) against the larger of its two plan extents (shipped,
`bb_usd.attachment.openings.snap_opening`): 43 % of the openings the model drew for these
prompts were deeper than wide. Best of 8 with two passes as `generate` samples, on the first N
val prompts, seed 0, every other rule as shipped. Arguments: N, then the rows to run (0 the last
rule, 1 shipped), merged into val.json."""

import sys
from importlib import import_module
from pathlib import Path

from bb_usd.attachment.geometry import normal_axis
from bb_usd.attachment.tolerances import MOVED_M
from bb_usd.layout import Box
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = steps.snap_opening


def along_the_wall_as_drawn(opening, wall_lo, wall_hi):
    """The last rule: the extent along the wall is the width, whatever the other one."""
    axis = normal_axis(wall_lo, wall_hi)
    lo, hi = opening.min.astype(float), opening.max.astype(float)
    drawn = max(hi[1 - axis] - lo[1 - axis], MOVED_M)
    # Feed the shipped snap a box whose other plan extent cannot exceed the drawn width.
    lo[axis], hi[axis] = (lo[axis] + hi[axis]) / 2 - drawn / 4, (lo[axis] + hi[axis]) / 2 + drawn / 4
    return SHIPPED(Box.from_bounds(opening.category, lo, hi), wall_lo, wall_hi)


def snapping(snap):
    def setup():
        steps.snap_opening = snap

    return setup


run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/opening-width/val.json"),
    {
        "width as drawn along the wall": snapping(along_the_wall_as_drawn),
        "width the larger plan extent (shipped)": snapping(SHIPPED),
    },
    sys.argv[1:],
)
