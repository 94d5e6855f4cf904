"""Benchmarks behind `bb-usd bench ...`: medians of repeated runs, never asserted in tests."""

from __future__ import annotations

import statistics
import tempfile
import time
from importlib import resources
from pathlib import Path

from bb_usd.pipeline import BuildOptions, generate

DEFAULT_PROMPT = "a three-storey red brick townhouse with a gable roof and two balconies"


def bench_generate(prompt: str | None = None, runs: int = 5, seed: int = 0, layout_source: str = "model") -> dict:
    """Wall time of `generate` (in-process, library already loaded after the first run)."""
    prompt = prompt or DEFAULT_PROMPT
    seconds = []
    boxes = 0
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(runs + 1):
            out = Path(tmp) / f"run{run}"
            start = time.perf_counter()
            root = generate(prompt, out, seed=seed, layout_source=layout_source, options=BuildOptions())
            elapsed = time.perf_counter() - start
            if run:                                  # run 0 warms caches (asset library, pxr plugins)
                seconds.append(elapsed)
            boxes = len(list((root.parent / "geometry").iterdir()))
    return {"prompt": prompt, "seed": seed, "layout_source": layout_source, "runs": runs, "boxes": boxes,
            "median_s": round(statistics.median(seconds), 3),
            "all_s": [round(s, 3) for s in seconds]}


def bench_sample(batch: int = 16, steps: int = 50, repeats: int = 3, seed: int = 0, ddpm: bool = True) -> dict:
    """Sampling throughput of each model family at equal steps, in one run, as ratios to ours.

    Throughput does not depend on the weights, so each family is built from its shipped config
    with fresh weights: the numbers hold for trained checkpoints of the same configs. Text
    tokens are random (the text encoder's cost is the same for every family and excluded).
    """
    import torch

    from bb_usd.model.checkpoint import LoadedModel, build_network
    from bb_usd.model.diffusion import Condition, GaussianDiffusion
    from bb_usd.model.sample import SamplerSettings, run_sampler
    from bb_usd.model.train import diffusion_kwargs, load_config, model_kwargs

    configs = Path(str(resources.files("bb_usd.model"))) / "configs"
    cond = Condition(tokens=torch.randn(batch, 16, 384), mask=torch.ones(batch, 16, dtype=torch.bool))
    results: dict[str, dict] = {}
    for family in ("transformer", "diffuscene", "atiss"):
        config = load_config(configs / f"{family}.toml")
        network = build_network(family, model_kwargs(config)).eval()
        d_kwargs = diffusion_kwargs(config)
        model = LoadedModel(family=family, network=network,
                            diffusion=GaussianDiffusion(**d_kwargs) if d_kwargs else None,
                            step=0, meta={"n_slots": config.n_slots}, path=configs, sha256="")
        samplers = [SamplerSettings(sampler="ddim", steps=steps)]
        if ddpm and model.diffusion is not None:
            samplers.append(SamplerSettings(sampler="ddpm"))
        for settings in samplers:
            label = f"{family} {settings.sampler}-{settings.steps if settings.sampler == 'ddim' else model.diffusion.steps}"
            if model.diffusion is None:
                label = f"{family} autoregressive"
            times = []
            for repeat in range(repeats):
                start = time.perf_counter()
                run_sampler(model, cond, settings, torch.Generator().manual_seed(seed + repeat))
                times.append(time.perf_counter() - start)
            results[label] = {"layouts_per_s": round(batch / statistics.median(times), 3),
                              "median_s": round(statistics.median(times), 3)}
    ours = results[f"transformer ddim-{steps}"]["layouts_per_s"]
    for entry in results.values():
        entry["ratio_to_ours_ddim"] = round(entry["layouts_per_s"] / ours, 3)
    return {"batch": batch, "ddim_steps": steps, "repeats": repeats, "torch_threads": torch.get_num_threads(),
            "results": results}
