"""What both renderers share: the fixed colours and sizes, the orthographic camera and the
oblique view it takes, and deterministic PNG writing."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from PIL import Image

from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES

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
PALETTE = np.array([CATEGORY_COLORS[c] for c in CATEGORIES], dtype=np.float32)
CATEGORY_INDEX = {c: i for i, c in enumerate(CATEGORIES)}

# The oblique camera: it looks from azimuth -45 deg (from +x toward -y, i.e. it sees the -y
# "front", the +x side and the tops) and 30 deg above the horizon, orthographic.
AZIMUTH_DEG = -45.0
ELEVATION_DEG = 30.0


def check_size(size: object) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise InputError(f"render: size must be an integer number of pixels, got {size!r}")
    if not MIN_SIZE <= int(size) <= MAX_SIZE:
        raise InputError(f"render: size must be in {MIN_SIZE}..{MAX_SIZE} pixels, got {size}")
    return int(size)


def margin_px(size: int) -> int:
    return int(round(size * MARGIN_FRACTION))


def face_corners(axis: int, side: int) -> tuple[int, int, int, int]:
    """The unit-cube corner indices of a box face: the face normal to `axis` on its low (0) or high
    (1) side, counter-clockwise seen from +axis for a cyclic pair of the other two axes."""
    a, b = [i for i in range(3) if i != axis]
    base = side << axis
    quad = [(0, 0), (1, 0), (1, 1), (0, 1)]
    return tuple(base | (i << a) | (j << b) for i, j in quad)  # type: ignore[return-value]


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


def save_png(img: Image.Image, path: Path) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        img.save(path, format="PNG", optimize=False, compress_level=6)
    except OSError as exc:
        raise InputError(f"{path}: cannot write PNG: {exc}") from None
