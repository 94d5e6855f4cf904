"""Val (run from the repository root): an opening's width on its wall, the extent the model drew
along the wall (the last rule) against the larger of its two plan extents (shipped,
`attachment.snap_opening`): 43 % of the openings the model drew for these prompts were deeper
than wide. Best of 8 with two passes as `generate` samples, on the first N val prompts, seed 0,
every other rule as shipped. Arguments: N, then the rows to run (0 the last rule, 1 shipped),
merged into val.json."""
import json, sys
from pathlib import Path
import numpy as np
import torch
import bb_usd.attachment as attachment
from bb_usd.dataset.build import load_split
from bb_usd.metrics.chosen import sweep_row
from bb_usd.model.evaluate import test_prompts
from bb_usd.pipeline import shipped_model

SHIPPED = attachment.snap_opening


def along_the_wall_as_drawn(opening, wall_lo, wall_hi):
    """The last rule: the extent along the wall is the width, whatever the other one."""
    axis = attachment._normal(wall_lo, wall_hi)
    lo, hi = opening.min.astype(float), opening.max.astype(float)
    drawn = max(hi[1 - axis] - lo[1 - axis], attachment.MOVED_M)
    # Feed the shipped snap a box whose other plan extent cannot exceed the drawn width.
    lo[axis], hi[axis] = (lo[axis] + hi[axis]) / 2 - drawn / 4, (lo[axis] + hi[axis]) / 2 + drawn / 4
    return SHIPPED(attachment._box(opening.category, lo, hi), wall_lo, wall_hi)


torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
only = [int(r) for r in sys.argv[2:]]
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
model = shipped_model()
report = Path("docs/eval/tuning/opening-width/val.json")
out = json.loads(report.read_text()) if report.exists() else {}
rows = {"width as drawn along the wall": along_the_wall_as_drawn,
        "width the larger plan extent (shipped)": SHIPPED}
for number, (name, snap) in enumerate(rows.items()):
    if only and number not in only:
        continue
    attachment.snap_opening = snap
    chosen, row = sweep_row(model, pairs)
    out[name] = row
    print(name, json.dumps(row), flush=True)
    report.write_text(json.dumps({name: out[name] for name in rows if name in out}, indent=1) + "\n")
