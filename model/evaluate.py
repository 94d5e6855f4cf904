"""`bb-usd eval`: sample every available model on the test prompts and score them together.

The protocol, pinned and written into every report:
- reference set: the Blocks test split's boxes (never tuned on);
- prompts: for test building i, description number i mod (its description count), in id order;
- one sample per prompt for each of the sampling `seeds` (default 0, 1, 2), DDIM `steps` with
  guidance `guidance` for diffusion models; every seed is a row of its own, and a summary gives
  each model's mean and spread over the seeds, FD also as its excess over the floor;
- floor: the val split's real buildings, the same count (the test split scores 0 against itself);
- paraphrased prompts: the hand-written set `bb_usd/metrics/paraphrased_prompts.jsonl` (people's
  phrasing, hand-labelled attributes, never trained or tuned on), scored for faithfulness only;
- image metrics: EfficientNet-Lite0 features of the 224 px top-view renders;
- layout metrics: the shipped layout encoder (model/layout_encoder.pt), trained on train only;
- speed: layouts per second for each model and sampler at equal steps, measured in this run.
`--quick` uses the first 100 test buildings and skips DDPM-1000 sampling of the set unless
`--ddpm-set` asks for it. `--chain` replaces each diffusion model's row by one row per stage of
the sampling chain: the raw model, + energy guidance, + the attachment step, + best of K, + the
two-pass sampler's second pass (the
chain rows are scaled by the prompt's stated storeys, as `generate` scales its layouts).

Tuning (guidance, sampler steps) happens on `--split val` instead: the val split is then the
reference and the prompts, and the first buildings of the train split are the floor, so the
test split is never looked at while choosing settings. `--no-speed` skips the speed timings.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import torch

from bb_usd.errors import InputError
from bb_usd.files import write_atomically
from bb_usd.model import defaults
from bb_usd.model.checkpoint import LoadedModel, load_checkpoint
from bb_usd.model.sample import SamplerSettings, sample_layouts
from bb_usd.rules import recover_metres

if TYPE_CHECKING:
    from bb_usd.prompt import PromptAttributes

SPEED_BATCH = 16


@dataclass(frozen=True)
class EvalSettings:
    data: Path
    checkpoints: dict[str, Path]
    out: Path
    quick: bool = False
    steps: int = defaults.STEPS
    guidance: float = defaults.GUIDANCE
    inception_weights: Path | None = None
    split: str = "test"
    speed: bool = True
    seeds: tuple[int, ...] = (0, 1, 2)
    paraphrased: bool = True
    ddpm_set: bool | None = None  # sample the set with DDPM too; default: only in a full run
    energy_guidance: bool = defaults.ENERGY_GUIDANCE
    chain: bool = False  # one row per stage of the sampling chain (CHAIN_STAGES)
    candidates: int = defaults.CANDIDATES


# The sampling chain, stage by stage: (row suffix, energy guidance, settled, best of K, passes).
CHAIN_STAGES = (
    ("raw", False, False, False, 1),
    ("+ energy", True, False, False, 1),
    ("+ energy + attachment", True, True, False, 1),
    ("+ energy + attachment + best of {K}", True, True, True, 1),
    ("+ energy + attachment + best of {K} + second pass", True, True, True, 2),
)


def shipped_layout_encoder() -> Path:
    return Path(str(resources.files("bb_usd.model"))) / "layout_encoder.pt"


def test_prompts(records) -> list[tuple[str, PromptAttributes]]:
    """(prompt text, stated attributes) per reference building, by the protocol's rule."""
    pairs = []
    for i, record in enumerate(records):
        description = record.descriptions[i % len(record.descriptions)]
        pairs.append((description.text, description.stated))
    return pairs


def paraphrased_prompts() -> list[tuple[str, PromptAttributes]]:
    """(prompt, hand-labelled stated attributes) of the hand-written paraphrase set."""
    from bb_usd.prompt import PromptAttributes

    path = Path(str(resources.files("bb_usd.metrics"))) / "paraphrased_prompts.jsonl"
    rows = [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    return [(row["prompt"], PromptAttributes.model_validate(row["stated"])) for row in rows]


def portable(path: Path | str) -> str:
    """A path as a report may record it: relative to the working folder, or to the installed
    package, never a machine's absolute path."""
    resolved = Path(path).resolve()
    package = Path(str(resources.files("bb_usd"))).resolve()
    for root, prefix in ((Path.cwd().resolve(), ""), (package, "bb_usd/")):
        if resolved.is_relative_to(root):
            return prefix + str(resolved.relative_to(root))
    return resolved.name


def set_name(model: str, seed: int, seeds: tuple[int, ...]) -> str:
    return model if len(seeds) == 1 else f"{model} · seed {seed}"


def _metric(layouts) -> list:
    return [recover_metres(unit) if unit.boxes else [] for unit in layouts]


def sample_set(model: LoadedModel, prompts: list[str], seed: int, settings: SamplerSettings) -> tuple[list, float]:
    started = time.perf_counter()
    layouts = [group[0] for group in sample_layouts(model, prompts, seed=seed, settings=settings)]
    return _metric(layouts), time.perf_counter() - started


def chain_set(
    model: LoadedModel,
    prompts: list[str],
    seed: int,
    settings: SamplerSettings,
    *,
    settled: bool,
    candidates: int,
    passes: int = 1,
) -> list:
    """One chain stage's layouts in metres, scaled as `generate` scales them (a storey count the
    prompt states sets the scale): raw samples, or the verifier's best of `candidates` settled,
    after `passes` passes of the two-pass sampler."""
    from bb_usd.candidates import best_layouts
    from bb_usd.prompt import parse_prompt

    if settled:
        return [
            c.settled.boxes
            for c in best_layouts(model, prompts, candidates=candidates, seed=seed, settings=settings, passes=passes)
        ]
    layouts = [group[0] for group in sample_layouts(model, prompts, seed=seed, settings=settings)]
    stated = [parse_prompt(p) for p in prompts]
    return [recover_metres(unit, None, s.storeys, s.function) if unit.boxes else [] for unit, s in zip(layouts, stated)]


def stage_sets(model: LoadedModel, name: str, settings: EvalSettings, ddim: SamplerSettings):
    """(row name, sampler function (prompts, seed) -> metric layouts) for a model's rows: the
    model as sampled, or with `chain` one row per stage of CHAIN_STAGES."""
    if not settings.chain or model.diffusion is None:
        return [(name, lambda prompts, seed: sample_set(model, prompts, seed, ddim)[0])]
    rows = []
    for suffix, energy, settled, best, passes in CHAIN_STAGES:
        stage = replace(ddim, energy_guidance=energy)
        k = settings.candidates if best else 1
        rows.append(
            (
                f"{name} {suffix.format(K=settings.candidates)}",
                lambda prompts, seed, stage=stage, settled=settled, k=k, passes=passes: chain_set(
                    model, prompts, seed, stage, settled=settled, candidates=k, passes=passes
                ),
            )
        )
    return rows


def layouts_per_second(model: LoadedModel, prompt: str, settings: SamplerSettings, seed: int) -> float:
    sample_layouts(model, [prompt] * 2, seed=seed, settings=settings)  # warm-up
    started = time.perf_counter()
    sample_layouts(model, [prompt] * SPEED_BATCH, seed=seed, settings=settings)
    return SPEED_BATCH / (time.perf_counter() - started)


def run_eval(settings: EvalSettings) -> dict:
    from bb_usd.dataset.build import load_split
    from bb_usd.metrics.layout_encoder import load_layout_encoder
    from bb_usd.metrics.report import (
        evaluate,
        markdown_paraphrase_table,
        markdown_seed_table,
        markdown_table,
        seed_summary,
    )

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
    ddim = SamplerSettings(
        sampler="ddim", steps=settings.steps, guidance=settings.guidance, energy_guidance=settings.energy_guidance
    )
    ddpm = SamplerSettings(sampler="ddpm", guidance=settings.guidance, energy_guidance=settings.energy_guidance)
    ddpm_set = not settings.quick if settings.ddpm_set is None else settings.ddpm_set

    floor_name = f"{floor_split} split (floor)"
    # The floor carries its own descriptions' stated attributes (by the same rule as the prompts),
    # so its faithfulness row is the ceiling a check can reach on real data: for the
    # encoder-judged checks, the encoder's own accuracy.
    named: dict[str, list] = {
        floor_name: [
            (stated_attrs, [b.to_box() for b in r.boxes]) for (_, stated_attrs), r in zip(test_prompts(floor), floor)
        ]
    }
    speed: dict[str, dict] = {}
    seeds = tuple(settings.seeds)
    if not seeds:
        raise InputError("--seeds: give at least one sampling seed")
    groups: dict[str, list[str]] = {}
    paraphrase = paraphrased_prompts() if settings.paraphrased else []
    paraphrased: dict[str, list] = {}
    models = {name: load_checkpoint(path) for name, path in settings.checkpoints.items()}
    for name, model in models.items():
        for row, sampler in stage_sets(model, name, settings, ddim):
            groups[row] = []
            for seed in seeds:
                started = time.perf_counter()
                boxes = sampler(prompts, seed)
                seconds = time.perf_counter() - started
                named[set_name(row, seed, seeds)] = list(zip(stated, boxes))
                groups[row].append(set_name(row, seed, seeds))
                if paraphrase:
                    layouts = sampler([p for p, _ in paraphrase], seed)
                    paraphrased.setdefault(row, []).append(list(zip([s for _, s in paraphrase], layouts)))
            speed[row] = {"eval_set_seconds": round(seconds, 1)}
        if settings.speed:
            speed.setdefault(name, {})["ddim_%d_layouts_per_s" % settings.steps] = round(
                layouts_per_second(model, prompts[0], ddim, seeds[0]), 3
            )
            if model.diffusion is not None:
                speed[name][f"ddpm_{model.diffusion.steps}_layouts_per_s"] = round(
                    layouts_per_second(model, prompts[0], ddpm, seeds[0]), 3
                )
        if model.diffusion is not None and ddpm_set:
            ddpm_boxes, _ = sample_set(model, prompts, seeds[0], ddpm)
            named[f"{name} (ddpm-{model.diffusion.steps})"] = list(zip(stated, ddpm_boxes))
    encoder = load_layout_encoder(shipped_layout_encoder())
    protocol = {
        "reference": f"Blocks {settings.split} split of {portable(settings.data)} "
        f"({count} buildings{', first 100' if settings.quick else ''})",
        "prompts": f"{settings.split} building i -> its description i mod n, in id order",
        "samples_per_prompt": 1,
        "seeds": list(seeds),
        "paraphrased_prompts": len(paraphrase),
        "sampler": f"ddim-{settings.steps}, guidance {settings.guidance}",
        "energy_guidance": settings.energy_guidance,
        "chain": (
            f"rows {', '.join(s.format(K=settings.candidates) for s, *_ in CHAIN_STAGES)}, scaled by the "
            "prompt's stated storeys as generate scales"
        )
        if settings.chain
        else None,
        "floor": f"{floor_split} split, same count",
        "image_size": 224,
        "image_features": "EfficientNet-Lite0 (ImageNet)",
        "checkpoints": {
            name: {"path": portable(m.path), "sha256": m.sha256, "steps": m.step} for name, m in models.items()
        },
        "quick": settings.quick,
        "torch_threads": torch.get_num_threads(),
    }
    report = evaluate(
        named,
        [[b.to_box() for b in r.boxes] for r in reference],
        encoder,
        protocol,
        inception_weights=str(settings.inception_weights) if settings.inception_weights else None,
    )
    if report["method"].get("layout_features"):
        report["method"]["layout_features"]["path"] = portable(report["method"]["layout_features"]["path"])
    report["speed"] = speed
    report["seed_summary"] = seed_summary(report, groups, floor_name)
    report["paraphrased"] = score_paraphrased(paraphrased, encoder, len(paraphrase)) if paraphrase else None
    sections = [
        markdown_table(report),
        markdown_seed_table(report["seed_summary"]),
        markdown_paraphrase_table(report["paraphrased"]),
        speed_table(speed) if settings.speed else "",
    ]
    settings.out.mkdir(parents=True, exist_ok=True)
    write_atomically(settings.out / "eval.json", json.dumps(report, indent=2, sort_keys=True) + "\n")
    write_atomically(settings.out / "eval.md", "\n\n".join(s.strip() for s in sections if s) + "\n")
    return report


def score_paraphrased(per_model: dict[str, list], encoder, prompts: int) -> dict:
    """Each model's faithfulness on the paraphrased prompts: per check, mean and std over seeds."""
    from bb_usd.metrics.faithfulness import faithfulness

    models: dict[str, dict] = {}
    for name, seed_sets in per_model.items():
        results = [faithfulness(pairs, encoder)["checks"] for pairs in seed_sets]
        checks = sorted({c for r in results for c in r})
        models[name] = {}
        for check in checks:
            shares = [r[check]["share"] for r in results if check in r]
            models[name][check] = {
                "mean": float(np.mean(shares)),
                "std": float(np.std(shares, ddof=1)) if len(shares) > 1 else 0.0,
                "prompts": next(r[check]["prompts"] for r in results if check in r),
            }
    return {"prompts": prompts, "models": models}


def speed_table(speed: dict[str, dict]) -> str:
    """Markdown rows of the speed section: one row per model, one column per timing."""
    columns = sorted({key for timings in speed.values() for key in timings})
    lines = [
        f"**Speed** (this run, batch {SPEED_BATCH}, {torch.get_num_threads()} torch threads; "
        "ATISS is autoregressive, so its row has no DDPM)",
        "",
        "| model | " + " | ".join(columns) + " |",
        "|---" * (len(columns) + 1) + "|",
    ]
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
