"""Which way the openings of grammar buildings face (run from the repository root):
python -P docs/eval/tuning/outward/measure.py [N]

For the first N train buildings, each door and window's attachment face (`build_rule_layout`)
against a truth the rule does not read: the outside of a wall is the side whose ground 1 m out
is under no roof (the grammar's eaves reach at most 0.69 m), where exactly one side is (walls
of a roofless terrace tier are left out). Counted for the shipped rule (`rules.outer_sign`: the
side with no floor slab just beyond the wall) and the old one (the side away from the bounding
box's centre), per footprint."""

import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from bb_usd.dataset.build import load_split
from bb_usd.layout import Generator
from bb_usd.rules import build_rule_layout

PROBE_M = 1.0


def under_roof(point: np.ndarray, roofs) -> bool:
    return any(np.all(r.min[:2] <= point[:2]) and np.all(point[:2] <= r.max[:2]) for r in roofs)


n = int(sys.argv[1]) if len(sys.argv) > 1 else 400
wrong = {"floor rule (shipped)": Counter(), "centre rule (before)": Counter()}
total = Counter()
for record in load_split(Path("data/blocks"), "train")[:n]:
    boxes = list(record.boxes)
    footprint = record.spec.footprint if record.spec else "?"
    layout = build_rule_layout(boxes, prompt="", seed=0, generator=Generator(source="procedural"))
    roofs = [b for b in boxes if b.category == "roof"]
    centre = (np.min([b.min for b in boxes], axis=0) + np.max([b.max for b in boxes], axis=0)) / 2
    for comp in layout.components:
        if comp.category not in ("door", "window") or comp.attachment is None:
            continue
        wall = layout.component(comp.attachment.target)
        lo, hi = (
            np.asarray(wall.center_m) - np.asarray(wall.size_m) / 2,
            np.asarray(wall.center_m) + np.asarray(wall.size_m) / 2,
        )
        axis = 0 if wall.size_m[0] <= wall.size_m[1] else 1
        covered = {}
        for sign in (1, -1):
            probe = (lo + hi) / 2
            probe[axis] = (hi if sign > 0 else lo)[axis] + sign * PROBE_M
            covered[sign] = under_roof(probe, roofs)
        if covered[1] == covered[-1]:
            continue
        truth = -1 if covered[1] else 1
        face = 1 if comp.attachment.face[0] == "+" else -1
        total[footprint] += 1
        wrong["floor rule (shipped)"][footprint] += face != truth
        wrong["centre rule (before)"][footprint] += (1 if wall.center_m[axis] >= centre[axis] else -1) != truth
report = {rule: {f: {"openings": total[f], "wrong": c[f]} for f in sorted(total)} for rule, c in wrong.items()}
print(json.dumps(report, indent=1))
Path("docs/eval/tuning/outward/train.json").write_text(json.dumps(report, indent=1) + "\n")
