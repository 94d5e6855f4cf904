"""Val (run from the repository root): the metric scale a sampled layout gets, a flat 3.0 m a
storey and 2.1 m doors (the last rule) against the storey heights fitted per function on train
and the grammar's median door (`bb_usd.rules.STOREY_HEIGHTS_M`, `DOOR_HEIGHT_M`; fit.py). Best
of 8 with two passes as `generate` samples, on the first N val prompts, seed 0, every other rule
as shipped. Besides the sweep readings, each row gives the chosen layouts' size against the val
building each prompt describes (median ratio of the walls' plan, long and short side, and
height). Arguments: N, then the rows to run
(0 the last rule, 1 fitted, shipped), merged into val.json."""

import sys
from pathlib import Path

import numpy as np

import bb_usd.rules as rules
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep

FITTED = (dict(rules.STOREY_HEIGHTS_M), rules.DOOR_HEIGHT_M)


def plan(boxes):
    walls = [b for b in boxes if b.category == "wall"] or boxes
    extent = np.max([b.max for b in walls], 0) - np.min([b.min for b in walls], 0)
    return np.array([max(extent[:2]), min(extent[:2]), extent[2]])


def against_val(chosen, records):
    ratio = np.median([plan(c.settled.boxes) / plan(r.boxes) for c, r in zip(chosen, records)], 0)
    return {
        "plan_long_vs_val": round(float(ratio[0]), 3),
        "plan_short_vs_val": round(float(ratio[1]), 3),
        "height_vs_val": round(float(ratio[2]), 3),
    }


def scale(heights, door):
    def setup():
        rules.STOREY_HEIGHTS_M, rules.DOOR_HEIGHT_M = heights, door

    return setup


run_sweep(
    shipped_model(),
    Path("docs/eval/tuning/metric-scale/val.json"),
    {
        "3.0 m a storey, 2.1 m doors": scale({k: (3.0, 3.0) for k in FITTED[0]}, 2.1),
        "storey heights per function, 2.23 m doors (shipped)": scale(*FITTED),
    },
    sys.argv[1:],
    readings=against_val,
)
