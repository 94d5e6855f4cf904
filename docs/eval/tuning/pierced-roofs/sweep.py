"""Val (run from the repository root): the attachment step with and without raising a roof that
the walls under it pierce by more than seating reaches (`attachment.lift_pierced_roofs`): a
tenement's flat roof sampled at 11.4 m through walls 17 m tall. Best of 8 with two passes as
`generate` samples, on the first N val prompts, seed 0, with every other rule as shipped (the
corner and slab rules of `docs/eval/tuning/corners/` and `slabs/` included). Each row also counts
the chosen layouts with such a roof, read by the rule on a copy of the settled boxes.
Arguments: N, then the rows to run (0 without, 1 with, shipped), merged into val.json."""
import json, sys
from pathlib import Path
import torch
import bb_usd.attachment as attachment
from bb_usd.candidates import best_layouts
from bb_usd.dataset.build import load_split
from bb_usd.metrics.chosen import chosen_readings
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings
from bb_usd.pipeline import shipped_model

SHIPPED = attachment.lift_pierced_roofs


def defects(boxes):
    walls = attachment._Walls(boxes)
    return {"pierced_roof": SHIPPED(list(boxes), walls, list(range(len(walls.index))), frozenset())}


torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
only = [int(r) for r in sys.argv[2:]]
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
prompts = [p for p, _ in pairs]
model = shipped_model()
report = Path("docs/eval/tuning/pierced-roofs/val.json")
out = json.loads(report.read_text()) if report.exists() else {}
rows = {"without raising pierced roofs": lambda boxes, walls, live, fixed: 0,
        "pierced roofs raised onto their walls (shipped)": SHIPPED}
for number, (name, rule) in enumerate(rows.items()):
    if only and number not in only:
        continue
    attachment.lift_pierced_roofs = rule
    chosen = [c for i in range(0, n, 5) for c in best_layouts(model, prompts[i:i + 5], candidates=8, seed=0,
                                                              settings=SamplerSettings())]
    found = [defects(c.settled.boxes) for c in chosen]
    readings = chosen_readings([stated for _, stated in pairs], chosen)
    out[name] = {**{f"layouts_with_{k}": sum(f[k] > 0 for f in found) / len(found) for k in found[0]},
                 **{k: v for k, v in readings.items() if k != "checks"},
                 **{k: v["share"] for k, v in readings["checks"].items()}}
    print(name, json.dumps(out[name]), flush=True)
    report.write_text(json.dumps({name: out[name] for name in rows if name in out}, indent=1) + "\n")
