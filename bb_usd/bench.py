"""Benchmarks behind `bb-usd bench ...`: medians of repeated runs, never asserted in tests."""

from __future__ import annotations

import statistics
import tempfile
import time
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
