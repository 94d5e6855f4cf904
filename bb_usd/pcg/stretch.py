"""Stretching an asset's sub-component meshes from their natural size to a component's box.

Every asset carries a slice border per axis (`Border`): the slabs of its natural box within
that distance of a face are rigid, the rest in between stretches. That is 9-slice in a frame's
plane and 27-slice in 3D.
- `fixed-border` parts move vertex by vertex through the slice map, so a frame's bars keep
  their thickness and its corners stay square at any size, and an arch in the top border keeps
  its rise.
- `scale` parts have their bounds moved through the slice map and fill the new bounds
  linearly: glass that fills a frame's inside fills it at any size.
Axes outside the asset's `stretch_axes` keep their natural size, or shrink to the box when it
is smaller (an opening keeps its frame depth in a thick wall and fits a thin one). When the box
is smaller than both borders together the borders shrink in proportion: the part still fits its
box.
All of this is in the canonical asset frame (x along the face, y outward, z up, centred).
"""

from __future__ import annotations

import numpy as np

from bb_usd.assets.specs import Border

AXES = "xyz"


def target_size(natural: np.ndarray, wanted: np.ndarray, stretch_axes: str) -> np.ndarray:
    """The size the asset takes: the wanted size on stretching axes, elsewhere the natural size
    where the wanted one has room for it."""
    return np.array(
        [wanted[i] if AXES[i] in stretch_axes else min(natural[i], wanted[i]) for i in range(3)], dtype=np.float64
    )


def slice_map(values: np.ndarray, natural: float, target: float, low: float, high: float) -> np.ndarray:
    """Map coordinates on one axis of a centred box from `natural` to `target` length."""
    if low + high > target:
        shrink = target / (low + high)
        low, high = low * shrink, high * shrink
        rigid = shrink
    else:
        rigid = 1.0
    n_lo, n_hi = -natural / 2 + low / rigid, natural / 2 - high / rigid
    t_lo, t_hi = -target / 2 + low, target / 2 - high
    inner = n_hi - n_lo
    scale = (t_hi - t_lo) / inner if inner > 1e-12 else 0.0
    return np.where(
        values <= n_lo,
        t_lo - (n_lo - values) * rigid,
        np.where(values >= n_hi, t_hi + (values - n_hi) * rigid, t_lo + (values - n_lo) * scale),
    )


def map_points(points: np.ndarray, natural: np.ndarray, target: np.ndarray, border: Border) -> np.ndarray:
    out = np.empty_like(points, dtype=np.float64)
    for axis in range(3):
        low, high = border.margins[axis]
        out[:, axis] = slice_map(points[:, axis], float(natural[axis]), float(target[axis]), low, high)
    return out


def stretch_vertices(
    vertices: np.ndarray, rule: str, natural: np.ndarray, target: np.ndarray, border: Border
) -> np.ndarray:
    """A `fixed-border` or `scale` part's vertices at `target` size (see the module docstring)."""
    if rule == "fixed-border":
        return map_points(vertices, natural, target, border)
    if rule != "scale":
        raise ValueError(f"not a stretch rule for meshes: {rule!r}")
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    new_lo, new_hi = map_points(np.stack([lo, hi]), natural, target, border)
    extent = np.where(hi - lo > 1e-12, hi - lo, 1.0)
    return new_lo + (vertices - lo) * ((new_hi - new_lo) / extent)
