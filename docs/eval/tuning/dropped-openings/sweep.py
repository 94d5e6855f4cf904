"""Val (run from the repository root): the verifier's weight on dropped openings, best of 8 with
two passes as `generate` samples, on the first N val prompts, seed 0. Row "unattached only" is
the verifier before openings dropped for overlapping counted."""

import json
import sys
from pathlib import Path

import torch

import bb_usd.verifier as verifier
from bb_usd.candidates import best_layouts
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import chosen_readings
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings

torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
prompts = [p for p, _ in pairs]
model = shipped_model()
rows = {
    "unattached only": (frozenset({"unattached"}), 1.0),
    "weight 1": (frozenset({"unattached", "overlapping"}), 1.0),
    "weight 3": (frozenset({"unattached", "overlapping"}), 3.0),
}
out = {}
for name, (kinds, weight) in rows.items():
    verifier.DROPPED_KINDS, verifier.DROPPED_OPENINGS_WEIGHT = kinds, weight
    chosen = [
        c
        for i in range(0, n, 5)
        for c in best_layouts(model, prompts[i : i + 5], candidates=8, seed=0, settings=SamplerSettings())
    ]
    readings = chosen_readings([stated for _, stated in pairs], chosen)
    out[name] = {
        **{k: v for k, v in readings.items() if k != "checks"},
        **{k: v["share"] for k, v in readings["checks"].items()},
    }
    print(name, json.dumps(out[name]), flush=True)
Path("docs/eval/tuning/dropped-openings/val.json").write_text(json.dumps(out, indent=1) + "\n")
