"""Val, through the whole sampler (run from the repository root): models compared as `generate`
uses them, best of 8 with two passes, every attachment rule as shipped, on the first N val
prompts, seed 0, one thread. Arguments: N, then NAME=CHECKPOINT for each row; rows merge into
pipeline.json beside this file (or the file named by BB_SWEEP_REPORT). Each row also reads the bare
storeys of windowed walls cut for the stated storeys, as the tall-storeys sweep does."""

import json
import os
import sys
from pathlib import Path

import torch

import bb_usd.attachment as attachment
from bb_usd.dataset.build import load_split
from bb_usd.metrics.chosen import sweep_row
from bb_usd.model.checkpoint import load_checkpoint
from bb_usd.model.evaluate import test_prompts

torch.set_num_threads(1)
report = Path(os.environ.get("BB_SWEEP_REPORT", Path(__file__).with_name("pipeline.json")))
n = int(sys.argv[1])
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
out = json.loads(report.read_text()) if report.exists() else {}
for argument in sys.argv[2:]:
    name, path = argument.split("=", 1)
    model = load_checkpoint(Path(path))
    chosen, row = sweep_row(model, pairs)
    counts = [
        attachment.bare_storeys(c.settled.boxes, stated.storeys)
        for c, (_, stated) in zip(chosen, pairs)
        if stated.storeys
    ]
    out[name] = {
        "checkpoint": path,
        "sha256": model.sha256,
        "prompts": n,
        "bare_cut_storeys_share": sum(b for _, b in counts) / max(1, sum(t for t, _ in counts)),
        **row,
    }
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps(out, indent=1) + "\n")
