"""Val (run from the repository root): the attachment step without and with its ground-storey
balcony rule (`bb_usd.attachment.duplicates.ground_balconies`: a balcony starting under
LOWEST_BALCONY_M above the ground goes). Best of 8 with two passes as `generate` samples, on the
first N val prompts, seed 0, every other rule as shipped. Each row counts the chosen layouts
with a balcony starting under LOWEST_BALCONY_M (the grammar's 400 train buildings: none).
Arguments: N, then the rows to run (0 without, 1 with, shipped), merged into val.json beside
this file."""

import sys
from importlib import import_module
from pathlib import Path

from bb_usd.attachment.tolerances import LOWEST_BALCONY_M
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep, setting

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = steps.ground_balconies


def low_balcony(boxes):
    return {"ground_balcony": sum(b.category == "balcony" and b.min[2] < LOWEST_BALCONY_M for b in boxes)}


def rule(find):
    return setting(steps, "ground_balconies", find)


run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/ground-balconies/val.json"),
    {
        "without the ground-balcony rule": rule(lambda boxes, fixed, removed, ground: []),
        "with the ground-balcony rule (shipped)": rule(SHIPPED),
    },
    sys.argv[1:],
    defects=low_balcony,
)
