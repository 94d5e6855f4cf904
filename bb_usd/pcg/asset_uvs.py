"""The asset's own texture layout, `st1`: for a texture painted for one door, window or panel
rather than a tiling one.

Every face takes the point of the asset's natural box it was stretched from (the stretch
rules run backwards, bb_usd.pcg.stretch.unstretch_points), projected on the box face it looks
toward and spread 0..1 over that face: a door's front, seen from outside, is one 0..1 square
whatever size the door is built at. So a texture made for the asset at its natural size fits
it at every size, and a fixed-border part keeps its border's share of the texture: the 9-slice
rule the geometry follows, in UV. The metre projection (`st`, bb_usd.pcg.uvs) stays the first
UV set, for tiling textures.
"""

from __future__ import annotations

import numpy as np

from bb_usd.assets.library import AssetStyle
from bb_usd.pcg.placement import TURNS, ComponentInputs
from bb_usd.pcg.stretch import target_size, unstretch_points


def unplaced(points: np.ndarray, inputs: ComponentInputs) -> np.ndarray:
    """Component-frame points back in the canonical asset frame (placed's inverse)."""
    (a, b), (c, d) = TURNS[inputs.turns]
    shifted = points - np.asarray(inputs.offset)
    x, y = shifted[:, 0], shifted[:, 1]
    return np.stack([a * x + c * y, b * x + d * y, shifted[:, 2]], axis=1)  # the transpose turns back


def _box_face_uvs(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(u, v) in 0..1 over the natural box's face that `normal` looks toward, unmirrored from
    outside; `points` are in the box's own 0..1 coordinates."""
    axis = np.argmax(np.abs(normal), axis=1)
    outward = np.take_along_axis(normal, axis[:, None], axis=1)[:, 0] >= 0
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    flip = lambda t, keep: np.where(keep[:, None], t, 1 - t)  # noqa: E731
    u = np.select([axis[:, None] == 0, axis[:, None] == 1], [flip(y, outward), flip(x, ~outward)], x)
    v = np.where(axis[:, None] == 2, flip(y, outward), z)
    return np.stack([u, v], axis=-1)


def asset_uvs(
    style: AssetStyle,
    part: str,
    vertices: np.ndarray,
    triangles: np.ndarray,
    frames: list[ComponentInputs],
    frame_of: np.ndarray,
) -> np.ndarray:
    """(len(triangles) * 3, 2) face-varying `st1` of one part, each triangle taken back through
    the frame it was placed by (`frames[frame_of[t]]`: a railing's runs each have their own)."""
    natural = np.asarray(style.size_ratio, dtype=np.float64)
    rule = style.stretch[part]
    meshes = style.part_meshes()
    bounds = (meshes[part][0].min(axis=0), meshes[part][0].max(axis=0)) if part in meshes else None
    corners = np.asarray(vertices, dtype=np.float64)[np.asarray(triangles)]
    canonical = np.empty_like(corners)
    unit = np.empty_like(corners)
    for index, frame in enumerate(frames):
        chosen = frame_of == index
        if not chosen.any():
            continue
        here = unplaced(corners[chosen].reshape(-1, 3), frame)
        target = target_size(natural, np.asarray(frame.size, dtype=np.float64), style.stretch_axes)
        came_from = unstretch_points(here, rule, natural, target, style.border, bounds)
        canonical[chosen] = here.reshape(-1, 3, 3)
        unit[chosen] = (came_from / natural + 0.5).reshape(-1, 3, 3)
    normal = np.cross(canonical[:, 1] - canonical[:, 0], canonical[:, 2] - canonical[:, 0])
    return _box_face_uvs(unit, normal).reshape(-1, 2)
