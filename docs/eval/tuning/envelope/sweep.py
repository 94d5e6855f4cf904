"""Val (run from the repository root): the attachment step with and without its envelope rules
(facades under a roof closed, roofs widened over walls just beyond them, roofs trimmed to their
eaves, walls raised to their roof, walls on nothing lowered), best of 8
with two passes as `generate` samples, on the first N val prompts, seed 0. Each row also counts
the chosen layouts that the envelope rules would still change: how often the defects they fix
reach the built layout. The rows with the rules differ in UNDER_ROOF_M, how far a roof's plan
reaches over the walls it covers. The first three rows ran with DDIM 50 steps, the last two
(without and with the roofs trimmed to their eaves) with 30, the default since."""

import json
import sys
from importlib import import_module
from pathlib import Path

import torch

import bb_usd.attachment.attachables as attachables
import bb_usd.attachment.geometry as geometry
from bb_usd.attachment.tolerances import UNDER_ROOF_M
from bb_usd.candidates import best_layouts
from bb_usd.dataset.build import load_split
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import chosen_readings
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings

# `_settle_once` calls each step as a global of bb_usd.attachment.settle, so a row swaps steps there (not
# `import bb_usd.attachment.settle as ...`: that gives the package's `settle`, the function).
steps = import_module("bb_usd.attachment.settle")
# Each module that reads UNDER_ROOF_M imported its own binding of it, so a row sets it on each of them.
UNDER_ROOF_READERS = (attachables, geometry)

RULES = (
    "close_open_facades",
    "raise_walls_to_roofs",
    "lower_walls_onto_supports",
    "reach_roofs_over_walls",
    "trim_roofs_to_eaves",
)
ORIGINAL = {name: getattr(steps, name) for name in RULES}
OFF = {
    "close_open_facades": lambda walls, live, roofs: (0, []),
    "raise_walls_to_roofs": lambda walls, live, roofs: 0,
    "lower_walls_onto_supports": lambda boxes, walls, live, ground: 0,
    "reach_roofs_over_walls": lambda boxes, walls, live, fixed: 0,
    "trim_roofs_to_eaves": lambda boxes, walls, live, fixed: 0,
}
NO_TRIM = {**ORIGINAL, "trim_roofs_to_eaves": OFF["trim_roofs_to_eaves"]}
NO_WIDENING = {**NO_TRIM, "reach_roofs_over_walls": OFF["reach_roofs_over_walls"]}


def defects(boxes):
    """What each envelope rule would change in a settled layout, run on a copy."""
    walls = geometry.Walls(boxes)
    live = list(range(len(walls.index)))
    roofs = [(b.min, b.max) for b in boxes if b.category == "roof"]
    closed, added = ORIGINAL["close_open_facades"](walls, live, roofs)
    return {
        "open_facade": closed,
        "roof_short_of_walls": ORIGINAL["reach_roofs_over_walls"](list(boxes), walls, live, frozenset()),
        "roof_past_eaves": ORIGINAL["trim_roofs_to_eaves"](list(boxes), walls, live, frozenset()),
        "short_of_roof": ORIGINAL["raise_walls_to_roofs"](walls, live, roofs),
        "on_nothing": ORIGINAL["lower_walls_onto_supports"](boxes, walls, live, 0.0),
    }


torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
only = [int(r) for r in sys.argv[2:]]  # row numbers to run, merged into val.json; default all
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
prompts = [p for p, _ in pairs]
model = shipped_model()
report = Path("docs/eval/tuning/envelope/val.json")
out = json.loads(report.read_text()) if only and report.exists() else {}
SHIPPED = UNDER_ROOF_M
rows = {
    "without envelope rules": (OFF, SHIPPED),
    "with envelope rules, UNDER_ROOF_M 0.5, no roof widening": (NO_WIDENING, 0.5),
    f"with envelope rules, UNDER_ROOF_M {SHIPPED}, no roof widening": (NO_WIDENING, SHIPPED),
    f"with envelope rules, UNDER_ROOF_M {SHIPPED} and roofs widened": (NO_TRIM, SHIPPED),
    f"with envelope rules, UNDER_ROOF_M {SHIPPED}, roofs widened and trimmed to their eaves (shipped)": (
        ORIGINAL,
        SHIPPED,
    ),
}
for number, (name, (rules, under_roof)) in enumerate(rows.items()):
    if only and number not in only:
        continue
    for rule, fn in rules.items():
        setattr(steps, rule, fn)
    for module in UNDER_ROOF_READERS:
        module.UNDER_ROOF_M = under_roof
    chosen = [
        c
        for i in range(0, n, 5)
        for c in best_layouts(model, prompts[i : i + 5], candidates=8, seed=0, settings=SamplerSettings())
    ]
    found = [defects(c.settled.boxes) for c in chosen]
    readings = chosen_readings([stated for _, stated in pairs], chosen)
    out[name] = {
        **{f"layouts_with_{k}": sum(f[k] > 0 for f in found) / len(found) for k in found[0]},
        **{k: v for k, v in readings.items() if k != "checks"},
        **{k: v["share"] for k, v in readings["checks"].items()},
    }
    print(name, json.dumps(out[name]), flush=True)
report.write_text(json.dumps({name: out[name] for name in rows if name in out}, indent=1) + "\n")
