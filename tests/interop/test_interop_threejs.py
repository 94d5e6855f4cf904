"""Our .usdz in a second, independent reader: three.js's USDLoader under Node (see
interop_threejs.py), checked mesh by mesh against the flattened stage as pxr composes it."""

import numpy as np
import pytest
from interop_threejs import threejs_load
from pxr import Usd, UsdGeom, UsdShade

from bb_usd.usd.purposes import is_drawn

pytestmark = [pytest.mark.interop, pytest.mark.slow]

MM = 1e-3


@pytest.fixture(scope="module")
def building(bb_usd, generated_house, tmp_path_factory):
    """(building folder, its .usdz, exported by the installed CLI)."""
    usdz = tmp_path_factory.mktemp("threejs") / "house.usdz"
    run = bb_usd("export", generated_house, "--format", "usdz", "--out", usdz)
    assert run.returncode == 0, run.stderr
    return generated_house, usdz


@pytest.fixture(scope="module")
def three(building) -> dict:
    return threejs_load(building[1])


@pytest.fixture(scope="module")
def stage(building) -> Usd.Stage:
    """The composed stage (payloads loaded), flattened: what the .usdz should hold."""
    return Usd.Stage.Open(Usd.Stage.Open(str(building[0] / "building.usda")).Flatten())


@pytest.fixture(scope="module")
def meshes(stage) -> dict[str, UsdGeom.Mesh]:
    """Prim path -> Mesh, for the drawn meshes with geometry (an empty one has nothing to draw;
    the proxy boxes the .usdz leaves out)."""
    found = (UsdGeom.Mesh(p) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh) and is_drawn(p))
    return {str(m.GetPath()): m for m in found if len(m.GetPointsAttr().Get() or [])}


@pytest.fixture(scope="module")
def three_meshes(three) -> dict[str, dict]:
    return {m["path"]: m for m in three["meshes"] if m["vertices"]}


def world_box_y_up(mesh: UsdGeom.Mesh) -> np.ndarray:
    """The mesh's world-space box from its points (not its authored extent), turned Z-up to
    three's Y-up: (x, y, z) -> (x, z, -y), as the loader turns the stage's root."""
    to_world = np.array(mesh.ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
    points = np.array(mesh.GetPointsAttr().Get(), dtype=float)
    world = np.c_[points, np.ones(len(points))] @ to_world
    y_up = np.c_[world[:, 0], world[:, 2], -world[:, 1]]
    return np.array([y_up.min(axis=0), y_up.max(axis=0)])


def surface(mesh: UsdGeom.Mesh) -> dict:
    material = UsdShade.MaterialBindingAPI(mesh.GetPrim()).ComputeBoundMaterial()[0]
    shader = material.ComputeSurfaceSource()[0]
    return {name: shader.GetInput(name).Get() for name in ("diffuseColor", "opacity", "roughness", "metallic")}


def test_three_builds_one_mesh_per_usd_mesh_at_its_prim_path(three, meshes, three_meshes):
    assert len(meshes) > 20
    assert three["mesh_count"] == len(three_meshes) == len(meshes)
    assert sorted(three_meshes) == sorted(meshes)
    assert three["warnings"] == []


def test_world_boxes_match_pxr_within_a_millimetre(three, meshes, three_meshes):
    for path, mesh in meshes.items():
        np.testing.assert_allclose(three_meshes[path]["bbox"], world_box_y_up(mesh), atol=MM, err_msg=path)
    boxes = np.array([world_box_y_up(m) for m in meshes.values()])
    np.testing.assert_allclose(three["bbox"], [boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)], atol=MM)


def test_every_polygon_is_triangulated(meshes, three_meshes):
    for path, mesh in meshes.items():
        expected = sum(n - 2 for n in mesh.GetFaceVertexCountsAttr().Get())
        assert three_meshes[path]["triangles"] == expected, path


def test_materials_carry_the_preview_surface_values(meshes, three_meshes):
    for path, mesh in meshes.items():
        inputs = surface(mesh)
        # A subset without a binding of its own takes the mesh's material, so every slot is checked.
        for material in three_meshes[path]["materials"]:
            np.testing.assert_allclose(material["color"], inputs["diffuseColor"], atol=1e-6, err_msg=path)
            assert material["opacity"] == pytest.approx(inputs["opacity"]), path
            assert material["transparent"] == (inputs["opacity"] < 1), path
            assert material["roughness"] == pytest.approx(inputs["roughness"]), path
            assert material["metalness"] == pytest.approx(inputs["metallic"]), path
    assert any(surface(m)["opacity"] < 1 for m in meshes.values())  # the glass: transparency is checked


def test_three_draws_every_face(meshes, three_meshes):
    undrawn = {
        p: m["triangles"] - m["drawn_triangles"]
        for p, m in three_meshes.items()
        if m["drawn_triangles"] != m["triangles"]
    }
    assert undrawn == {}


def test_every_mesh_arrives_with_a_uv_per_corner(three_meshes):
    """primvars:st reaches three's `uv` attribute, one per (unindexed) triangle corner."""
    assert all(m["uvs"] == m["vertices"] > 0 for m in three_meshes.values()), {
        p: (m["uvs"], m["vertices"]) for p, m in three_meshes.items() if m["uvs"] != m["vertices"]
    }
