"""Val (run from the repository root): should the verifier also score the storeys that the floor
slabs show? Its `storeys` part reads window rows only, so a candidate with three window rows on
five slab levels passes as three storeys. Best of 8 with two passes at the shipped settings, on
the first N val prompts, seed 0; row 0 is the shipped verifier, row 1 adds a `floor_storeys`
part, |slab levels - stated storeys| (weight 1), for prompts that state storeys. Each row scores
the chosen, settled layouts: storeys by window rows and by slab levels (exact and within one),
how often the two readings agree, and the structure and faithfulness readings of the other
sweeps. `python docs/eval/tuning/floor-storeys/sweep.py 60`."""

import json
import sys
from pathlib import Path

import numpy as np
import torch

from bb_usd import verifier
from bb_usd.candidates import best_layouts
from bb_usd.dataset.build import load_split
from bb_usd.dataset.measure import storeys_from_floors, storeys_from_windows
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import chosen_readings
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings

SHIPPED = verifier.penalty_parts


def with_floor_storeys(settled, sampled_openings, stated):
    parts = SHIPPED(settled, sampled_openings, stated)
    if stated.storeys is not None:
        parts["floor_storeys"] = float(abs(storeys_from_floors(settled.boxes) - stated.storeys))
    return parts


torch.set_num_threads(2)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 60
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
prompts = [p for p, _ in pairs]
model = shipped_model()
report = Path("docs/eval/tuning/floor-storeys/val.json")
out = {}
for name, parts in (
    ("shipped: window rows only", SHIPPED),
    ("floor levels also scored (weight 1)", with_floor_storeys),
):
    verifier.penalty_parts = parts
    chosen = [
        c
        for i in range(0, n, 5)
        for c in best_layouts(model, prompts[i : i + 5], candidates=8, seed=0, settings=SamplerSettings())
    ]
    readings = chosen_readings([stated for _, stated in pairs], chosen)
    stated_storeys = [(stated.storeys, c.settled.boxes) for (_, stated), c in zip(pairs, chosen) if stated.storeys]
    rows = np.array([storeys_from_windows(b) for _, b in stated_storeys])
    slabs = np.array([storeys_from_floors(b) for _, b in stated_storeys])
    target = np.array([s for s, _ in stated_storeys])
    out[name] = {
        "prompts": n,
        "prompts_stating_storeys": len(target),
        "window_rows_exact": float(np.mean(rows == target)),
        "window_rows_within_one": float(np.mean(abs(rows - target) <= 1)),
        "slab_levels_exact": float(np.mean(slabs == target)),
        "slab_levels_within_one": float(np.mean(abs(slabs - target) <= 1)),
        "readings_agree": float(np.mean(rows == slabs)),
        **{k: v for k, v in readings.items() if k != "checks"},
        **readings["checks"],
    }
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps(out, indent=1) + "\n")
