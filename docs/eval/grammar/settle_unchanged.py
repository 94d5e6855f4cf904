"""Data (run from the repository root): whether the attachment step leaves the grammar's own
buildings alone, as every one of its rules claims. Settles the first N buildings of a split
(default train, 400), each with its storey count as a prompt would state it, and prints how many
came back with a box moved, added or dropped, and the first few reasons.
`python -P docs/eval/grammar/settle_unchanged.py train 400` gave 0 of 400 with the roof-edge and
storey rules (and every earlier one)."""

import sys
from pathlib import Path

import numpy as np

from bb_usd.attachment import settle
from bb_usd.dataset.build import load_split

split = sys.argv[1] if len(sys.argv) > 1 else "train"
count = int(sys.argv[2]) if len(sys.argv) > 2 else 400
changed = []
for record in load_split(Path("data/blocks"), split)[:count]:
    boxes = record.to_metric_layout().boxes
    settled = settle(list(boxes), storeys=record.spec.storeys if record.spec else None)
    same = len(settled.boxes) == len(boxes) and all(
        np.allclose(a.min, b.min, atol=1e-3) and np.allclose(a.max, b.max, atol=1e-3)
        for a, b in zip(settled.boxes, boxes)
    )
    if not same or settled.dropped or settled.added:
        changed.append((record.id, [d.reason for d in settled.dropped] + [a.reason for a in settled.added]))
print(f"{len(changed)} of {count} {split} buildings changed")
for building, reasons in changed[:5]:
    print(" ", building, reasons[:3])
