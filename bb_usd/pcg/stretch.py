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


def _slices(natural: float, target: float, low: float, high: float) -> tuple[float, float, float, float, float, float]:
    """(natural and target inner bounds, the rigid slabs' scale, the middle's scale) of one axis."""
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
    return n_lo, n_hi, t_lo, t_hi, rigid, scale


def slice_map(values: np.ndarray, natural: float, target: float, low: float, high: float) -> np.ndarray:
    """Map coordinates on one axis of a centred box from `natural` to `target` length."""
    n_lo, n_hi, t_lo, t_hi, rigid, scale = _slices(natural, target, low, high)
    return np.where(
        values <= n_lo,
        t_lo - (n_lo - values) * rigid,
        np.where(values >= n_hi, t_hi + (values - n_hi) * rigid, t_lo + (values - n_lo) * scale),
    )


def slice_unmap(values: np.ndarray, natural: float, target: float, low: float, high: float) -> np.ndarray:
    """slice_map's inverse: where in the natural box a stretched coordinate came from (a middle
    stretched from nothing maps to its one natural coordinate)."""
    n_lo, n_hi, t_lo, t_hi, rigid, scale = _slices(natural, target, low, high)
    middle = n_lo + (values - t_lo) / scale if scale > 0 else np.full_like(values, n_lo)
    return np.where(
        values <= t_lo,
        n_lo - (t_lo - values) / rigid,
        np.where(values >= t_hi, n_hi + (values - t_hi) / rigid, middle),
    )


def map_points(
    points: np.ndarray, natural: np.ndarray, target: np.ndarray, border: Border, mapping=slice_map
) -> np.ndarray:
    out = np.empty_like(points, dtype=np.float64)
    for axis in range(3):
        low, high = border.margins[axis]
        out[:, axis] = mapping(points[:, axis], float(natural[axis]), float(target[axis]), low, high)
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


def unstretch_points(
    points: np.ndarray, rule: str, natural: np.ndarray, target: np.ndarray, border: Border, bounds=None
) -> np.ndarray:
    """Where in the natural asset box stretched points came from: for a `scale` part, whose
    natural `bounds` (lo, hi) must be given, stretch_vertices' inverse; for every other part the
    slice map's, as if it had moved vertex by vertex (exact for `fixed-border`; a `tile` or
    `profile` part, rebuilt at its size, lines up with the fixed borders around it)."""
    if rule != "scale":
        return map_points(points, natural, target, border, mapping=slice_unmap)
    if bounds is None:
        raise ValueError("a scale part's natural bounds are needed to unstretch it")
    lo, hi = bounds
    new_lo, new_hi = map_points(np.stack([lo, hi]), natural, target, border)
    span = np.where(new_hi - new_lo > 1e-12, new_hi - new_lo, 1.0)
    return lo + (points - new_lo) * ((hi - lo) / span)
