"""Texture coordinates in metres: each triangle projected onto its own plane, so one UV unit is
one metre on every face (the scale tiling textures assume) and coplanar triangles share one
projection, continuous across the planar face they make.

The projection's axes: on a face that stands or slopes, u runs level along the face and v up
it (a wall's u along the wall, v its height; a roof's v up the pitch), so (u, v, normal) is
right-handed and a texture reads unmirrored from outside; on a level face (within about 0.06
degrees) u is x and v is y, turned with the face's side. Coordinates are the component's own
frame (its payload's), as its vertices are."""

from __future__ import annotations

import numpy as np

LEVEL = 1e-3  # a normal's horizontal part below this: the face is level


def metric_uvs(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(len(triangles) * 3, 2) face-varying UVs, in the order of the triangles' corners."""
    corners = np.asarray(vertices, dtype=np.float64)[np.asarray(triangles).reshape(-1, 3)]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    # A degenerate triangle has no plane: it takes a level face's axes (its UV area is 0 too).
    normal = np.where(length > 0, normal / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])
    along = np.stack([-normal[:, 1], normal[:, 0], np.zeros(len(normal))], axis=1)
    reach = np.linalg.norm(along, axis=1, keepdims=True)
    level = reach[:, 0] < LEVEL
    along = np.where(level[:, None], [1.0, 0.0, 0.0], along / np.where(level[:, None], 1.0, reach))
    up = np.cross(normal, along)
    uv = np.stack([np.einsum("tcj,tj->tc", corners, along), np.einsum("tcj,tj->tc", corners, up)], axis=-1)
    return uv.reshape(-1, 2)
