"""Zero-area triangles out of a closed triangle mesh, keeping it closed.

Manifold's booleans leave a few slivers where coplanar faces meet (a railing's three runs
unioned at its corners, a wall carved flush with a neighbour): triangles whose corners are
collinear. They draw as nothing, but give zero-length normals and fail DCC validators, and
deleting them would open the mesh. Each is removed by one of two local moves that keep every
edge shared by exactly two triangles:

- a *cap* (one corner on the opposite edge): flip that edge, splitting the neighbour across it
  at the corner; both new triangles lie in the neighbour's plane.
- a *needle* (two corners at one point): collapse the short edge, which drops the needle and
  its neighbour across that edge.

`drop_degenerate` also says which input triangle each output triangle came from, so face
subsets (a wall's reveals) follow the faces whose plane they take.
"""

from __future__ import annotations

import numpy as np

# Twice a triangle's area below this (m^2) is degenerate: float32 booleans on metre-scale
# geometry leave slivers near 1e-12, while the smallest real faces (a 1 mm bevel) are > 1e-7.
DEGENERATE_AREA_M2 = 1e-10
COINCIDENT_M = 1e-6
MAX_PASSES = 8


def _doubled_areas(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    v = vertices[triangles]
    return np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)


def _ring(triangles: np.ndarray, vertex: int) -> set[int]:
    return set(triangles[(triangles == vertex).any(axis=1)].ravel().tolist()) - {vertex}


def _pass(vertices: np.ndarray, triangles: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """One sweep of local moves over the degenerate triangles; whether any move was made."""
    bad = np.flatnonzero(_doubled_areas(vertices, triangles) < DEGENERATE_AREA_M2)
    if not len(bad):
        return triangles, origin, False
    triangles, origin = triangles.copy(), origin.copy()
    edges = {(int(t[i]), int(t[(i + 1) % 3])): f for f, t in enumerate(triangles) for i in range(3)}
    touched: set[int] = set()
    dropped: set[int] = set()
    for f in bad.tolist():
        if f in touched:
            continue  # a move this sweep already changed it: look again next sweep
        corners = [int(i) for i in triangles[f]]
        lengths = [float(np.linalg.norm(vertices[corners[(i + 1) % 3]] - vertices[corners[i]])) for i in range(3)]
        if min(lengths) < COINCIDENT_M:
            i = int(np.argmin(lengths))
            keep, gone = corners[i], corners[(i + 1) % 3]
            neighbour = edges.get((gone, keep))
            # Collapsing is safe only where the two ends share just the two opposite corners.
            if neighbour is None or neighbour in touched or len(_ring(triangles, keep) & _ring(triangles, gone)) != 2:
                continue
            triangles[triangles == gone] = keep
            dropped.update((f, neighbour))
            touched.update(np.flatnonzero((triangles == keep).any(axis=1)).tolist())
            continue
        i = int(np.argmax(lengths))  # the edge the third corner lies on
        a, b, c = corners[i], corners[(i + 1) % 3], corners[(i + 2) % 3]
        neighbour = edges.get((b, a))
        if neighbour is None or neighbour in touched:
            continue
        d = next(int(v) for v in triangles[neighbour] if v not in (a, b))
        if (c, d) in edges or (d, c) in edges:
            continue  # the flipped edge exists already: flipping would make it non-manifold
        triangles[f], triangles[neighbour] = (a, d, c), (d, b, c)
        origin[f] = origin[neighbour]  # the cap's slot now holds half the neighbour
        touched.update((f, neighbour))
    kept = np.array([f not in dropped for f in range(len(triangles))], dtype=bool)
    return triangles[kept], origin[kept], bool(touched)


def drop_degenerate(vertices: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, triangles without zero-area ones, the input triangle each came from); the
    points a collapse leaves unused are dropped."""
    origin = np.arange(len(triangles))
    if not len(triangles) or _doubled_areas(vertices, triangles).min() >= DEGENERATE_AREA_M2:
        return vertices, triangles, origin
    for _ in range(MAX_PASSES):
        triangles, origin, moved = _pass(vertices, triangles, origin)
        if not moved:
            break
    used, compact = np.unique(triangles, return_inverse=True)
    return vertices[used], compact.reshape(-1, 3).astype(triangles.dtype), origin
