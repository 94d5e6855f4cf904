"""The renderers' benchmark: layout.png and preview.png of random layouts, and the layout
generator it draws them from."""

from __future__ import annotations

import statistics
import time

import numpy as np

from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, Box, BoxLayout


def random_layout(rng: np.random.Generator, n_boxes: int = 40) -> BoxLayout:
    """A random building-sized layout (metres, then normalised): walls, slabs and small parts."""
    cats = rng.integers(0, len(CATEGORIES), size=n_boxes)
    centre = rng.uniform([0, 0, 0], [20, 14, 12], size=(n_boxes, 3))
    size = rng.uniform([0.1, 0.1, 0.1], [10, 8, 6], size=(n_boxes, 3))
    boxes = [
        Box(category=CATEGORIES[int(c)], center=tuple(p.tolist()), size=tuple(s.tolist()))
        for c, p, s in zip(cats, centre, size)
    ]
    return BoxLayout.from_metric(boxes)


def bench_render(n: int = 200, repeats: int = 5, seed: int = 0, size: int = 256, n_boxes: int = 40) -> dict:
    """Render n random ~40-box layouts `repeats` times per view; median layouts per second.

    Timings include everything `render_layout` does (reading the pydantic boxes, sorting,
    rasterising, making the PIL image), not the PNG encoding.
    """
    from bb_usd.render import render_layout

    if n < 1 or repeats < 1:
        raise InputError("bench: n and repeats must be at least 1")
    rng = np.random.default_rng(seed)
    layouts = [random_layout(rng, n_boxes) for _ in range(n)]
    result: dict = {"n": n, "repeats": repeats, "seed": seed, "size": size, "boxes": n_boxes}
    for view in ("top", "oblique"):
        rates = []
        for _ in range(repeats):
            start = time.perf_counter()
            for layout in layouts:
                render_layout(layout, view, size)
            rates.append(n / (time.perf_counter() - start))
        result[f"{view}_layouts_per_s"] = statistics.median(rates)
        result[f"{view}_all_layouts_per_s"] = rates
    return result
