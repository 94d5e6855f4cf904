"""Val (run from the repository root): the sizes of the windows a checkpoint samples raw (DDIM 30,
no energy guidance, seed 0, one layout per prompt) against the val buildings of the same prompts,
in the unit frame both are drawn in: width along the nearest wall, depth across it, the larger
plan extent (the width the attachment step gives an opening), height, and that wall's thickness
and length; medians, their ratio to the data's, and the share of windows
deeper than wide. Arguments: N (the first N val prompts), then NAME=CHECKPOINT for each row;
rows merge into widths.json beside this file."""

import json
import sys
from pathlib import Path

import numpy as np
import torch

from bb_usd.dataset.build import load_split
from bb_usd.layout import BoxLayout
from bb_usd.model.checkpoint import load_checkpoint
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings, sample_layouts
from bb_usd.rules import gap_distance, wall_normal_axis

READINGS = ("width_along_wall", "depth_across_wall", "larger_plan_extent", "height", "wall_thickness", "wall_length")


def window_sizes(boxes) -> np.ndarray:
    walls = [b for b in boxes if b.category == "wall"]
    rows = []
    for window in (b for b in boxes if b.category == "window" and walls):
        host = min(walls, key=lambda w: gap_distance(w, window))
        normal = wall_normal_axis(host)
        rows.append(
            (
                window.size[1 - normal],
                window.size[normal],
                max(window.size[:2]),
                window.size[2],
                host.size[normal],
                host.size[1 - normal],
            )
        )
    return np.array(rows, dtype=float).reshape(-1, len(READINGS))


def summary(sizes: np.ndarray, n: int) -> dict:
    return {
        **{k: float(np.median(sizes[:, i])) for i, k in enumerate(READINGS)},
        "deeper_than_wide": float(np.mean(sizes[:, 1] > sizes[:, 0])),
        "windows_per_layout": len(sizes) / n,
    }


torch.set_num_threads(1)
report = Path(__file__).with_name("widths.json")
n = int(sys.argv[1])
records = load_split(Path("data/blocks"), "val")[:n]
prompts = [prompt for prompt, _ in test_prompts(records)]
out = json.loads(report.read_text()) if report.exists() else {}
data = summary(
    np.concatenate([window_sizes(BoxLayout.from_metric([b.to_box() for b in r.boxes]).boxes) for r in records]), n
)
out["val buildings"] = data
for argument in sys.argv[2:]:
    name, path = argument.split("=", 1)
    model = load_checkpoint(Path(path))
    layouts = sample_layouts(model, prompts, seed=0, settings=SamplerSettings(energy_guidance=False))
    row = summary(np.concatenate([window_sizes(ls[0].boxes) for ls in layouts]), n)
    out[name] = {
        "checkpoint": path,
        "sha256": model.sha256,
        **row,
        **{f"{k}_ratio": row[k] / data[k] for k in READINGS},
    }
    print(name, json.dumps(out[name]), flush=True)
report.write_text(json.dumps(out, indent=1) + "\n")
