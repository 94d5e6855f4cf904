"""Arched and round openings keep circular curves at every size: their curved parts are drawn
at the fitted size (pcg/profiles.py), not stretched from the asset's natural size."""

import math

import numpy as np
import pytest

from bb_usd.assets.library import load_library
from bb_usd.pcg.parts import stretched_parts
from bb_usd.pcg.profiles import SEGMENTS

LIBRARY = load_library()
SIZES = [None, (2.0, 0.12, 1.6), (0.7, 0.12, 2.6), (3.0, 0.12, 1.2)]  # natural, wide, tall, wide and low


def size_of(category: str, style: str, size):
    return LIBRARY.style(category, style).size_ratio if size is None else size


def curve_points(part, size, bar: float) -> np.ndarray:
    """The (x, z) vertices of a part's curve: off its straight sides and its bottom."""
    vertices = part.to_mesh().vert_properties[:, :3]
    half, bottom = size[0] / 2 - bar, vertices[:, 2].min()
    on_curve = (np.abs(vertices[:, 0]) < half - 1e-4) & (vertices[:, 2] > bottom + 1e-4)
    return np.unique(np.round(vertices[on_curve][:, [0, 2]], 6), axis=0)


def sagitta(radius: float) -> float:
    """How far a chord of the drawn polygon strays inside its circle: where the springing line
    meets the inner arc, the vertex lies on a chord, not on the circle."""
    return radius * (1 - math.cos(math.pi / SEGMENTS))


def circle_fit(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares circle: centre, radius and the largest distance of a point from it."""
    x, z = points[:, 0], points[:, 1]
    a = np.column_stack([x, z, np.ones_like(x)])
    d, e, f = np.linalg.lstsq(a, -(x**2 + z**2), rcond=None)[0]
    centre = np.array([-d / 2, -e / 2])
    radius = float(np.sqrt(centre @ centre - f))
    return centre, radius, float(np.max(np.abs(np.linalg.norm(points - centre, axis=1) - radius)))


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize(
    "category, style, piece, bar", [("window", "arched", "glass", 0.06), ("door", "arched", "leaf", 0.07)]
)
def test_an_arch_stays_a_circular_arc_within_its_frame(category, style, piece, bar, size):
    size = size_of(category, style, size)
    solid = stretched_parts(LIBRARY.style(category, style), size)[piece]
    points = curve_points(solid, size, bar)
    assert len(points) >= 5
    centre, radius, off = circle_fit(points)
    # Stretched, the natural semicircle is an ellipse 2-4 cm off any circle at these sizes.
    assert off < sagitta(radius) + 1e-5, f"{category}/{style} at {size}: {off:.4f} m off a circle"
    assert abs(centre[0]) < 1e-6  # centred in the face
    top = solid.to_mesh().vert_properties[:, 2].max()
    assert top <= size[2] / 2 - bar + 1e-6  # the crown stays inside the frame


@pytest.mark.parametrize("size", SIZES)
def test_a_round_window_stays_a_circle_as_big_as_its_frame_allows(size):
    size = size_of("window", "round", size)
    parts = stretched_parts(LIBRARY.style("window", "round"), size)
    vertices = parts["glass"].to_mesh().vert_properties[:, :3]
    centre, radius, off = circle_fit(np.unique(np.round(vertices[:, [0, 2]], 6), axis=0))
    assert off < 1e-4
    inner = min(size[0] - 2 * 0.06, size[2] - 2 * 0.06)  # the natural round window's bar and sill
    assert radius == pytest.approx(inner / 2 - 0.06, rel=0.02)  # a 24-gon's vertices lie on the circle
    for name, solid in parts.items():  # every part still fills the box, no more
        lo, hi = np.asarray(solid.bounding_box()[:3]), np.asarray(solid.bounding_box()[3:])
        assert np.all(lo >= -np.asarray(size) / 2 - 1e-6) and np.all(hi <= np.asarray(size) / 2 + 1e-6), name
