"""The rules' storey heights (`bb_usd.rules.WALL_HEIGHT_M`), fitted on the train split and
checked on val (run from the repository root after `bb-usd dataset build`).

A layout sampled in the unit cube gets its metres from what the prompt states. With a storey
count, the shipped rule until now put STOREY_M = 3.0 m per storey over the walls' height; on the
grammar's own buildings that recovers 0.80x of the true scale (median over train), because a
ground storey with its plinth, parapet or shop front is taller, and warehouses, schools and
churches have tall storeys. This fits the walls' height as `ground + upper * (storeys - 1)` for
each function a prompt can state (and once for all, used when it states none), by least squares
on the relative error, and reports each rule's recovered/true scale on val, whose buildings are
scaled from their own descriptions (the first), as `generate` scales a sample. Writes fit.json."""

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from bb_usd.dataset.build import load_split
from bb_usd.layout import BoxLayout
from bb_usd.prompt import parse_prompt
from bb_usd.rules import _wall_height


def fit(pairs):
    storeys, height = np.array(pairs, dtype=float).T
    design = np.stack([np.ones_like(storeys), storeys - 1], 1) / height[:, None]
    ground, upper = np.linalg.lstsq(design, np.ones_like(height), rcond=None)[0]
    return round(float(ground), 2), round(float(upper), 2)


train = load_split(Path("data/blocks"), "train")
by_function = defaultdict(list)
for record in train:
    by_function[record.spec.function].append((record.spec.storeys, _wall_height(record.boxes)))
table = {function: fit(pairs) for function, pairs in sorted(by_function.items())}
table["(not stated)"] = fit([p for pairs in by_function.values() for p in pairs])


def recovered(record, rule):
    unit = BoxLayout.from_metric(record.boxes)
    stated = parse_prompt(record.descriptions[0])
    ground, upper = rule(stated.function)
    return (ground + upper * (stated.storeys - 1)) / _wall_height(unit.boxes) / unit.scale_m


rules = {
    "3.0 m a storey (the last rule)": lambda function: (3.0, 3.0),
    "fitted per function": lambda function: table.get(function, table["(not stated)"]),
}
report = {"wall_height_m (ground, upper), fitted on train": table, "train buildings": len(train)}
for split in ("train", "val"):
    records = [r for r in load_split(Path("data/blocks"), split) if parse_prompt(r.descriptions[0]).storeys]
    for name, rule in rules.items():
        ratio = np.array([recovered(r, rule) for r in records])
        report[f"{split}: {name}"] = {
            "buildings": len(records),
            "recovered/true median": round(float(np.median(ratio)), 3),
            "q10": round(float(np.percentile(ratio, 10)), 3),
            "q90": round(float(np.percentile(ratio, 90)), 3),
            "mean |log|": round(float(np.mean(np.abs(np.log(ratio)))), 3),
        }
print(json.dumps(report, indent=1))
Path("docs/eval/tuning/metric-scale/fit.json").write_text(json.dumps(report, indent=1) + "\n")
