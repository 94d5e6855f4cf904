"""Val (run from the repository root): how many DDIM steps `generate` needs. Best of 8 with two
passes, energy guidance on, as `generate` samples, on the first N val prompts, seed 0, at each
step count given (default 50, 30, 20). Each row scores the chosen, settled layouts (dropped
openings, wall ends meeting, roof cover, faithfulness to the prompt) and the sampling time per
prompt, 2 threads, in batches of 5 prompts. The seed-0 rows ran before the attachment step
trimmed roofs to their eaves, the seed-1 rows with it; each seed's rows share one code state.
`python docs/eval/tuning/steps/sweep.py 60 50 30 20` (SEED=1 for the second seed)."""

import json
import os
import sys
import time
from pathlib import Path

import torch

from bb_usd.candidates import best_layouts
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import chosen_readings
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings

torch.set_num_threads(2)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 60
step_counts = [int(s) for s in sys.argv[2:]] or [50, 30, 20]
seed = int(os.environ.get("SEED", "0"))
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
prompts = [p for p, _ in pairs]
model = shipped_model()
report = Path("docs/eval/tuning/steps/val.json")
out = json.loads(report.read_text()) if report.exists() else {}
for steps in step_counts:
    start = time.perf_counter()
    chosen = [
        c
        for i in range(0, n, 5)
        for c in best_layouts(model, prompts[i : i + 5], candidates=8, seed=seed, settings=SamplerSettings(steps=steps))
    ]
    seconds = time.perf_counter() - start
    readings = chosen_readings([stated for _, stated in pairs], chosen)
    row = f"{steps} steps, seed {seed}"
    out[row] = {
        "prompts": n,
        "seconds_per_prompt": round(seconds / n, 3),
        **{k: v for k, v in readings.items() if k != "checks"},
        **readings["checks"],
    }
    print(row, json.dumps(out[row]), flush=True)
    report.write_text(json.dumps(out, indent=1) + "\n")
