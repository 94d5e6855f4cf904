"""Val (run from the repository root): the verifier without and with its `shallow_plan` part
(1 when the walls' plan is shallower than `verifier.SHALLOWEST_PLAN_M` on its shorter side).
Best of 8 with two passes as `generate` samples, on the first N val prompts, seed 0, every rule
as shipped. Each row also counts the chosen layouts with such a plan. Arguments: N, then the rows
to run (all when none), merged into val.json (or the file named by BB_SWEEP_REPORT)."""

import os
import sys
from pathlib import Path

import numpy as np

import bb_usd.verifier as verifier
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep

SHIPPED = verifier.penalty_parts


def shallow(boxes):
    walls = [b for b in boxes if b.category == "wall"]
    if not walls:
        return {"shallow_plan": 0}
    plan = np.max([b.max[:2] for b in walls], axis=0) - np.min([b.min[:2] for b in walls], axis=0)
    return {"shallow_plan": int(min(plan) < verifier.SHALLOWEST_PLAN_M)}


def without_part(settled, openings, stated):
    parts = SHIPPED(settled, openings, stated)
    parts.pop("shallow_plan", None)
    return parts


def row(parts):
    def setup():
        verifier.penalty_parts = parts

    return setup


run_sweep(
    shipped_model(),
    Path(os.environ.get("BB_SWEEP_REPORT", "docs/eval/tuning/shallow-plan/val.json")),
    {"without shallow_plan": row(without_part), "with shallow_plan (shipped)": row(SHIPPED)},
    sys.argv[1:],
    defects=shallow,
)
