"""Val (run from the repository root): energy guidance span x weight scale, one sample per prompt,
raw+energy and after settle."""

import json
import time
from pathlib import Path

import torch

import bb_usd.model.defaults as D
from bb_usd.attachment import settle
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.faithfulness import faithfulness
from bb_usd.metrics.structure import set_structure
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings, sample_layouts
from bb_usd.prompt import parse_prompt
from bb_usd.rules import recover_metres

torch.set_num_threads(1)
ref = load_split(Path("data/blocks"), "val")[:100]
pairs = test_prompts(ref)
prompts = [p for p, _ in pairs]
model = shipped_model()
base = dict(D.ENERGY_WEIGHTS)
grid = [(None, None)] + [(span, scale) for span in (0.15, 0.3, 0.5) for scale in (0.5, 1.0, 2.0)]
keys = (
    "floating_openings",
    "openings_inside_slab",
    "support",
    "overlap_pairs",
    "wall_ends_meeting",
    "roof_cover",
    "roofs_on_walls",
)
for span, scale in grid:
    t = time.time()
    if span is not None:
        D.ENERGY_SPAN = span
        D.ENERGY_WEIGHTS = tuple((k, min(1.0, v * scale)) for k, v in base.items())
    settings = SamplerSettings(energy_guidance=span is not None)
    units = [g[0] for g in sample_layouts(model, prompts, seed=0, settings=settings)]
    raw = [recover_metres(u, None, parse_prompt(p).storeys) if u.boxes else [] for u, p in zip(units, prompts)]
    settled = [settle(b).boxes if b else [] for b in raw]
    a, s = set_structure(raw), set_structure(settled)
    f = faithfulness([(st, b) for (_, st), b in zip(pairs, settled)])["checks"]
    row = {
        "span": span,
        "scale": scale,
        "s": round(time.time() - t, 1),
        "raw": {k: round(a[k], 4) for k in keys},
        "settled": {k: round(s[k], 4) for k in keys},
        "settled_storeys": round(f["storeys"]["share"], 4),
        "settled_dropped": sum(len(settle(b).dropped) for b in raw if b),
    }
    print(json.dumps(row), flush=True)
