"""The layout model's benchmarks: a whole `generate` (warm, best of K), and sampling alone,
ours against the shipped-size DiffuScene-style U-Net at equal DDIM steps and batch."""

from __future__ import annotations

import statistics
import tempfile
import time
from importlib import resources
from pathlib import Path

from bb_usd.bench import DEFAULT_PROMPT
from bb_usd.options import BuildOptions
from bb_usd.pipeline import generate


def bench_generate(prompt: str | None = None, runs: int = 5, seed: int = 0, layout_source: str = "model") -> dict:
    """Wall time of `generate` (in-process, library already loaded after the first run). For the
    model source, the default (energy guidance, best of `defaults.CANDIDATES`, `defaults.PASSES`
    passes), the same with one pass, and the plain single unguided sample are timed in the same
    run, interleaved, and compared as ratios."""
    from bb_usd.model import defaults

    prompt = prompt or DEFAULT_PROMPT
    variants = {"default": BuildOptions()}
    if layout_source == "model":
        variants["one pass"] = BuildOptions(passes=1)
        variants["single unguided sample"] = BuildOptions(candidates=1, energy_guidance=False, passes=1)
    seconds: dict[str, list[float]] = {name: [] for name in variants}
    boxes = 0
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(runs + 1):
            for name, options in variants.items():
                out = Path(tmp) / f"run{run}-{len(seconds[name])}-{name.split()[0]}"
                start = time.perf_counter()
                root = generate(prompt, out, seed=seed, layout_source=layout_source, options=options)
                elapsed = time.perf_counter() - start
                if run:  # run 0 warms caches (asset library, pxr plugins)
                    seconds[name].append(elapsed)
                if name == "default":
                    boxes = len(list((root.parent / "geometry").iterdir()))
    result = {
        "prompt": prompt,
        "seed": seed,
        "layout_source": layout_source,
        "runs": runs,
        "boxes": boxes,
        "candidates": defaults.CANDIDATES if layout_source == "model" else None,
        "median_s": round(statistics.median(seconds["default"]), 3),
        "all_s": [round(s, 3) for s in seconds["default"]],
    }
    if layout_source == "model":
        for name, key in (("one pass", "one_pass"), ("single unguided sample", "single_unguided")):
            result[f"{key}_median_s"] = round(statistics.median(seconds[name]), 3)
            result[f"{key}_all_s"] = [round(s, 3) for s in seconds[name]]
            result[f"ratio_to_{key}"] = round(
                statistics.median(seconds["default"]) / statistics.median(seconds[name]), 3
            )
    return result


def bench_sample(batch: int = 4, steps: int = 50, repeats: int = 2, seed: int = 0, ddpm: bool = True) -> dict:
    """Sampling throughput of each model family at equal steps, in one run, as ratios to ours.

    Throughput does not depend on the weights, so each family is built from its shipped config
    with fresh weights: the numbers hold for trained checkpoints of the same configs. Text
    tokens are random (the text encoder's cost is the same for every family and excluded).
    """
    import torch

    from bb_usd.model.checkpoint import LoadedModel, build_network
    from bb_usd.model.diffusion import Condition, GaussianDiffusion
    from bb_usd.model.sample import SamplerSettings, run_sampler
    from bb_usd.model.train_config import diffusion_kwargs, load_config, model_kwargs

    configs = Path(str(resources.files("bb_usd.model"))) / "configs"
    cond = Condition(tokens=torch.randn(batch, 16, 384), mask=torch.ones(batch, 16, dtype=torch.bool))
    results: dict[str, dict] = {}
    for family in ("transformer", "diffuscene", "atiss"):
        config = load_config(configs / f"{family}.toml")
        network = build_network(family, model_kwargs(config)).eval()
        d_kwargs = diffusion_kwargs(config)
        model = LoadedModel(
            family=family,
            network=network,
            diffusion=GaussianDiffusion(**d_kwargs) if d_kwargs else None,
            step=0,
            meta={"n_slots": config.n_slots},
            path=configs,
            sha256="",
        )
        samplers = [SamplerSettings(sampler="ddim", steps=steps, energy_guidance=False)]
        if family == "transformer":  # the cost of energy guidance, at the same steps
            samplers.append(SamplerSettings(sampler="ddim", steps=steps, energy_guidance=True))
        if ddpm and model.diffusion is not None:
            samplers.append(SamplerSettings(sampler="ddpm", energy_guidance=False))
        for settings in samplers:
            if model.diffusion is None:
                label = f"{family} autoregressive"
            else:
                chain_steps = settings.steps if settings.sampler == "ddim" else model.diffusion.steps
                label = f"{family} {settings.sampler}-{chain_steps}"
                if settings.energy_guidance:
                    label += " + energy"
            times = []
            for repeat in range(repeats):
                start = time.perf_counter()
                run_sampler(model, cond, settings, torch.Generator().manual_seed(seed + repeat))
                times.append(time.perf_counter() - start)
            results[label] = {
                "layouts_per_s": round(batch / statistics.median(times), 3),
                "median_s": round(statistics.median(times), 3),
            }
    ours = results[f"transformer ddim-{steps}"]["layouts_per_s"]
    for entry in results.values():
        entry["ratio_to_ours_ddim"] = round(entry["layouts_per_s"] / ours, 3)
    return {
        "batch": batch,
        "ddim_steps": steps,
        "repeats": repeats,
        "torch_threads": torch.get_num_threads(),
        "results": results,
    }
