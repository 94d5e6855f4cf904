"""Val (run from the repository root): the attachment step with and without growing a door or
window to the grammar's smallest (`bb_usd.attachment.tolerances.MIN_OPENING_M`: windows 0.8 x
1.0 m, doors 0.9 x 2.1 m over 400 train buildings), as a tenement's 0.2 m slit windows asked.
Best of 8 with two passes as `generate` samples, on the first N val prompts, seed 0, every other
rule as shipped. Each row also counts the chosen layouts with an opening smaller than that, and
the share of such openings among all. Arguments: N, then the rows to run (0 without, 1 with,
shipped), merged into val.json."""

import json
import sys
from pathlib import Path

import numpy as np
import torch

import bb_usd.attachment.openings as opening_rules
from bb_usd.attachment.tolerances import MIN_OPENING_M
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import sweep_row
from bb_usd.model.evaluate import test_prompts

SHIPPED = dict(MIN_OPENING_M)


def small(box):
    width, height = SHIPPED[box.category]
    return max(box.size[:2]) < width - 1e-3 or box.size[2] < height - 1e-3


torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
only = [int(r) for r in sys.argv[2:]]
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
model = shipped_model()
report = Path("docs/eval/tuning/opening-size/val.json")
out = json.loads(report.read_text()) if report.exists() else {}
rows = {
    "openings as sampled": {k: (0.0, 0.0) for k in SHIPPED},
    "openings grown to the grammar's smallest (shipped)": SHIPPED,
}
for number, (name, least) in enumerate(rows.items()):
    if only and number not in only:
        continue
    opening_rules.MIN_OPENING_M = least  # the one module that reads it, through its own imported binding
    chosen, row = sweep_row(model, pairs)
    openings = [[b for b in c.settled.boxes if b.category in SHIPPED] for c in chosen]
    out[name] = {
        "layouts_with_small_opening": float(np.mean([any(map(small, o)) for o in openings])),
        "small_openings": sum(map(small, sum(openings, []))) / max(1, len(sum(openings, []))),
        "openings_per_layout": float(np.mean([len(o) for o in openings])),
        **row,
    }
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps({name: out[name] for name in rows if name in out}, indent=1) + "\n")
