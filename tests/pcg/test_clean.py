"""Slivers out of closed meshes (bb_usd.pcg.clean): no zero-area triangle is left, and the mesh
stays closed, with the same area and volume."""

from collections import Counter

import numpy as np
import pytest

from bb_usd.assets.library import load_library
from bb_usd.pcg.build import component_parts
from bb_usd.pcg.clean import DEGENERATE_AREA_M2, drop_degenerate
from bb_usd.pcg.parts import box, to_manifold
from bb_usd.pcg.placement import ComponentInputs

LIBRARY = load_library()


def cube() -> tuple[np.ndarray, np.ndarray]:
    mesh = box((0, 0, 0), (1, 1, 1)).to_mesh()
    return np.asarray(mesh.vert_properties[:, :3], np.float64), np.asarray(mesh.tri_verts, np.int64).reshape(-1, 3)


def with_sliver(at: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed cube with one triangle (a, b, c) split at a point m on its edge ab, `at` of the
    way from a, and the sliver (a, b, m) closing the edge: what a boolean leaves. at=0 puts m on
    a, which makes both the sliver and (a, m, c) needles."""
    vertices, triangles = cube()
    a, b, c = (int(v) for v in triangles[0])
    m = len(vertices)
    vertices = np.vstack([vertices, vertices[a] + at * (vertices[b] - vertices[a])])
    triangles = np.vstack([triangles[1:], [(a, m, c), (m, b, c), (a, b, m)]])
    return vertices, triangles


def doubled_areas(vertices, triangles) -> np.ndarray:
    v = vertices[triangles]
    return np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)


def signed_volume(vertices, triangles) -> float:
    v = vertices[triangles]
    return float(np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6)


def assert_closed(triangles) -> None:
    edges = Counter((int(t[i]), int(t[(i + 1) % 3])) for t in triangles for i in range(3))
    assert all(n == 1 and edges[(b, a)] == 1 for (a, b), n in edges.items())


@pytest.mark.parametrize("at", [0.5, 0.2, 0.0])
def test_a_sliver_goes_and_the_mesh_stays_closed_with_its_area_and_volume(at):
    vertices, triangles = with_sliver(at)
    assert_closed(triangles)
    assert (doubled_areas(vertices, triangles) < DEGENERATE_AREA_M2).sum() == (2 if at == 0 else 1)
    cleaned, kept, origin = drop_degenerate(vertices, triangles)
    assert doubled_areas(cleaned, kept).min() >= DEGENERATE_AREA_M2
    assert_closed(kept)
    assert doubled_areas(cleaned, kept).sum() == pytest.approx(doubled_areas(vertices, triangles).sum())
    assert signed_volume(cleaned, kept) == pytest.approx(1.0)
    assert len(origin) == len(kept) and origin.max() < len(triangles)
    assert to_manifold(cleaned, kept, "cleaned").volume() == pytest.approx(1.0, rel=1e-6)


def test_each_face_says_which_input_face_it_lies_in():
    vertices, triangles = with_sliver(0.5)
    cleaned, kept, origin = drop_degenerate(vertices, triangles)
    normals = lambda v, t: np.cross(v[t][:, 1] - v[t][:, 0], v[t][:, 2] - v[t][:, 0])  # noqa: E731
    before, after = normals(vertices, triangles), normals(cleaned, kept)
    for face, source in enumerate(origin):
        unit = after[face] / np.linalg.norm(after[face])
        assert np.allclose(unit, before[source] / np.linalg.norm(before[source]))


def test_a_clean_mesh_comes_back_as_it_was():
    vertices, triangles = cube()
    cleaned, kept, origin = drop_degenerate(vertices, triangles)
    assert cleaned is vertices and kept is triangles and np.array_equal(origin, np.arange(len(triangles)))


@pytest.mark.parametrize(
    "inputs",
    [  # the handrails NVIDIA's validator found zero-area faces in (Victorian house balconies)
        ComponentInputs("railing", 2, (3.601, 1.32, 1.045), (0.0, 0.0, 0.0)),
        ComponentInputs("railing", 3, (1.58, 1.734, 1.0), (0.0, 0.0, 0.0)),
    ],
)
def test_a_railings_unioned_runs_leave_no_zero_area_face(inputs):
    for part in component_parts(inputs, "bars", LIBRARY):
        assert doubled_areas(part.vertices, part.triangles).min() >= DEGENERATE_AREA_M2, part.name
        assert_closed(part.triangles)
