"""`bb-usd eval`: sample every available model on the test prompts and score them together.

The protocol, pinned and written into every report:
- reference set: the Blocks test split's boxes (never tuned on);
- prompts: for test building i, description number i mod (its description count), in id order;
- one sample per prompt, seed `seed`, DDIM `steps` with guidance `guidance` for diffusion models;
- floor: the val split's real buildings, the same count (the test split scores 0 against itself);
- image metrics: EfficientNet-Lite0 features of the 224 px top-view renders;
- layout metrics: the shipped layout encoder (model/layout_encoder.pt), trained on train only;
- speed: layouts per second for each model and sampler at equal steps, measured in this run.
`--quick` uses the first 100 test buildings and skips DDPM-1000 sampling of the set unless
`--ddpm-set` asks for it.

Tuning (guidance, sampler steps) happens on `--split val` instead: the val split is then the
reference and the prompts, and the first buildings of the train split are the floor, so the
test split is never looked at while choosing settings. `--no-speed` skips the speed timings.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import torch

from bb_usd.errors import InputError
from bb_usd.model import defaults
from bb_usd.model.checkpoint import LoadedModel, load_checkpoint
from bb_usd.model.sample import SamplerSettings, sample_layouts
from bb_usd.rules import recover_metres

SPEED_BATCH = 16


@dataclass(frozen=True)
class EvalSettings:
    data: Path
    checkpoints: dict[str, Path]
    out: Path
    seed: int = 0
    quick: bool = False
    steps: int = defaults.STEPS
    guidance: float = defaults.GUIDANCE
    inception_weights: Path | None = None
    split: str = "test"
    speed: bool = True
    ddpm_set: bool | None = None        # sample the set with DDPM too; default: only in a full run


def shipped_layout_encoder() -> Path:
    return Path(str(resources.files("bb_usd.model"))) / "layout_encoder.pt"


def test_prompts(records) -> list[tuple[str, object]]:
    """(prompt text, stated attributes) per reference building, by the protocol's rule."""
    pairs = []
    for i, record in enumerate(records):
        description = record.descriptions[i % len(record.descriptions)]
        pairs.append((description.text, description.stated))
    return pairs


def _metric(layouts) -> list:
    return [recover_metres(unit) if unit.boxes else [] for unit in layouts]


def sample_set(model: LoadedModel, prompts: list[str], seed: int, settings: SamplerSettings) -> tuple[list, float]:
    started = time.perf_counter()
    layouts = [group[0] for group in sample_layouts(model, prompts, seed=seed, settings=settings)]
    return _metric(layouts), time.perf_counter() - started


def layouts_per_second(model: LoadedModel, prompt: str, settings: SamplerSettings, seed: int) -> float:
    sample_layouts(model, [prompt] * 2, seed=seed, settings=settings)               # warm-up
    started = time.perf_counter()
    sample_layouts(model, [prompt] * SPEED_BATCH, seed=seed, settings=settings)
    return SPEED_BATCH / (time.perf_counter() - started)


def run_eval(settings: EvalSettings) -> dict:
    from bb_usd.dataset.build import load_split
    from bb_usd.metrics.layout_encoder import load_layout_encoder
    from bb_usd.metrics.report import evaluate, markdown_table

    if settings.inception_weights is not None and not settings.inception_weights.is_file():
        raise InputError(f"{settings.inception_weights}: --inception-weights file not found")
    if settings.split not in ("test", "val"):
        raise InputError(f"--split: must be test or val, got {settings.split!r}")
    floor_split = "val" if settings.split == "test" else "train"
    reference = load_split(settings.data, settings.split)
    floor = load_split(settings.data, floor_split)
    if settings.quick:
        reference, floor = reference[:100], floor[:100]
    count = min(len(reference), len(floor))
    reference, floor = reference[:count], floor[:count]
    pairs = test_prompts(reference)
    prompts = [p for p, _ in pairs]
    stated = [s for _, s in pairs]
    ddim = SamplerSettings(sampler="ddim", steps=settings.steps, guidance=settings.guidance)
    ddpm = SamplerSettings(sampler="ddpm", guidance=settings.guidance)
    ddpm_set = not settings.quick if settings.ddpm_set is None else settings.ddpm_set

    named: dict[str, list] = {f"{floor_split} split (floor)": [(None, [b.to_box() for b in r.boxes]) for r in floor]}
    speed: dict[str, dict] = {}
    models = {name: load_checkpoint(path) for name, path in settings.checkpoints.items()}
    for name, model in models.items():
        boxes, seconds = sample_set(model, prompts, settings.seed, ddim)
        named[name] = list(zip(stated, boxes))
        speed[name] = {"eval_set_seconds": round(seconds, 1)}
        if settings.speed:
            speed[name]["ddim_%d_layouts_per_s" % settings.steps] = round(layouts_per_second(model, prompts[0], ddim, settings.seed), 3)
            if model.diffusion is not None:
                speed[name][f"ddpm_{model.diffusion.steps}_layouts_per_s"] = round(layouts_per_second(model, prompts[0], ddpm, settings.seed), 3)
        if model.diffusion is not None and ddpm_set:
            ddpm_boxes, _ = sample_set(model, prompts, settings.seed, ddpm)
            named[f"{name} (ddpm-{model.diffusion.steps})"] = list(zip(stated, ddpm_boxes))
    encoder = load_layout_encoder(shipped_layout_encoder())
    protocol = {
        "reference": f"Blocks {settings.split} split of {settings.data} ({count} buildings{', first 100' if settings.quick else ''})",
        "prompts": f"{settings.split} building i -> its description i mod n, in id order",
        "samples_per_prompt": 1, "seed": settings.seed,
        "sampler": f"ddim-{settings.steps}, guidance {settings.guidance}",
        "floor": f"{floor_split} split, same count", "image_size": 224, "image_features": "EfficientNet-Lite0 (ImageNet)",
        "checkpoints": {name: {"path": str(m.path), "sha256": m.sha256, "steps": m.step} for name, m in models.items()},
        "quick": settings.quick, "torch_threads": torch.get_num_threads(),
    }
    report = evaluate(named, [[b.to_box() for b in r.boxes] for r in reference], encoder, protocol,
                      inception_weights=str(settings.inception_weights) if settings.inception_weights else None)
    report["speed"] = speed
    settings.out.mkdir(parents=True, exist_ok=True)
    (settings.out / "eval.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    (settings.out / "eval.md").write_text(markdown_table(report) + "\n\n" + speed_table(speed) + "\n")
    return report


def speed_table(speed: dict[str, dict]) -> str:
    """Markdown rows of the speed section: one row per model, one column per timing."""
    columns = sorted({key for timings in speed.values() for key in timings})
    lines = [f"**Speed** (this run, batch {SPEED_BATCH}, {torch.get_num_threads()} torch threads; "
             "ATISS is autoregressive, so its row has no DDPM)", "",
             "| model | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for name, timings in speed.items():
        lines.append(f"| {name} | " + " | ".join(str(timings.get(c, "—")) for c in columns) + " |")
    return "\n".join(lines)


def parse_checkpoints(items: list[str]) -> dict[str, Path]:
    """NAME=PATH pairs from the command line."""
    out = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise InputError(f"--model: expected NAME=CHECKPOINT, got {item!r}")
        out[name] = Path(path)
    return out
