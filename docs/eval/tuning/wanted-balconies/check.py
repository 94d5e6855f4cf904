"""Balconies asked for without a count (`PromptAttributes.wants_balconies`), on prompts in our
own words (not the val split: its grammar descriptions always give a count, and not the
paraphrased set, which is never tuned on). Best of 8 with two passes as `generate` samples,
seed 0, with the verifier ignoring `wants_balconies` and holding layouts to it; prints and
writes to result.json the balconies each chosen layout has. Run from the repository root."""

import json
from pathlib import Path

import torch

import bb_usd.verifier as verifier
from bb_usd.candidates import best_layouts
from bb_usd.layout_sources import shipped_model
from bb_usd.model.sample import SamplerSettings

PROMPTS = [
    "a five floor block of flats with balconies on every level",
    "a three storey townhouse with balconies on every floor and a gable roof",
    "a seaside hotel with balconies facing the water",
    "an apartment block with balconies",
    "a modern villa with balconies and a flat roof",
    "flats with a balcony on each floor",
    "a tall residential tower with balconies",
    "a brick tenement with balconies and a hip roof",
]

torch.set_num_threads(1)
model = shipped_model()
parts = verifier.penalty_parts
out = {}
for name, ignore in (("ignoring wants_balconies", True), ("holding layouts to it (shipped)", False)):
    verifier.penalty_parts = (
        (lambda s, o, stated: parts(s, o, stated.model_copy(update={"wants_balconies": None}))) if ignore else parts
    )
    chosen = best_layouts(model, PROMPTS, candidates=8, seed=0, settings=SamplerSettings())
    counts = [sum(b.category == "balcony" for b in c.settled.boxes) for c in chosen]
    out[name] = {"balconies": dict(zip(PROMPTS, counts)), "with_balconies": sum(n > 0 for n in counts) / len(counts)}
    print(name, json.dumps(out[name]), flush=True)
Path("docs/eval/tuning/wanted-balconies/result.json").write_text(json.dumps(out, indent=1) + "\n")
