"""The same count on what best of 8 chooses for the first N val prompts (two passes, seed 0), as
`generate` samples them: python -P docs/eval/tuning/outward/model.py [N]. The truth is the roof
probe of measure.py, where it tells; the rest of the openings are counted as unknown."""

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from bb_usd.candidates import best_layouts
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings
from bb_usd.rules import outer_sign, wall_normal_axis

n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
prompts = [p for p, _ in test_prompts(load_split(Path("data/blocks"), "val")[:n])]
counts = Counter()
for i in range(0, n, 5):
    for chosen in best_layouts(shipped_model(), prompts[i : i + 5], candidates=8, seed=0, settings=SamplerSettings()):
        boxes = chosen.settled.boxes
        roofs = [b for b in boxes if b.category == "roof"]
        floors = [b for b in boxes if b.category == "floor"]
        walls = [b for b in boxes if b.category == "wall"]
        centre = (np.min([b.min for b in boxes], axis=0) + np.max([b.max for b in boxes], axis=0)) / 2
        for wall in walls:
            axis = wall_normal_axis(wall)
            covered = {}
            for sign in (1, -1):
                probe = (wall.min + wall.max) / 2
                probe[axis] = (wall.max if sign > 0 else wall.min)[axis] + sign * 1.0
                covered[sign] = any(np.all(r.min[:2] <= probe[:2]) and np.all(probe[:2] <= r.max[:2]) for r in roofs)
            truth = None if covered[1] == covered[-1] else (-1 if covered[1] else 1)
            floor_rule = outer_sign(wall, floors, centre)
            centre_rule = 1 if wall.center[axis] >= centre[axis] else -1
            counts["walls"] += 1
            counts["rules differ"] += floor_rule != centre_rule
            if truth is None:
                counts["truth unknown"] += 1
                continue
            counts["floor rule wrong"] += floor_rule != truth
            counts["centre rule wrong"] += centre_rule != truth
print(json.dumps(counts, indent=1))
Path("docs/eval/tuning/outward/val_model.json").write_text(json.dumps(counts, indent=1) + "\n")
