"""Headless, deterministic pictures of box layouts and building meshes (numpy + Pillow only).

Three pictures:

* `render_layout(layout, "top")`: the paper's evaluation view (ARCHITECTURE §8, image FD/KID). An
  orthographic camera looks from direction (0, 0, 1) toward the unit cube's centre
  (0.5, 0.5, 0.5). Every box is its x/y rectangle, filled with its category colour at alpha 0.3
  over a white background. The unit square fills the image less a fixed margin
  (`MARGIN_FRACTION` per side); x points right and y up.
* `render_layout(layout, "oblique")`: a fixed axonometric preview of the same unit cube
  (layout.png). The visible faces of each box are drawn back to front (painter's algorithm),
  category colour with fixed per-face shading, alpha 0.3 fill and thin darker edges.
* `render_meshes(meshes)`: the building preview (preview.png). The same oblique camera, fitted
  to the bounds of all meshes; opaque triangles, flat Lambert shading under a fixed light,
  2x supersampled. Visibility is a vectorised numpy z-buffer rather than painter's algorithm:
  painter's lets geometry hidden behind a wall (floor slabs, inner faces) bleed through large
  wall triangles, while the z-buffer is exact per pixel, so windows carved through walls show
  exactly what lies behind them.

Determinism: the same input always gives the same bytes. Boxes are ordered by a full key
(top z first, then bottom z, category and the rest of the geometry), so the input order of the
boxes never changes the picture; identical boxes are interchangeable.

Rasterisation rule of the top view: a pixel belongs to a rectangle when its centre lies inside
(half-open on the far side). A box thinner than a pixel still covers the one pixel under its
centre, so thin pipes and railings never vanish from an evaluation image.

Empty input: a layout with zero boxes renders as a blank white image (a generated sample may
decode to no boxes, and an evaluation must still score it). `render_meshes` raises
`InputError` when there is no triangle at all: there are no bounds to fit a camera to, and an
empty building preview means the geometry step produced nothing.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Sequence

import numpy as np
from PIL import Image, ImageDraw

from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, Box, BoxLayout

__all__ = [
    "ALPHA",
    "BACKGROUND",
    "CATEGORY_COLORS",
    "MARGIN_FRACTION",
    "OrthoCamera",
    "PreviewMesh",
    "bench_render",
    "layout_camera",
    "mesh_camera",
    "random_layout",
    "render_layout",
    "render_meshes",
    "save_layout_png",
    "save_preview_png",
    "top_view_pixel",
]

View = Literal["top", "oblique"]

ALPHA = 0.3  # the paper's fill opacity
BACKGROUND = (255, 255, 255)  # layouts: white
MESH_BACKGROUND = (240, 240, 240)  # building previews: light grey
MARGIN_FRACTION = 1 / 32  # per side: 8 px at 256 px
MIN_SIZE, MAX_SIZE = 16, 8192

# One fixed, distinct, saturated colour per category (0..255), in CATEGORIES order. Saturated so
# that they still read at alpha 0.3; the closest pair (floor, roof) is 67 apart in RGB.
CATEGORY_COLORS: dict[str, tuple[int, int, int]] = {
    "accessory": (188, 189, 34),  # olive
    "awning": (120, 0, 120),  # plum
    "balcony": (44, 160, 44),  # green
    "chimney": (128, 0, 0),  # maroon
    "door": (255, 127, 14),  # orange
    "floor": (166, 86, 40),  # sienna
    "pillar": (148, 103, 189),  # lavender
    "pipe": (23, 190, 207),  # cyan
    "railing": (227, 119, 194),  # pink
    "roof": (214, 39, 40),  # red
    "stair": (255, 215, 0),  # gold
    "wall": (80, 80, 80),  # dark grey
    "window": (31, 119, 180),  # blue
}
assert tuple(CATEGORY_COLORS) == CATEGORIES
_PALETTE = np.array([CATEGORY_COLORS[c] for c in CATEGORIES], dtype=np.float32)
_CATEGORY_INDEX = {c: i for i, c in enumerate(CATEGORIES)}

# The oblique camera: it looks from azimuth -45 deg (from +x toward -y, i.e. it sees the -y
# "front", the +x side and the tops) and 30 deg above the horizon, orthographic.
AZIMUTH_DEG = -45.0
ELEVATION_DEG = 30.0
# Building previews: a fixed light from above the -y front, a little toward +x (world, z up).
LIGHT_DIR = (0.30, -0.80, 0.90)
AMBIENT, DIFFUSE = 0.35, 0.65
MESH_SUPERSAMPLE = 2


def _check_size(size: object) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise InputError(f"render: size must be an integer number of pixels, got {size!r}")
    if not MIN_SIZE <= int(size) <= MAX_SIZE:
        raise InputError(f"render: size must be in {MIN_SIZE}..{MAX_SIZE} pixels, got {size}")
    return int(size)


def _margin_px(size: int) -> int:
    return int(round(size * MARGIN_FRACTION))


# --- Cameras ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class OrthoCamera:
    """An orthographic camera: world point p -> pixel (x right, y down) and depth.

    `toward` is the unit direction from the scene toward the camera; a larger depth is nearer.
    Pixel = offset + scale * (p . right, -(p . up)).
    """

    toward: tuple[float, float, float]
    right: tuple[float, float, float]
    up: tuple[float, float, float]
    scale: float
    offset: tuple[float, float]

    @classmethod
    def oblique(cls, azimuth_deg: float = AZIMUTH_DEG, elevation_deg: float = ELEVATION_DEG) -> "OrthoCamera":
        """The fixed axonometric view, not yet fitted (scale 1, offset 0)."""
        az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
        toward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        right = np.cross(-toward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, -toward)
        return cls(tuple(toward.tolist()), tuple(right.tolist()), tuple(up.tolist()), 1.0, (0.0, 0.0))

    def screen(self, points: np.ndarray) -> np.ndarray:
        """Unscaled screen coordinates (u right, v up) of (n, 3) points."""
        points = np.asarray(points, dtype=np.float64)
        return np.stack([points @ np.asarray(self.right), points @ np.asarray(self.up)], axis=-1)

    def depth(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=np.float64) @ np.asarray(self.toward)

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (n, 2): x right, y down, in the image this camera was fitted to."""
        uv = self.screen(points)
        return np.stack([self.offset[0] + self.scale * uv[..., 0], self.offset[1] - self.scale * uv[..., 1]], axis=-1)

    def fitted(self, points: np.ndarray, size: int, margin_px: float) -> "OrthoCamera":
        """This view, scaled and centred so that `points` fill a size x size image less margin."""
        uv = self.screen(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        extent = float(np.max(hi - lo))
        scale = (size - 2 * margin_px) / extent if extent > 0 else 1.0
        mid = (lo + hi) / 2
        offset = (size / 2 - scale * float(mid[0]), size / 2 + scale * float(mid[1]))
        return OrthoCamera(self.toward, self.right, self.up, float(scale), offset)


_UNIT_CUBE = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=np.float64)


def layout_camera(size: int = 256) -> OrthoCamera:
    """The oblique layout view: fixed, fitted to the whole unit cube, so all layouts compare."""
    size = _check_size(size)
    return OrthoCamera.oblique().fitted(_UNIT_CUBE, size, _margin_px(size))


def top_view_pixel(x: float, y: float, size: int = 256) -> tuple[float, float]:
    """Where unit-cube point (x, y) lands in a top-view image: (column, row), continuous."""
    m = _margin_px(size)
    s = size - 2 * m
    return m + x * s, m + (1.0 - y) * s


# --- Layouts ----------------------------------------------------------------------------------


def _layout_arrays(layout: BoxLayout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lo (n,3), hi (n,3), category index (n,)), sorted by the deterministic draw order."""
    boxes = layout.boxes
    if not boxes:
        empty = np.zeros((0, 3))
        return empty, empty, np.zeros(0, dtype=np.int64)
    centre = np.array([b.center for b in boxes], dtype=np.float64)
    half = np.array([b.size for b in boxes], dtype=np.float64) / 2
    cat = np.array([_CATEGORY_INDEX[b.category] for b in boxes], dtype=np.int64)
    lo, hi = centre - half, centre + half
    # np.lexsort: the last key is the primary one. Top z first (lower tops are drawn first, so
    # what is highest lies on top as seen from above), then everything else, so only truly
    # identical boxes tie, and those are interchangeable.
    order = np.lexsort((hi[:, 1], hi[:, 0], lo[:, 1], lo[:, 0], cat, lo[:, 2], hi[:, 2]))
    return lo[order], hi[order], cat[order]


def _render_top(lo: np.ndarray, hi: np.ndarray, cat: np.ndarray, size: int) -> Image.Image:
    m = _margin_px(size)
    s = size - 2 * m
    # Pixel columns whose centres lie in [x0, x1): ceil(p - 0.5). Rows run downwards (y up).
    c0 = np.ceil(m + lo[:, 0] * s - 0.5)
    c1 = np.ceil(m + hi[:, 0] * s - 0.5)
    r0 = np.ceil(m + (1.0 - hi[:, 1]) * s - 0.5)
    r1 = np.ceil(m + (1.0 - lo[:, 1]) * s - 0.5)
    # Sub-pixel boxes keep the one pixel under their centre.
    cx = np.floor(m + (lo[:, 0] + hi[:, 0]) / 2 * s)
    cy = np.floor(m + (1.0 - (lo[:, 1] + hi[:, 1]) / 2) * s)
    thin_x, thin_y = c1 <= c0, r1 <= r0
    c0, c1 = np.where(thin_x, cx, c0), np.where(thin_x, cx + 1, c1)
    r0, r1 = np.where(thin_y, cy, r0), np.where(thin_y, cy + 1, r1)
    c0, c1, r0, r1 = (np.clip(a, 0, size).astype(np.int64) for a in (c0, c1, r0, r1))

    img = np.full((size, size, 3), 255.0, dtype=np.float32)
    keep = np.float32(1.0 - ALPHA)
    paint = _PALETTE * np.float32(ALPHA)
    for a, b, c, d, k in zip(r0.tolist(), r1.tolist(), c0.tolist(), c1.tolist(), cat.tolist()):
        if b > a and d > c:
            region = img[a:b, c:d]
            region *= keep
            region += paint[k]
    return Image.fromarray(np.rint(img).astype(np.uint8), "RGB")


# Box faces as corner indices into the 8 corners (bit 0 = x, bit 1 = y, bit 2 = z), in
# outline order, keyed by (axis, side).
def _face_corners(axis: int, side: int) -> tuple[int, int, int, int]:
    a, b = [i for i in range(3) if i != axis]
    base = side << axis
    quad = [(0, 0), (1, 0), (1, 1), (0, 1)]
    return tuple(base | (i << a) | (j << b) for i, j in quad)  # type: ignore[return-value]


_FACE_SHADE = {2: 1.0, 1: 0.82, 0: 0.64}  # top, front (y), side (x): fixed, reads as 3D


def _render_oblique(lo: np.ndarray, hi: np.ndarray, cat: np.ndarray, size: int) -> Image.Image:
    img = Image.new("RGB", (size, size), BACKGROUND)
    n = len(cat)
    if n == 0:
        return img
    cam = layout_camera(size)
    toward = np.asarray(cam.toward)
    bits = np.array([[(k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)], dtype=bool)
    corners = np.where(bits[None, :, :], hi[:, None, :], lo[:, None, :])  # (n, 8, 3)
    pix = cam.project(corners.reshape(-1, 3)).reshape(n, 8, 2)

    faces = []  # (axis, corner indices) of the three faces that look toward the camera
    for axis in range(3):
        side = 1 if toward[axis] > 0 else 0
        faces.append((axis, _face_corners(axis, side)))
    quads = np.stack([pix[:, list(idx), :] for _, idx in faces], axis=1)  # (n, 3, 4, 2)
    centres = np.stack([corners[:, list(idx), :].mean(axis=1) for _, idx in faces], axis=1)
    depth = cam.depth(centres.reshape(-1, 3))  # (n * 3,)
    # Painter's: farthest face first; ties fall back on the deterministic box order, then axis.
    flat = np.arange(n * 3)
    order = np.lexsort((flat % 3, flat // 3, depth))

    draw = ImageDraw.Draw(img, "RGBA")
    alpha = int(round(ALPHA * 255))
    base = _PALETTE[cat]  # (n, 3)
    quads_flat = quads.reshape(n * 3, 4, 2)
    for f in order.tolist():
        box, k = divmod(f, 3)
        shade = _FACE_SHADE[faces[k][0]]
        rgb = base[box] * shade
        fill = tuple(int(v) for v in np.rint(rgb)) + (alpha,)
        edge = tuple(int(v) for v in np.rint(rgb * 0.55)) + (210,)
        pts = [tuple(p) for p in quads_flat[f].tolist()]
        draw.polygon(pts, fill=fill, outline=edge)
    return img


def render_layout(layout: BoxLayout, view: View = "top", size: int = 256) -> Image.Image:
    """Render a unit-cube box layout as an RGB image on white (see the module docstring).

    "top" is the evaluation view of ARCHITECTURE §8; "oblique" the preview. A layout with no boxes
    gives a blank white image.
    """
    size = _check_size(size)
    if view not in ("top", "oblique"):
        raise InputError(f"render: view must be 'top' or 'oblique', got {view!r}")
    boxes = getattr(layout, "boxes", None)
    if boxes is None:
        raise InputError(f"render: expected a BoxLayout, got {type(layout).__name__}")
    lo, hi, cat = _layout_arrays(layout)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise InputError("render: layout boxes contain NaN or inf")
    if view == "top":
        return _render_top(lo, hi, cat, size)
    return _render_oblique(lo, hi, cat, size)


def save_layout_png(layout: BoxLayout, path: str | Path, view: View = "top", size: int = 256) -> Path:
    """Render and write a PNG (deterministic bytes: no timestamps or metadata)."""
    path = Path(path)
    _save_png(render_layout(layout, view, size), path)
    return path


def _save_png(img: Image.Image, path: Path) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        img.save(path, format="PNG", optimize=False, compress_level=6)
    except OSError as exc:
        raise InputError(f"{path}: cannot write PNG: {exc}") from None


# --- Meshes -----------------------------------------------------------------------------------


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
        return cls(np.asarray(mesh.vertices), np.asarray(mesh.faces), tuple(rgb), name)

    @classmethod
    def box(
        cls, lo: Sequence[float], hi: Sequence[float], rgb: Sequence[float] = (0.8, 0.8, 0.8), name: str = ""
    ) -> "PreviewMesh":
        """An axis-aligned box, outward-wound (handy for tests and placeholders)."""
        lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        bits = np.array([[(k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)], dtype=bool)
        vertices = np.where(bits, hi, lo)
        faces = []
        for axis in range(3):
            for side in (0, 1):
                q = _face_corners(axis, side)
                # _face_corners winds counter-clockwise seen from +axis for a cyclic (a, b)
                # pair; flip for the low side and for axis y, whose (a, b) = (x, z) is anticyclic.
                flip = (side == 0) != (axis == 1)
                tri = [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
                faces += [t[::-1] for t in tri] if flip else tri
        return cls(vertices, np.array(faces, dtype=np.int64), tuple(rgb), name)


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
    size = _check_size(size)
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
    size = _check_size(size)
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
    _save_png(render_meshes(meshes, size), path)
    return path


# --- Benchmark --------------------------------------------------------------------------------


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
