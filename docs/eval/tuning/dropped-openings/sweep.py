"""Val (run from the repository root): the verifier's weight on dropped openings, best of 8 with
two passes as `generate` samples, on the first N val prompts, seed 0. Row "unattached only" is
the verifier before openings dropped for overlapping counted."""
import json, sys
from pathlib import Path
import numpy as np
import torch
import bb_usd.verifier as verifier
from bb_usd.candidates import best_layouts
from bb_usd.dataset.build import load_split
from bb_usd.layout import OPENINGS
from bb_usd.metrics.faithfulness import faithfulness
from bb_usd.metrics.structure import wall_roof_readings
from bb_usd.model.evaluate import test_prompts
from bb_usd.model.sample import SamplerSettings
from bb_usd.pipeline import shipped_model

torch.set_num_threads(1)
n = int(sys.argv[1]) if len(sys.argv) > 1 else 40
pairs = test_prompts(load_split(Path("data/blocks"), "val")[:n])
prompts = [p for p, _ in pairs]
model = shipped_model()
rows = {"unattached only": (frozenset({"unattached"}), 1.0), "weight 1": (frozenset({"unattached", "overlapping"}), 1.0),
        "weight 3": (frozenset({"unattached", "overlapping"}), 3.0)}
out = {}
for name, (kinds, weight) in rows.items():
    verifier.DROPPED_KINDS, verifier.DROPPED_OPENINGS_WEIGHT = kinds, weight
    chosen = [c for i in range(0, n, 5) for c in best_layouts(model, prompts[i:i + 5], candidates=8, seed=0,
                                                              settings=SamplerSettings())]
    sampled = sum(b.category in OPENINGS for c in chosen for b in c.sampled)
    dropped = sum(d.kind in ("unattached", "overlapping") and d.category in OPENINGS for c in chosen for d in c.settled.dropped)
    readings = [wall_roof_readings(c.settled.boxes) for c in chosen]
    checks = faithfulness([(stated, c.settled.boxes) for (_, stated), c in zip(pairs, chosen)])["checks"]
    out[name] = {"dropped_openings_share": dropped / sampled, "sampled_openings": sampled,
                 "wall_ends_met": sum(r["wall_ends_met"] for r in readings) / max(1, sum(r["wall_ends"] for r in readings)),
                 "roof_cover": float(np.mean([r["roof_cover"] for r in readings if r["roof_cover"] is not None])),
                 **{k: v["share"] for k, v in checks.items()}}
    print(name, json.dumps(out[name]), flush=True)
Path("docs/eval/tuning/dropped-openings/val.json").write_text(json.dumps(out, indent=1) + "\n")
