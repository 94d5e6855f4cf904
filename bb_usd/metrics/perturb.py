"""Controlled corruptions of layouts, for sanity checks of the metrics (a realism metric must
rank a corrupted copy of the data far from the data itself)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bb_usd.layout import Box
from bb_usd.vectors import vec3


def corrupt_boxes(
    boxes: Sequence[Box],
    rng: np.random.Generator,
    jitter: float = 0.0,
    size_jitter: float = 0.0,
    shuffle_categories: bool = False,
    drop: float = 0.0,
) -> list[Box]:
    """A corrupted copy of boxes in metres.

    jitter: centres move by N(0, jitter x the layout's largest extent) per axis;
    size_jitter: sizes are multiplied by exp(N(0, size_jitter));
    shuffle_categories: the categories are permuted among the boxes;
    drop: each box is removed with this probability (at least one box is kept).
    """
    boxes = list(boxes)
    if not boxes:
        return []
    lo = np.min([b.min for b in boxes], axis=0)
    hi = np.max([b.max for b in boxes], axis=0)
    extent = float(np.max(hi - lo))
    cats = [b.category for b in boxes]
    if shuffle_categories:
        cats = [cats[i] for i in rng.permutation(len(cats))]
    out = []
    for b, cat in zip(boxes, cats):
        centre = np.asarray(b.center) + rng.normal(0.0, jitter * extent, 3) if jitter else np.asarray(b.center)
        size = np.asarray(b.size) * np.exp(rng.normal(0.0, size_jitter, 3)) if size_jitter else np.asarray(b.size)
        out.append(Box(category=cat, center=vec3(centre), size=vec3(size)))
    if drop:
        keep = rng.random(len(out)) >= drop
        if not keep.any():
            keep[int(rng.integers(len(out)))] = True
        out = [b for b, k in zip(out, keep) if k]
    return out
