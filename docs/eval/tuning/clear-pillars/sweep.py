"""Val (run from the repository root): the verifier's porch part counting every pillar (before)
against only the pillars standing clear of every wall (`bb_usd.verifier.clear_pillars`, shipped),
through the whole sampler as `generate` uses it (best of 8, two passes, seed 0, one thread), on
the val prompts that state a porch or its absence (the first N such). Each row also reads, of the
chosen layouts, those whose pillars all stand inside a wall (`layouts_with_buried_porch`) and
the stated-porch check as the verifier now reads it (`porch_clear`). Arguments: N, then the rows
to run (0 before, 1 shipped); merged into pipeline.json beside this file."""

import json
import sys
from pathlib import Path

import numpy as np
import torch

import bb_usd.verifier as verifier
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import sweep_row
from bb_usd.model.evaluate import test_prompts

SHIPPED = verifier.clear_pillars


def every_pillar(boxes) -> int:
    return sum(b.category == "pillar" for b in boxes)


ROWS = {"every pillar (before)": every_pillar, "clear pillars (shipped)": SHIPPED}

torch.set_num_threads(1)
report = Path(__file__).with_name("pipeline.json")
n = int(sys.argv[1])
only = [int(r) for r in sys.argv[2:]]
pairs = [(p, s) for p, s in test_prompts(load_split(Path("data/blocks"), "val")) if s.has_porch is not None][:n]
out = json.loads(report.read_text()) if report.exists() else {}
model = shipped_model()
for number, (name, count) in enumerate(ROWS.items()):
    if only and number not in only:
        continue
    verifier.clear_pillars = count
    chosen, row = sweep_row(model, pairs)
    boxes = [c.settled.boxes for c in chosen]
    out[name] = {
        "prompts": len(pairs),
        "layouts_with_buried_porch": float(np.mean([every_pillar(b) > 0 and SHIPPED(b) == 0 for b in boxes])),
        "porch_clear": float(np.mean([(SHIPPED(b) > 0) == s.has_porch for b, (_, s) in zip(boxes, pairs)])),
        **row,
    }
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps({k: out[k] for k in ROWS if k in out}, indent=1) + "\n")
verifier.clear_pillars = SHIPPED
