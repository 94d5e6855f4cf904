"""Val (run from the repository root): the second pass's K. One first pass (best of 8) per
prompt, then the second pass on each winner at K = 8 and K = 4, on the first N val prompts,
seed 0 (second pass seed 1, as `generate`)."""

import json
import sys
import time
from pathlib import Path

from bb_usd.candidates import best_layouts, second_pass
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import chosen_readings
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings

n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
prompts = [p for p, _ in pairs]
model, settings = shipped_model(), SamplerSettings()
first = [
    c
    for i in range(0, n, 5)
    for c in best_layouts(model, prompts[i : i + 5], candidates=8, seed=0, settings=settings, passes=1)
]
out = {}
for k in (8, 4):
    start = time.perf_counter()
    chosen = [second_pass(model, c, p, candidates=k, seed=1, settings=settings) for c, p in zip(first, prompts)]
    seconds = time.perf_counter() - start
    readings = chosen_readings([stated for _, stated in pairs], chosen)
    out[f"K = {k}"] = {
        "second_pass_s_per_prompt": seconds / n,
        "won": sum(c.verdict.second_pass for c in chosen),
        "wall_ends_met": readings["wall_ends_met"],
        **{name: v["share"] for name, v in readings["checks"].items()},
    }
    print(k, json.dumps(out[f"K = {k}"]), flush=True)
Path("docs/eval/tuning/second-pass-k/val.json").write_text(json.dumps(out, indent=1) + "\n")
