"""Val (run from the repository root): best of 8 (one pass) against best of 8 then second pass, same prompts, seed 0."""

import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from bb_usd.candidates import best_layouts, second_pass
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.faithfulness import faithfulness
from bb_usd.metrics.structure import wall_roof_readings
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings

torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
ref = load_split(Path("data/blocks"), "val")[:n]
pairs = test_prompts(ref)
prompts = [p for p, _ in pairs]
model = shipped_model()
settings = SamplerSettings()


def score(layouts):
    r = [wall_roof_readings(b) for b in layouts]
    ends = sum(x["wall_ends_met"] for x in r) / max(1, sum(x["wall_ends"] for x in r))
    cover = np.mean([x["roof_cover"] for x in r if x["roof_cover"] is not None])
    f = faithfulness([(st, b) for (_, st), b in zip(pairs, layouts)])["checks"]
    return {"wall_ends": ends, "roof_cover": cover, **{k: v["share"] for k, v in f.items()}}


out = {}
t = time.time()
first = []
for i in range(0, n, 10):
    first += best_layouts(model, prompts[i : i + 10], candidates=8, seed=0, settings=settings, passes=1)
out["one_pass_s"] = time.time() - t
out["one_pass"] = score([c.settled.boxes for c in first])
print(json.dumps(out), flush=True)
t = time.time()
second = []
replaced = 0
for c, p in zip(first, prompts):
    s = second_pass(model, c, p, candidates=8, seed=1, settings=settings)
    replaced += s is not c
    second.append(s)
out["two_pass_s"] = time.time() - t
out["replaced"] = replaced
out["two_pass"] = score([c.settled.boxes for c in second])
print(json.dumps(out, indent=1), flush=True)
