"""Box layouts as pictures: the paper's top view for the image metrics, and the oblique
preview (layout.png). See `bb_usd.render` for the conventions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from bb_usd.errors import InputError
from bb_usd.layout import BoxLayout
from bb_usd.render.common import (
    ALPHA,
    BACKGROUND,
    CATEGORY_INDEX,
    PALETTE,
    OrthoCamera,
    View,
    check_size,
    face_corners,
    margin_px,
    save_png,
)

_UNIT_CUBE = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=np.float64)


def layout_camera(size: int = 256) -> OrthoCamera:
    """The oblique layout view: fixed, fitted to the whole unit cube, so all layouts compare."""
    size = check_size(size)
    return OrthoCamera.oblique().fitted(_UNIT_CUBE, size, margin_px(size))


def top_view_pixel(x: float, y: float, size: int = 256) -> tuple[float, float]:
    """Where unit-cube point (x, y) lands in a top-view image: (column, row), continuous."""
    m = margin_px(size)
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
    cat = np.array([CATEGORY_INDEX[b.category] for b in boxes], dtype=np.int64)
    lo, hi = centre - half, centre + half
    # np.lexsort: the last key is the primary one. Top z first (lower tops are drawn first, so
    # what is highest lies on top as seen from above), then everything else, so only truly
    # identical boxes tie, and those are interchangeable.
    order = np.lexsort((hi[:, 1], hi[:, 0], lo[:, 1], lo[:, 0], cat, lo[:, 2], hi[:, 2]))
    return lo[order], hi[order], cat[order]


def _render_top(lo: np.ndarray, hi: np.ndarray, cat: np.ndarray, size: int) -> Image.Image:
    m = margin_px(size)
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
    paint = PALETTE * np.float32(ALPHA)
    for a, b, c, d, k in zip(r0.tolist(), r1.tolist(), c0.tolist(), c1.tolist(), cat.tolist()):
        if b > a and d > c:
            region = img[a:b, c:d]
            region *= keep
            region += paint[k]
    return Image.fromarray(np.rint(img).astype(np.uint8), "RGB")


# Box faces as corner indices into the 8 corners (bit 0 = x, bit 1 = y, bit 2 = z), in
# outline order, keyed by (axis, side).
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
        faces.append((axis, face_corners(axis, side)))
    quads = np.stack([pix[:, list(idx), :] for _, idx in faces], axis=1)  # (n, 3, 4, 2)
    centres = np.stack([corners[:, list(idx), :].mean(axis=1) for _, idx in faces], axis=1)
    depth = cam.depth(centres.reshape(-1, 3))  # (n * 3,)
    # Painter's: farthest face first; ties fall back on the deterministic box order, then axis.
    flat = np.arange(n * 3)
    order = np.lexsort((flat % 3, flat // 3, depth))

    draw = ImageDraw.Draw(img, "RGBA")
    alpha = int(round(ALPHA * 255))
    base = PALETTE[cat]  # (n, 3)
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
    size = check_size(size)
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
    save_png(render_layout(layout, view, size), path)
    return path
