"""Val (run from the repository root): the attachment step's two floor-slab rules, a floor
sampled as a stack of thin slabs kept as one (`bb_usd.attachment.duplicates.stacked_slabs`) and
a slab touching no wall dropped (`bb_usd.attachment.floors.detached_floors`), each switched off
in turn. Best of 8 with two passes as `generate` samples, on the first N val prompts, seed 0.
Each row also counts the chosen layouts that still have such slabs, read by the rules themselves
on the settled boxes: how often the defects reach the built layout. Arguments: N, then the rows
to run (0 neither rule, 1 stacked slabs only, 2 both, shipped), merged into val.json. val.json
was measured with slabs dropped when more than 0.05 m from every wall; the shipped
DETACHED_SLAB_M is 0.5 m (a completion's slabs sampled 0.1 m inside the drawn walls were dropped
at 0.05 m), not rerun here."""

import json
import sys
from importlib import import_module
from pathlib import Path

import torch

from bb_usd.attachment.geometry import Walls
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import sweep_row
from bb_usd.model.evaluate import test_prompts

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")

SHIPPED = {"stacked_slabs": steps.stacked_slabs, "detached_floors": steps.detached_floors}
OFF = {"stacked_slabs": lambda *args: [], "detached_floors": lambda boxes, walls, live, fixed, removed: []}


def defects(boxes):
    walls = Walls(boxes)
    live = list(range(len(walls.index)))
    return {
        "stacked_slabs": len(SHIPPED["stacked_slabs"](boxes, frozenset(), set())),
        "detached_floor": len(SHIPPED["detached_floors"](boxes, walls, live, frozenset(), set())),
    }


torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
only = [int(r) for r in sys.argv[2:]]
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
model = shipped_model()
report = Path("docs/eval/tuning/slabs/val.json")
out = json.loads(report.read_text()) if report.exists() else {}
rows = {
    "without the slab rules": OFF,
    "stacked slabs kept as one": {**OFF, "stacked_slabs": SHIPPED["stacked_slabs"]},
    "stacked slabs kept as one, detached slabs dropped (shipped)": SHIPPED,
}
for number, (name, rules) in enumerate(rows.items()):
    if only and number not in only:
        continue
    for rule, fn in rules.items():
        setattr(steps, rule, fn)
    _, out[name] = sweep_row(model, pairs, defects)
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps({name: out[name] for name in rows if name in out}, indent=1) + "\n")
