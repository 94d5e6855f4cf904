"""Building meshes as a picture (preview.png): the oblique camera fitted to the meshes, a
vectorised z-buffer, flat Lambert shading. See `bb_usd.render` for the conventions."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image

from bb_usd.errors import InputError
from bb_usd.render.common import MESH_BACKGROUND, OrthoCamera, check_size, face_corners, save_png
from bb_usd.vectors import vec3

# Building previews: a fixed light from above the -y front, a little toward +x (world, z up).
LIGHT_DIR = (0.30, -0.80, 0.90)
AMBIENT, DIFFUSE = 0.35, 0.65
MESH_SUPERSAMPLE = 2


@dataclass(frozen=True)
class PreviewMesh:
    """A triangle mesh to preview: vertices (n, 3) in metres, z up; faces (m, 3) vertex indices;
    one colour, floats 0..1. Winding does not matter unless `render_meshes(cull_backfaces=True)`,
    which expects trimesh's convention (counter-clockwise seen from outside)."""

    vertices: np.ndarray
    faces: np.ndarray
    rgb: tuple[float, float, float] = (0.8, 0.8, 0.8)
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        label = f"mesh {self.name!r}" if self.name else "mesh"
        try:
            vertices = np.asarray(self.vertices, dtype=np.float64)
            faces = np.asarray(self.faces)
        except (TypeError, ValueError) as exc:
            raise InputError(f"preview: {label}: not numeric arrays: {exc}") from None
        if faces.size == 0:
            faces = np.zeros((0, 3), dtype=np.int64)
        if vertices.size == 0:
            vertices = np.zeros((0, 3), dtype=np.float64)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise InputError(f"preview: {label}: vertices must have shape (n, 3), got {vertices.shape}")
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise InputError(f"preview: {label}: faces must have shape (m, 3), got {faces.shape}")
        if not np.issubdtype(faces.dtype, np.integer):
            raise InputError(f"preview: {label}: faces must be integer vertex indices")
        if not np.all(np.isfinite(vertices)):
            raise InputError(f"preview: {label}: vertices contain NaN or inf")
        if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
            raise InputError(f"preview: {label}: face index out of range 0..{len(vertices) - 1}")
        rgb = tuple(float(v) for v in self.rgb)
        if len(rgb) != 3 or not all(0.0 <= v <= 1.0 for v in rgb):
            raise InputError(f"preview: {label}: rgb must be three floats in 0..1, got {self.rgb!r}")
        object.__setattr__(self, "vertices", vertices)
        object.__setattr__(self, "faces", faces.astype(np.int64, copy=False))
        object.__setattr__(self, "rgb", rgb)

    @classmethod
    def from_trimesh(cls, mesh, rgb: Sequence[float] = (0.8, 0.8, 0.8), name: str = "") -> "PreviewMesh":
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), vec3(rgb), name)

    @classmethod
    def box(
        cls, lo: Sequence[float], hi: Sequence[float], rgb: Sequence[float] = (0.8, 0.8, 0.8), name: str = ""
    ) -> "PreviewMesh":
        """An axis-aligned box, outward-wound (handy for tests and placeholders)."""
        low, high = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        bits = np.array([[(k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)], dtype=bool)
        vertices = np.where(bits, high, low)
        faces = []
        for axis in range(3):
            for side in (0, 1):
                q = face_corners(axis, side)
                # face_corners winds counter-clockwise seen from +axis for a cyclic (a, b)
                # pair; flip for the low side and for axis y, whose (a, b) = (x, z) is anticyclic.
                flip = (side == 0) != (axis == 1)
                tri = [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
                faces += [t[::-1] for t in tri] if flip else tri
        return cls(vertices, np.array(faces, dtype=np.int64), vec3(rgb), name)


def _check_meshes(meshes: Sequence[PreviewMesh]) -> list[PreviewMesh]:
    if isinstance(meshes, PreviewMesh):
        meshes = [meshes]
    meshes = list(meshes)
    for i, mesh in enumerate(meshes):
        if not isinstance(mesh, PreviewMesh):
            raise InputError(f"preview: item {i} is a {type(mesh).__name__}, expected a PreviewMesh")
    used = [m for m in meshes if len(m.faces)]
    if not used:
        raise InputError("preview: no geometry to render (no meshes, or meshes without faces)")
    return used


def mesh_camera(meshes: Sequence[PreviewMesh], size: int = 512) -> OrthoCamera:
    """The oblique camera fitted to all vertices of the meshes, for a size x size image."""
    size = check_size(size)
    used = _check_meshes(meshes)
    points = np.concatenate([m.vertices[np.unique(m.faces)] for m in used])
    return OrthoCamera.oblique().fitted(points, size, size * 0.04)


def _zbuffer_ids(pix: np.ndarray, depth: np.ndarray, width: int, height: int, chunk: int = 1 << 20) -> np.ndarray:
    """Rasterise triangles into a buffer of the nearest triangle's index (-1 where none).

    pix (m, 3, 2) pixel coordinates, depth (m, 3) with larger = nearer. A pixel belongs to a
    triangle when its centre lies inside or on an edge; the edge coefficients of a shared edge
    are exact negations of each other, so neighbours leave no cracks. Triangles are cut into
    row spans, so only covered pixels are ever generated (slivers cost nothing extra). Per pixel
    the largest key (quantised depth, then the lower triangle index) wins: deterministic.
    """
    m = len(pix)
    ids = np.full(width * height, -1, dtype=np.int64)
    if m == 0:
        return ids.reshape(height, width)
    x, y = pix[..., 0], pix[..., 1]
    area2 = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    # Orient every triangle the same way in screen space (swap v1 and v2 where needed).
    flip = area2 < 0
    if flip.any():
        x, y, depth = x.copy(), y.copy(), depth.copy()
        for arr in (x, y, depth):
            arr[flip, 1], arr[flip, 2] = arr[flip, 2].copy(), arr[flip, 1].copy()
    area2 = np.abs(area2)
    good = area2 > 1e-12
    tri_index = np.flatnonzero(good)
    x, y, depth, area2 = x[good], y[good], depth[good], area2[good]
    if not len(tri_index):
        return ids.reshape(height, width)

    # Edge i runs v_i -> v_{i+1}: E_i(px, py) = A px + B py + C >= 0 inside (for area2 > 0 with
    # y down this is the orientation where the interior is on the non-negative side).
    nxt = [1, 2, 0]
    xa, ya, xb, yb = x, y, x[:, nxt], y[:, nxt]
    A = -(yb - ya)
    B = xb - xa
    C = -(xb * ya - xa * yb)
    # Depth plane over the screen: d = alpha px + beta py + gamma.
    ex1, ey1, ed1 = x[:, 1] - x[:, 0], y[:, 1] - y[:, 0], depth[:, 1] - depth[:, 0]
    ex2, ey2, ed2 = x[:, 2] - x[:, 0], y[:, 2] - y[:, 0], depth[:, 2] - depth[:, 0]
    nx, ny, nz = ey1 * ed2 - ed1 * ey2, ed1 * ex2 - ex1 * ed2, ex1 * ey2 - ey1 * ex2
    alpha, beta = -nx / nz, -ny / nz
    gamma = depth[:, 0] - alpha * x[:, 0] - beta * y[:, 0]

    # Rows whose centres the triangle spans.
    r0 = np.clip(np.ceil(y.min(axis=1) - 0.5), 0, height).astype(np.int64)
    r1 = np.clip(np.floor(y.max(axis=1) - 0.5) + 1, 0, height).astype(np.int64)
    rows = np.maximum(r1 - r0, 0)
    span_tri = np.repeat(np.arange(len(rows)), rows)
    span_row = np.arange(len(span_tri)) - np.repeat(np.cumsum(rows) - rows, rows) + r0[span_tri]
    yc = span_row + 0.5
    lo = np.full(len(span_tri), -np.inf)
    hi = np.full(len(span_tri), np.inf)
    for i in range(3):
        a_, s_ = A[span_tri, i], B[span_tri, i] * yc + C[span_tri, i]
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = -s_ / a_
        lo = np.where(a_ > 0, np.maximum(lo, bound), lo)
        hi = np.where(a_ < 0, np.minimum(hi, bound), hi)
        hi = np.where((a_ == 0) & (s_ < 0), -np.inf, hi)
    c0 = np.clip(np.ceil(np.maximum(lo, -1.0) - 0.5), 0, width)
    c1 = np.clip(np.floor(np.minimum(hi, width + 1.0) - 0.5) + 1, 0, width)
    cols = np.maximum(c1 - c0, 0).astype(np.int64)
    c0 = c0.astype(np.int64)
    keep = cols > 0
    span_tri, span_row, c0, cols = span_tri[keep], span_row[keep], c0[keep], cols[keep]

    d_lo, d_hi = float(depth.min()), float(depth.max())
    tri_bits = max(1, int(m).bit_length())
    depth_bits = 62 - tri_bits
    qscale = float((1 << depth_bits) - 1) / max(d_hi - d_lo, 1e-30)
    tri_code = ((1 << tri_bits) - 1) - tri_index  # lower index wins a tie
    keys = np.full(width * height, -1, dtype=np.int64)
    d_start = alpha[span_tri] * (c0 + 0.5) + beta[span_tri] * (span_row + 0.5) + gamma[span_tri]
    # Chunks of spans holding about `chunk` pixels each.
    bounds = np.searchsorted(np.cumsum(cols), np.arange(chunk, int(cols.sum()) + chunk, chunk))
    start = 0
    for end in np.unique(np.append(bounds + 1, len(cols))).tolist():
        end = min(end, len(cols))
        if end <= start:
            continue
        sl = slice(start, end)
        n = cols[sl]
        sp = np.repeat(np.arange(start, end), n)
        k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
        d = d_start[sp] + alpha[span_tri[sp]] * k
        q = np.clip(np.floor((d - d_lo) * qscale), 0, (1 << depth_bits) - 1).astype(np.int64)
        key = (q << tri_bits) | tri_code[span_tri[sp]]
        np.maximum.at(keys, span_row[sp] * width + c0[sp] + k, key)
        start = end
    hit = keys >= 0
    ids[hit] = ((1 << tri_bits) - 1) - (keys[hit] & ((1 << tri_bits) - 1))
    return ids.reshape(height, width)


def render_meshes(meshes: Sequence[PreviewMesh], size: int = 512, *, cull_backfaces: bool = False) -> Image.Image:
    """An opaque, Lambert-shaded oblique picture of the meshes on light grey.

    Visibility is exact per (supersampled) pixel: a vectorised z-buffer over all triangles of
    all meshes, so openings carved through walls show whatever lies behind them, and hidden
    geometry never bleeds through (painter's algorithm cannot promise either). Shading is flat
    per triangle and two-sided (normals turned toward the camera), so winding does not matter;
    `cull_backfaces=True` skips triangles wound away from the camera, which is faster for
    closed, outward-wound meshes. Raises InputError when there is no triangle to draw.
    """
    size = check_size(size)
    used = _check_meshes(meshes)
    ss = MESH_SUPERSAMPLE
    full = size * ss
    cam = mesh_camera(used, full)

    vertices = np.concatenate([m.vertices for m in used])
    offsets = np.cumsum([0] + [len(m.vertices) for m in used[:-1]])
    faces = np.concatenate([m.faces + o for m, o in zip(used, offsets)])
    colours = np.repeat(np.array([m.rgb for m in used]), [len(m.faces) for m in used], axis=0)

    tri = vertices[faces]  # (m, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1)
    facing = normal @ np.asarray(cam.toward)
    keep = length > 0
    if cull_backfaces:
        keep &= facing > 0
    tri, normal, length, colours, facing = (a[keep] for a in (tri, normal, length, colours, facing))

    normal = normal / np.maximum(length, 1e-300)[:, None]
    normal *= np.where(facing < 0, -1.0, 1.0)[:, None]  # two-sided
    light = np.asarray(LIGHT_DIR, dtype=np.float64)
    light /= np.linalg.norm(light)
    lambert = np.clip(normal @ light, 0.0, 1.0)
    rgb = np.clip(colours * (AMBIENT + DIFFUSE * lambert)[:, None], 0.0, 1.0)
    table = np.vstack(
        [np.rint(rgb * 255).astype(np.uint8), np.array([MESH_BACKGROUND], dtype=np.uint8)]
    )  # id -1 -> background

    flat = tri.reshape(-1, 3)
    pix = cam.project(flat).reshape(-1, 3, 2)
    depth = cam.depth(flat).reshape(-1, 3)
    ids = _zbuffer_ids(pix, depth, full, full)
    img = Image.fromarray(table[ids], "RGB")
    return img.reduce(ss) if ss > 1 else img


def save_preview_png(meshes: Sequence[PreviewMesh], path: str | Path, size: int = 512) -> Path:
    path = Path(path)
    save_png(render_meshes(meshes, size), path)
    return path
