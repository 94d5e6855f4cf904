"""Val (run from the repository root): which closes of a wall's end onto a wall it crosses the
attachment step may make (`bb_usd.attachment.geometry.Walls.may_close`). A wall crossing another
near its end overshoots the corner and is cut back onto it; cutting both ends of a wall onto one
wall it crosses turned a tenement into a sheet (each side wall cut to a 0.05 m post on one
middle wall). The rules tried: `any` (every close, as before), `overshoot-X` (cut at most X m
off the wall) and `min-length` (the shipped rule: never leave the wall shorter than
MIN_WALL_LENGTH_M). Best of 8 with two passes as `generate` samples, on the first N val prompts,
seed 0. Each row also counts the chosen layouts with a stub wall (shorter than STUB_M; the
grammar's walls are at least 3.1 m long over 400 train buildings) and with a plan narrower than
NARROW_M (the grammar's shortest plan side is 3.9 m). Rows are named by the rule and the
verifier's STUB_WALLS_WEIGHT (0: stub walls not penalised); give them as arguments, e.g.
`any/0 min-length/1`."""

import json
import sys
from pathlib import Path

import numpy as np
import torch

import bb_usd.verifier as verifier
from bb_usd.attachment.geometry import Walls
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import sweep_row
from bb_usd.model.evaluate import test_prompts

STUB_M = 1.0
NARROW_M = 2.0


def defects(boxes):
    walls = [b for b in boxes if b.category == "wall"]
    if not walls:
        return {"stub_wall": 0, "narrow_plan": 0}
    sizes = np.array([w.size for w in walls])
    lengths = np.max(sizes[:, :2], axis=1)
    lo, hi = np.min([w.min for w in walls], axis=0), np.max([w.max for w in walls], axis=0)
    return {"stub_wall": int((lengths < STUB_M).sum()), "narrow_plan": int(min(hi[:2] - lo[:2]) < NARROW_M)}


torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
rows = [row.split("/") for row in sys.argv[2:]] or [("min-length", "1.0")]
SHIPPED = Walls.may_close


def may_cut_at_most(limit):
    def may_close(walls, k, axis, end, j):
        face = (walls.lo[k] if end == 0 else walls.hi[k])[axis]
        target = walls.close_target(axis, end, j)
        return max(0.0, target - face if end == 0 else face - target) <= limit

    return may_close


def rule(name):
    if name == "any":
        return lambda walls, k, axis, end, j: True
    if name.startswith("overshoot-"):
        return may_cut_at_most(float(name.removeprefix("overshoot-")))
    assert name == "min-length", name
    return SHIPPED


pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
model = shipped_model()
report = Path("docs/eval/tuning/corners/val.json")
out = json.loads(report.read_text()) if report.exists() else {}
for closes, stub_weight in rows:
    Walls.may_close = rule(closes)  # a class attribute: every module's Walls reads it
    verifier.STUB_WALLS_WEIGHT = float(stub_weight)
    name = f"closes {closes}, STUB_WALLS_WEIGHT {float(stub_weight)}"
    _, out[name] = sweep_row(model, pairs, defects)
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps(out, indent=1) + "\n")
