"""Val (run from the repository root): why raw samples miss their storeys. For each checkpoint,
the first N val prompts that state a storey count are sampled raw (DDIM 30, no energy guidance,
seed 0, one layout each) and read as the faithfulness metric reads them (metres from the sample's
doors, else its windows; storeys from the window rows): exact and within one, the mean of measured
minus stated, the share of samples without a door, and how row-like the windows are: the share
of windows whose bottom lies within ROW_M of another window's (the grammar's rows share one sill
height), and the windows per layout. Arguments: N, then NAME=CHECKPOINT for each row; rows merge
into rows.json beside this file, with the val buildings' own row first."""

import json
import sys
from pathlib import Path

import numpy as np
import torch

from bb_usd.dataset.build import load_split
from bb_usd.dataset.measure import measured_storeys
from bb_usd.layout import BoxLayout
from bb_usd.model.checkpoint import load_checkpoint
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings, sample_layouts
from bb_usd.rules import recover_metres

ROW_M = 0.15


def readings(layouts_m, stated) -> dict:
    measured = np.array([measured_storeys(boxes) for boxes in layouts_m])
    wanted = np.array(stated)
    row_mates, windows = [], []
    for boxes in layouts_m:
        bottoms = np.array([b.center[2] - b.size[2] / 2 for b in boxes if b.category == "window"])
        windows.append(len(bottoms))
        if len(bottoms) > 1:
            gaps = np.abs(bottoms[:, None] - bottoms[None, :]) + np.eye(len(bottoms)) * 1e9
            row_mates.extend(gaps.min(axis=1) <= ROW_M)
    return {
        "prompts": len(wanted),
        "exact": float(np.mean(measured == wanted)),
        "within_one": float(np.mean(np.abs(measured - wanted) <= 1)),
        "measured_minus_stated": float(np.mean(measured - wanted)),
        "without_a_door": float(np.mean([not any(b.category == "door" for b in boxes) for boxes in layouts_m])),
        "windows_in_a_row": float(np.mean(row_mates)),
        "windows_per_layout": float(np.mean(windows)),
    }


torch.set_num_threads(2)
report = Path(__file__).with_name("rows.json")
n = int(sys.argv[1])
records = load_split(Path("data/blocks"), "val")
pairs = [
    (record, prompt, stated)
    for record, (prompt, stated) in zip(records, test_prompts(records))
    if stated.storeys is not None
][:n]
stated = [s.storeys for _, _, s in pairs]
out = json.loads(report.read_text()) if report.exists() else {}
out["val buildings"] = readings(
    [recover_metres(BoxLayout.from_metric([b.to_box() for b in r.boxes])) for r, _, _ in pairs], stated
)
for argument in sys.argv[2:]:
    name, path = argument.split("=", 1)
    model = load_checkpoint(Path(path))
    layouts = sample_layouts(model, [p for _, p, _ in pairs], seed=0, settings=SamplerSettings(energy_guidance=False))
    out[name] = {
        "checkpoint": path,
        "sha256": model.sha256,
        **readings([recover_metres(group[0]) if group[0].boxes else [] for group in layouts], stated),
    }
    print(name, json.dumps(out[name]), flush=True)
report.write_text(json.dumps(out, indent=1) + "\n")
