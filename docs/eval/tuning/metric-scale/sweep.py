"""Val (run from the repository root): the metric scale a sampled layout gets, a flat 3.0 m a
storey and 2.1 m doors (the last rule) against the storey heights fitted per function on train
and the grammar's median door (`bb_usd.rules.STOREY_HEIGHTS_M`, `DOOR_HEIGHT_M`; fit.py). Best
of 8 with two passes as `generate` samples, on the first N val prompts, seed 0, every other rule
as shipped. Besides the sweep readings, each row gives the chosen layouts' size against the val
building each prompt describes (median ratio of the walls' plan, long and short side, and
height). Arguments: N, then the rows to run
(0 the last rule, 1 fitted, shipped), merged into val.json."""
import json, sys
from pathlib import Path
import numpy as np
import torch
import bb_usd.rules as rules
from bb_usd.dataset.build import load_split
from bb_usd.metrics.chosen import sweep_row
from bb_usd.model.evaluate import test_prompts
from bb_usd.pipeline import shipped_model

FITTED = (dict(rules.STOREY_HEIGHTS_M), rules.DOOR_HEIGHT_M)


def plan(boxes):
    walls = [b for b in boxes if b.category == "wall"] or boxes
    extent = np.max([b.max for b in walls], 0) - np.min([b.min for b in walls], 0)
    return np.array([max(extent[:2]), min(extent[:2]), extent[2]])


torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
only = [int(r) for r in sys.argv[2:]]
records = load_split(Path("data/blocks"), "val")[:n]
pairs = test_prompts(records)
model = shipped_model()
report = Path("docs/eval/tuning/metric-scale/val.json")
out = json.loads(report.read_text()) if report.exists() else {}
rows = {"3.0 m a storey, 2.1 m doors": ({k: (3.0, 3.0) for k in FITTED[0]}, 2.1),
        "storey heights per function, 2.23 m doors (shipped)": FITTED}
for number, (name, (heights, door)) in enumerate(rows.items()):
    if only and number not in only:
        continue
    rules.STOREY_HEIGHTS_M, rules.DOOR_HEIGHT_M = heights, door
    chosen, row = sweep_row(model, pairs)
    ratio = np.median([plan(c.settled.boxes) / plan(r.boxes) for c, r in zip(chosen, records)], 0)
    out[name] = {"plan_long_vs_val": round(float(ratio[0]), 3), "plan_short_vs_val": round(float(ratio[1]), 3),
                 "height_vs_val": round(float(ratio[2]), 3), **row}
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps({name: out[name] for name in rows if name in out}, indent=1) + "\n")
