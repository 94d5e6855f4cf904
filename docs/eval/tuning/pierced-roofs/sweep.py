"""Val (run from the repository root): the attachment step with and without raising a roof that
the walls under it pierce by more than seating reaches
(`bb_usd.attachment.roofs.lift_pierced_roofs`): a tenement's flat roof sampled at 11.4 m through
walls 17 m tall. Best of 8 with two passes as `generate` samples, on the first N val prompts,
seed 0, with every other rule as shipped (the corner and slab rules of
`docs/eval/tuning/corners/` and `slabs/` included). Each row also counts the chosen layouts with
such a roof, read by the rule on a copy of the settled boxes. Arguments: N, then the rows to run
(0 without, 1 with, shipped), merged into val.json."""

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

SHIPPED = steps.lift_pierced_roofs


def defects(boxes):
    walls = Walls(boxes)
    return {"pierced_roof": SHIPPED(list(boxes), walls, list(range(len(walls.index))), frozenset())}


torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
only = [int(r) for r in sys.argv[2:]]
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
model = shipped_model()
report = Path("docs/eval/tuning/pierced-roofs/val.json")
out = json.loads(report.read_text()) if report.exists() else {}
rows = {
    "without raising pierced roofs": lambda boxes, walls, live, fixed: 0,
    "pierced roofs raised onto their walls (shipped)": SHIPPED,
}
for number, (name, rule) in enumerate(rows.items()):
    if only and number not in only:
        continue
    steps.lift_pierced_roofs = rule
    _, out[name] = sweep_row(model, pairs, defects)
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps({name: out[name] for name in rows if name in out}, indent=1) + "\n")
