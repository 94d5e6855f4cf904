"""The geometry section of bb-usd validate: it passes a built house and catches each defect."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf, Usd, UsdGeom, Vt

from bb_usd.pcg.payload import INPUTS_HASH_KEY
from bb_usd.usd.edits import rebuild
from bb_usd.usd.read_stage import open_building
from bb_usd.usd.validation import validate_building
from bb_usd.usd.validation.geometry import GEOMETRY_RULE_NAMES, READABLE_RULE, STALE_RULE, union_volume


@pytest.fixture(scope="module")
def built(small_house) -> Path:
    return small_house


@pytest.fixture
def house(built, tmp_path) -> Path:
    return Path(shutil.copytree(built, tmp_path / "house"))


def geometry_issues(folder: Path) -> list:
    return [i for i in validate_building(folder, max_combinations=1).issues if i.rule.startswith("bb:geom")]


def a_window_and_its_wall(folder: Path) -> tuple[str, str]:
    layout = open_building(folder).layout
    window = next(c for c in layout.components if c.category == "window" and c.parent)
    return window.id, window.parent


def edit_mesh(path: Path, part: str, change) -> None:
    stage = Usd.Stage.Open(str(path))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(f"/Geom/{part}"))
    change(mesh)
    stage.GetRootLayer().Save()


def test_a_built_house_passes_every_geometry_rule_on_every_baked_payload(built):
    report = validate_building(built, max_combinations=1)
    assert report.payloads_checked == len(list((built / "geometry").rglob("*.usdc")))
    assert not [i for i in report.issues if i.rule.startswith("bb:geom")]
    assert set(GEOMETRY_RULE_NAMES) <= set(report.validators)


def test_a_hole_in_a_wall_mesh_fails_watertight(house):
    _, wall = a_window_and_its_wall(house)
    path = next((house / "geometry" / wall).glob("*.usdc"))

    def drop_faces(mesh):
        indices = list(mesh.GetFaceVertexIndicesAttr().Get())
        mesh.GetFaceVertexIndicesAttr().Set(indices[:-6])
        mesh.GetFaceVertexCountsAttr().Set([3] * (len(indices) // 3 - 2))

    edit_mesh(path, "body", drop_faces)
    assert any(
        i.rule == "bb:geom:watertight" and i.path.endswith(path.name) and wall in i.path for i in geometry_issues(house)
    )


def test_a_wall_thinner_than_its_box_fails_the_volume_identity(house):
    _, wall = a_window_and_its_wall(house)
    path = next((house / "geometry" / wall).glob("*.usdc"))

    def thin(mesh):
        points = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
        points[:, :2] *= 0.9  # still closed, 10 % less volume
        mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))

    edit_mesh(path, "body", thin)
    rules = {i.rule for i in geometry_issues(house) if i.path.endswith(path.name) and wall in i.path}
    assert rules == {"bb:geom:wallVolume"}


def test_a_window_part_standing_out_of_its_wall_is_found(house):
    window, _ = a_window_and_its_wall(house)
    path = house / "geometry" / window / "casement.usdc"
    stage = Usd.Stage.Open(str(path))
    normal = 0 if "x" in open_building(house).layout.component(window).attachment.face else 1

    def push_out(mesh):
        points = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
        points[:, normal] += 0.3
        mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))

    del stage
    edit_mesh(path, "frame", push_out)
    found = [i for i in geometry_issues(house) if i.rule == "bb:geom:openingInsideWall"]
    assert found and "frame stands" in found[0].message


def test_a_bay_may_stand_out_of_its_wall_by_its_projection_and_no_further(house):
    assert not [i for i in geometry_issues(house) if i.rule == "bb:geom:openingInsideWall"]  # bays baked too
    window, _ = a_window_and_its_wall(house)
    path = house / "geometry" / window / "bay.usdc"
    normal = 0 if "x" in open_building(house).layout.component(window).attachment.face else 1

    def push_further_out(mesh):
        points = np.array(mesh.GetPointsAttr().Get(), dtype=np.float64)
        points[:, normal] += 0.05 * np.sign(points[:, normal].mean())  # the way the bay stands
        mesh.GetPointsAttr().Set(Vt.Vec3fArray.FromNumpy(points.astype(np.float32)))

    edit_mesh(path, "roof", push_further_out)
    found = [i for i in geometry_issues(house) if i.rule == "bb:geom:openingInsideWall"]
    assert found and "roof stands" in found[0].message and "bay.usdc" in found[0].path


def test_a_missing_sub_component_and_a_stale_payload_are_found(house):
    window, wall = a_window_and_its_wall(house)
    path = next((house / "geometry" / window).glob("*.usdc"))
    layer = Sdf.Layer.FindOrOpen(str(path))
    del layer.GetPrimAtPath("/Geom").nameChildren["muntins"]
    layer.Save()
    stale = next((house / "geometry" / wall).glob("*.usdc"))
    layer = Sdf.Layer.FindOrOpen(str(stale))
    layer.customLayerData = {INPUTS_HASH_KEY: "0" * 16}
    layer.Save()
    issues = geometry_issues(house)
    assert any(i.rule == "bb:geom:subComponents" and "muntins" in i.message for i in issues)
    assert any(i.rule == STALE_RULE and i.path.endswith(stale.name) and wall in i.path for i in issues)


def test_union_volume_counts_overlaps_once():
    a = (np.zeros(3), np.ones(3))
    b = (np.array([0.5, 0, 0]), np.array([1.5, 1, 1]))
    assert union_volume([a, b]) == pytest.approx(1.5)
    assert union_volume([a, a]) == pytest.approx(1.0)


def test_extents_hints_bound_the_baked_geometry_of_every_component(built):
    """Geom's hint holds (default, render) ranges: its baked meshes are all render purpose."""
    stage = Usd.Stage.Open(str(built / "building.usda"))
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_, UsdGeom.Tokens.render])
    geoms = [prim for prim in stage.Traverse() if prim.GetName() == "Geom"]
    assert geoms
    for prim in geoms:
        hint = UsdGeom.ModelAPI(prim).GetExtentsHint()
        actual = cache.ComputeUntransformedBound(prim).ComputeAlignedRange()
        assert not actual.IsEmpty(), prim.GetPath()
        assert all(
            hint[2][a] <= actual.GetMin()[a] + 1e-5 and actual.GetMax()[a] <= hint[3][a] + 1e-5 for a in range(3)
        ), prim.GetPath()


@pytest.mark.parametrize("which", ["selected", "unselected"])
def test_a_garbage_payload_is_an_error_naming_it_and_a_rebuild_restores_it_byte_for_byte(house, which):
    _, wall = a_window_and_its_wall(house)
    selected = open_building(house).layout.component(wall).style.family
    payloads = sorted((house / "geometry" / wall).glob("*.usdc"))
    path = next(p for p in payloads if (p.stem == selected) == (which == "selected"))
    original = path.read_bytes()
    path.write_bytes(b"garbage")  # as `printf garbage > payload.usdc` leaves it
    found = [i for i in geometry_issues(house) if i.rule == READABLE_RULE]
    assert [(i.severity, i.path) for i in found] == [("error", f"geometry/{wall}/{path.name}")]
    assert wall in rebuild(house)
    assert path.read_bytes() == original
    assert not [i for i in validate_building(house, max_combinations=1).issues if i.severity == "error"]
