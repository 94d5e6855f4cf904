"""Each component's two purposes: its baked meshes under `Geom` (render) and a box of six quads
beside it (`Proxy`, proxy) in its look's colour, so a viewport draws a district from boxes."""

import shutil

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdShade

from bb_usd.edit_ops import EditSet, Resize, SetVariant
from bb_usd.pcg.payload import GEOM_PRIM
from bb_usd.usd.edits import apply_edit_set
from bb_usd.usd.preview import meshes_with_surfaces
from bb_usd.usd.purposes import PROXY_PRIM
from bb_usd.usd.read_stage import open_building

MM = 1e-3


@pytest.fixture
def house(small_house_lean, tmp_path):
    return shutil.copytree(small_house_lean, tmp_path / "house")


def components(stage: Usd.Stage) -> list[Usd.Prim]:
    return [p for p in stage.Traverse() if p.GetChild(GEOM_PRIM)]


def points_range(mesh: UsdGeom.Mesh) -> np.ndarray:
    points = np.array(mesh.GetPointsAttr().Get())
    return np.array([points.min(axis=0), points.max(axis=0)])


def render_slot(prim: Usd.Prim) -> np.ndarray:
    """The render range of an extentsHint ordered (default, render, proxy)."""
    return np.array(UsdGeom.ModelAPI(prim).GetExtentsHint()[2:4])


def world_bound(stage: Usd.Stage, purpose: str) -> np.ndarray:
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_, purpose], useExtentsHint=False)
    bound = cache.ComputeWorldBound(stage.GetPseudoRoot()).ComputeAlignedRange()
    return np.array([bound.GetMin(), bound.GetMax()])


def test_every_component_pairs_its_render_geom_with_a_proxy_box_of_its_size(small_house_lean):
    stage = Usd.Stage.Open(str(small_house_lean / "building.usda"))
    found = components(stage)
    assert len(found) > 10
    for prim in found:
        geom, proxy = UsdGeom.Imageable(prim.GetChild(GEOM_PRIM)), UsdGeom.Mesh(prim.GetChild(PROXY_PRIM))
        assert proxy, prim.GetPath()
        assert geom.GetPurposeAttr().Get() == UsdGeom.Tokens.render
        assert proxy.GetPurposeAttr().Get() == UsdGeom.Tokens.proxy
        assert geom.GetProxyPrimRel().GetTargets() == [proxy.GetPath()]
        counts = proxy.GetFaceVertexCountsAttr().Get()
        assert list(counts) == [4] * 6 and sum(n - 2 for n in counts) == 12  # twelve triangles
        np.testing.assert_allclose(points_range(proxy), render_slot(prim.GetChild(GEOM_PRIM)), atol=MM)
        # A closed box: every edge is shared by exactly two faces, in opposite directions.
        indices = np.array(proxy.GetFaceVertexIndicesAttr().Get()).reshape(6, 4)
        edges = [(q[i], q[(i + 1) % 4]) for q in indices for i in range(4)]
        assert len(set(edges)) == 24 and all((b, a) in edges for a, b in edges)
        # Each face's uniform normal points away from the box's centre.
        points, normals = np.array(proxy.GetPointsAttr().Get()), np.array(proxy.GetNormalsAttr().Get())
        assert proxy.GetNormalsInterpolation() == UsdGeom.Tokens.uniform and len(normals) == 6
        for quad, normal in zip(indices, normals):
            assert np.dot(points[quad].mean(axis=0) - points.mean(axis=0), normal) > 0


def test_a_proxy_wears_its_components_look_in_colour_and_binding(house):
    stage = Usd.Stage.Open(str(house / "building.usda"), Usd.Stage.LoadNone)
    for prim in components(stage):
        proxy = prim.GetChild(PROXY_PRIM)
        material = UsdShade.MaterialBindingAPI(proxy).ComputeBoundMaterial()[0]
        geom_material = UsdShade.MaterialBindingAPI(prim.GetChild(GEOM_PRIM)).ComputeBoundMaterial()[0]
        assert material and material.GetPath() == geom_material.GetPath(), prim.GetPath()
        colour = material.ComputeSurfaceSource()[0].GetInput("diffuseColor").Get()
        assert tuple(UsdGeom.Mesh(proxy).GetDisplayColorAttr().Get()[0]) == pytest.approx(tuple(colour))

    apply_edit_set(house, EditSet(ops=[SetVariant(target="Wall_0000", key="material", value="stone")]))
    stage = Usd.Stage.Open(str(house / "building.usda"), Usd.Stage.LoadNone)
    proxy = stage.GetPrimAtPath("/Building/Wall_0000").GetChild(PROXY_PRIM)
    stone = stage.GetPrimAtPath("/Building/Looks/stone")
    assert UsdShade.MaterialBindingAPI(proxy).ComputeBoundMaterial()[0].GetPath() == stone.GetPath()
    stone_colour = UsdShade.Material(stone).ComputeSurfaceSource()[0].GetInput("diffuseColor").Get()
    assert tuple(UsdGeom.Mesh(proxy).GetDisplayColorAttr().Get()[0]) == pytest.approx(tuple(stone_colour))


def test_proxies_bound_what_the_render_geometry_bounds(small_house_lean):
    stage = Usd.Stage.Open(str(small_house_lean / "building.usda"))
    render, proxy = world_bound(stage, UsdGeom.Tokens.render), world_bound(stage, UsdGeom.Tokens.proxy)
    np.testing.assert_allclose(proxy, render, atol=MM)
    # Unloaded, the extentsHints alone give a viewport the same bound for either purpose.
    unloaded = Usd.Stage.Open(str(small_house_lean / "building.usda"), Usd.Stage.LoadNone)
    for purpose in (UsdGeom.Tokens.render, UsdGeom.Tokens.proxy):
        cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_, purpose], useExtentsHint=True)
        hinted = cache.ComputeWorldBound(unloaded.GetDefaultPrim()).ComputeAlignedRange()
        np.testing.assert_allclose([hinted.GetMin(), hinted.GetMax()], render, atol=MM)


def test_a_resized_component_carries_its_proxy_to_the_new_size(house):
    building = open_building(house)
    window = next(c for c in building.layout.components if c.category == "window")
    apply_edit_set(house, EditSet(ops=[Resize(target=window.id, size=(1.2, 0, 1.4))]))
    stage = Usd.Stage.Open(str(house / "building.usda"), Usd.Stage.LoadNone)
    prim = stage.GetPrimAtPath(building.paths[window.id])
    proxy = UsdGeom.Mesh(prim.GetChild(PROXY_PRIM))
    np.testing.assert_allclose(points_range(proxy), render_slot(prim.GetChild(GEOM_PRIM)), atol=MM)
    width = points_range(proxy)[1] - points_range(proxy)[0]
    assert sorted(np.round(width, 3))[-2:] == pytest.approx([1.2, 1.4])
    for slot in (slice(2, 4), slice(4, 6)):  # the component's own hint, render and proxy
        np.testing.assert_allclose(
            np.array(UsdGeom.ModelAPI(prim).GetExtentsHint()[slot]), points_range(proxy), atol=MM
        )


def test_the_preview_draws_the_render_purpose_only(small_house_lean):
    stage = Usd.Stage.Open(str(small_house_lean / "building.usda"))
    drawn = meshes_with_surfaces(stage)
    faces = sum(len(mesh.faces) for mesh, _ in drawn)
    render_faces = sum(
        sum(n - 2 for n in UsdGeom.Mesh(p).GetFaceVertexCountsAttr().Get() or [])
        for p in stage.Traverse()
        if p.IsA(UsdGeom.Mesh) and UsdGeom.Imageable(p).ComputePurpose() == UsdGeom.Tokens.render
    )
    assert faces == render_faces and render_faces > 12 * len(components(stage))
