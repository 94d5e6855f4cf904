"""bb-usd export: glb, obj+mtl and usdz of the composed stage, checked against the stage itself."""

from pathlib import Path

import numpy as np
import pytest
import trimesh
from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdUtils

from bb_usd.assets.library import load_library
from bb_usd.cli import main as cli_main
from bb_usd.errors import InputError
from bb_usd.usd.edits import rebuild
from bb_usd.usd.export import export_building
from bb_usd.usd.purposes import PROXY_PRIM, PROXY_REL, is_drawn

from edit_helpers import file_hashes

MM = 1e-3


def composed(folder: Path) -> Usd.Stage:
    return Usd.Stage.Open(str(folder / "building.usda"))


def mesh_prims(stage: Usd.Stage) -> list[Usd.Prim]:
    """The drawn Mesh prims with geometry: a tile part its size leaves empty (a one-pane window's
    muntins) has nothing to export, and the proxy boxes stand in for the rest."""
    return [
        p
        for p in stage.Traverse()
        if p.IsA(UsdGeom.Mesh) and is_drawn(p) and len(UsdGeom.Mesh(p).GetPointsAttr().Get() or [])
    ]


def world_range(stage: Usd.Stage) -> tuple[np.ndarray, np.ndarray]:
    bound = (
        UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_, UsdGeom.Tokens.render])
        .ComputeWorldBound(stage.GetPseudoRoot())
        .ComputeAlignedRange()
    )
    return np.array(bound.GetMin()), np.array(bound.GetMax())


def y_up(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A Z-up box as the Y-up exports hold it: (x, y, z) -> (x, z, -y)."""
    return np.array([[lo[0], lo[2], -hi[1]], [hi[0], hi[2], -lo[1]]])


def bound_material(prim: Usd.Prim) -> UsdShade.Material:
    return UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]


def material_name(prim: Usd.Prim) -> str:
    return bound_material(prim).GetPrim().GetName()


def surface_inputs(prim: Usd.Prim) -> dict:
    shader = bound_material(prim).ComputeSurfaceSource()[0]
    return {name: shader.GetInput(name).Get() for name in ("diffuseColor", "opacity", "roughness", "metallic")}


def exported_materials(path: Path) -> dict[str, str]:
    """Mesh prim path -> the name of its material, as the exported file says."""
    if path.suffix == ".glb":
        return {name: geometry.visual.material.name for name, geometry in trimesh.load(path).geometry.items()}
    if path.suffix == ".obj":
        materials, mesh = {}, None
        for line in path.read_text().splitlines():
            if line.startswith("o "):
                mesh = line[2:]
            elif line.startswith("usemtl "):
                materials[mesh] = line[7:]
        return materials
    return mesh_materials(Usd.Stage.Open(str(path)))


def mesh_materials(stage: Usd.Stage) -> dict[str, str]:
    return {str(p.GetPath()): material_name(p) for p in mesh_prims(stage)}


def stage_materials(folder: Path) -> dict[str, str]:
    return mesh_materials(composed(folder))


def test_glb_holds_every_active_mesh_upright_with_its_material(small_house_lean, tmp_path):
    out = export_building(small_house_lean, "gltf", tmp_path / "house.glb")
    assert out == tmp_path / "house.glb"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house.glb"]  # no temporary file left
    scene = trimesh.load(out)
    assert isinstance(scene, trimesh.Scene)
    stage = composed(small_house_lean)
    prims = mesh_prims(stage)
    assert len(scene.geometry) == len(prims)
    assert set(scene.geometry) == {str(p.GetPath()) for p in prims}
    np.testing.assert_allclose(scene.bounds, y_up(*world_range(stage)), atol=MM)
    assert scene.bounds[1][1] - scene.bounds[0][1] == pytest.approx(9.75, abs=MM)  # the height is +Y

    for prim in prims:
        material = scene.geometry[str(prim.GetPath())].visual.material
        inputs = surface_inputs(prim)
        rgba = np.array([*inputs["diffuseColor"], inputs["opacity"]])
        np.testing.assert_allclose(material.baseColorFactor / 255.0, rgba, atol=1 / 255)  # stored as 8 bits
        assert material.roughnessFactor == pytest.approx(inputs["roughness"])
        assert material.metallicFactor == pytest.approx(inputs["metallic"])
        assert material.alphaMode == ("BLEND" if inputs["opacity"] < 1 else "OPAQUE")
        assert material.name == material_name(prim)
    assert any(surface_inputs(p)["opacity"] < 1 for p in prims)  # the glass: BLEND is checked


def test_obj_and_its_mtl_load_with_the_diffuse_colours(small_house_lean, tmp_path):
    out = export_building(small_house_lean, "obj", tmp_path / "house.obj")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house.mtl", "house.obj"]
    assert "mtllib house.mtl" in out.read_text().splitlines()
    stage = composed(small_house_lean)
    prims = mesh_prims(stage)
    assert exported_materials(out) == stage_materials(small_house_lean)

    scene = trimesh.load(out)
    np.testing.assert_allclose(scene.bounds, y_up(*world_range(stage)), atol=MM)
    triangles = sum(n - 2 for p in prims for n in UsdGeom.Mesh(p).GetFaceVertexCountsAttr().Get())
    assert sum(len(g.faces) for g in scene.geometry.values()) == triangles

    kd = {}  # material name -> its Kd in the .mtl
    for line in (tmp_path / "house.mtl").read_text().splitlines():
        if line.startswith("newmtl "):
            name = line.split()[1]
        elif line.startswith("Kd "):
            kd[name] = [float(v) for v in line.split()[1:]]
    diffuse = {material_name(p): surface_inputs(p)["diffuseColor"] for p in prims}
    assert kd.keys() == diffuse.keys()
    for name, rgb in diffuse.items():
        np.testing.assert_allclose(kd[name], rgb, atol=1 / 255, err_msg=name)  # stored as 8 bits


def test_usdz_opens_with_the_meshes_and_the_stage_metadata(small_house_lean, tmp_path):
    out = export_building(small_house_lean, "usdz", tmp_path / "house.usdz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house.usdz"]
    package = Usd.Stage.Open(str(out))
    stage = composed(small_house_lean)
    assert len(mesh_prims(package)) == len(mesh_prims(stage))
    assert UsdGeom.GetStageMetersPerUnit(package) == 1.0
    assert UsdGeom.GetStageUpAxis(package) == UsdGeom.Tokens.z
    assert package.GetDefaultPrim().GetPath() == Sdf.Path("/Building")
    assert not package.GetRootLayer().subLayerPaths  # flattened: one layer
    assert not [p for p in package.Traverse() if p.HasAuthoredPayloads() or p.GetVariantSets().GetNames()]
    assert not [
        p for p in package.Traverse() if p.GetName() == PROXY_PRIM or p.GetRelationship(PROXY_REL).HasAuthoredTargets()
    ]
    np.testing.assert_allclose(np.array(world_range(package)), np.array(world_range(stage)), atol=MM)


def test_usdz_leaves_out_only_the_provenance_subsets(small_house_lean, tmp_path):
    """Viewers take every GeomSubset for a material subset (tests/interop/test_interop_threejs.py)."""
    package = Usd.Stage.Open(str(export_building(small_house_lean, "usdz", tmp_path / "house.usdz")))

    def subsets(stage: Usd.Stage) -> dict[str, set[str]]:
        return {
            str(p.GetPath()): {
                s.GetFamilyNameAttr().Get() for s in UsdGeom.Subset.GetAllGeomSubsets(UsdGeom.Imageable(p))
            }
            for p in mesh_prims(stage)
        }

    composed_subsets = subsets(composed(small_house_lean))
    assert any("bb:provenance" in families for families in composed_subsets.values())
    assert subsets(package) == {path: families - {"bb:provenance"} for path, families in composed_subsets.items()}
    assert not [p for p in package.Traverse() if p.HasAttribute("subsetFamily:bb:provenance:familyType")]


@pytest.mark.parametrize("fmt", ["gltf", "obj", "usdz"])
def test_a_material_switched_in_edits_usda_changes_the_export(lean_house, fmt):
    wall, body = Sdf.Path("/Building/Wall_0000"), "/Building/Wall_0000/Geom/body"
    before = exported_materials(export_building(lean_house, fmt))
    assert before == stage_materials(lean_house)
    stage = composed(lean_house)  # held: a prim expires with its stage
    material = stage.GetPrimAtPath(wall).GetVariantSet("material")
    other = next(name for name in material.GetVariantNames() if name != material.GetVariantSelection())

    edits = Sdf.Layer.FindOrOpen(str(lean_house / "edits.usda"))
    Sdf.CreatePrimInLayer(edits, wall).variantSelections["material"] = other
    assert edits.Save()
    after = exported_materials(export_building(lean_house, fmt))
    assert after == stage_materials(lean_house)
    assert after[body] != before[body]
    assert {path for path in after if after[path] != before[path]} <= {body}


def test_a_style_switched_in_edits_usda_swaps_the_payload(lean_house, tmp_path):
    wall = Sdf.Path("/Building/Wall_0000")
    stage = composed(lean_house)  # held: a prim expires with its stage
    selected = stage.GetPrimAtPath(wall).GetVariantSet("style").GetVariantSelection()
    library = load_library()
    parts = set(library.style("wall", selected).subcomponents)
    other = next(s.name for s in library.styles("wall") if set(s.subcomponents) != parts)

    def wall_meshes(path: Path) -> set[str]:
        return {name.rsplit("/", 1)[1] for name in trimesh.load(path).geometry if name.startswith(f"{wall}/Geom/")}

    assert wall_meshes(export_building(lean_house, "gltf", tmp_path / "before.glb")) == parts
    edits = Sdf.Layer.FindOrOpen(str(lean_house / "edits.usda"))
    Sdf.CreatePrimInLayer(edits, wall).variantSelections["style"] = other
    assert edits.Save()
    rebuild(lean_house, bake_all=False)  # the fixture baked only the selected styles
    assert wall_meshes(export_building(lean_house, "gltf", tmp_path / "after.glb")) == set(
        library.style("wall", other).subcomponents
    )


@pytest.mark.parametrize("fmt", ["gltf", "obj", "usdz"])
def test_a_removed_component_is_not_exported(lean_house, fmt):
    chimney = Sdf.Path("/Building/Roof_0009/Chimney_0010")
    edits = Sdf.Layer.FindOrOpen(str(lean_house / "edits.usda"))
    Sdf.CreatePrimInLayer(edits, chimney).active = False
    assert edits.Save()
    paths = set(exported_materials(export_building(lean_house, fmt)))
    assert paths == set(stage_materials(lean_house))
    assert paths and not [p for p in paths if p.startswith(f"{chimney}/")]


@pytest.mark.parametrize("fmt", ["gltf", "obj"])
def test_a_building_with_every_component_removed_has_nothing_to_export(lean_house, capsys, fmt):
    edits = Sdf.Layer.FindOrOpen(str(lean_house / "edits.usda"))
    stage = composed(lean_house)
    for prim in stage.GetPrimAtPath("/Building").GetChildren():
        if prim.GetTypeName() == "BBComponent":
            Sdf.CreatePrimInLayer(edits, prim.GetPath()).active = False
    assert edits.Save()
    before = file_hashes(lean_house)
    assert cli_main(["export", str(lean_house), "--format", fmt]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"bb-usd: error: {lean_house / 'building.usda'}: the stage has no meshes to export"
    assert file_hashes(lean_house) == before and not (lean_house / "export").exists()


def test_the_cli_writes_to_the_export_folder_by_default(lean_house, capsys):
    assert cli_main(["export", str(lean_house), "--format", "gltf"]) == 0
    assert capsys.readouterr().out.strip() == str(lean_house / "export" / "building.glb")
    assert sorted(p.name for p in (lean_house / "export").iterdir()) == ["building.glb"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(small_house_lean, tmp_path, monkeypatch):
    target = tmp_path / "house.usdz"
    target.write_bytes(b"the previous export")

    def half_written(_layer, usdz):
        Path(usdz).write_bytes(b"partial")
        return False

    monkeypatch.setattr(UsdUtils, "CreateNewUsdzPackage", half_written)
    with pytest.raises(InputError, match="cannot write the usdz package"):
        export_building(small_house_lean, "usdz", target)
    assert target.read_bytes() == b"the previous export"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house.usdz"]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--format", "fbx"], "--format: 'fbx' is not an export format (one of gltf, obj, usdz)"),
        (["--format", "gltf", "--out", "{tmp}/missing/house.glb"], "--out: {tmp}/missing is not an existing folder"),
        (["--format", "gltf", "--out", "{tmp}"], "--out: {tmp} is a folder; give a file name"),
        (["--format", "usdz", "--out", "{tmp}/house.glb"], "--out: a usdz export is a .usdz file, got 'house.glb'"),
    ],
)
def test_a_bad_flag_is_one_line_exit_2_and_nothing_is_written(small_house_lean, tmp_path, capsys, args, message):
    before = file_hashes(small_house_lean)
    code = cli_main(["export", str(small_house_lean), *[a.format(tmp=tmp_path) for a in args]])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.strip() == f"bb-usd: error: {message.format(tmp=tmp_path)}"
    assert file_hashes(small_house_lean) == before and not list(tmp_path.iterdir())


@pytest.mark.parametrize("folder", ["missing", "empty"])
def test_a_folder_that_is_not_a_building_is_named(tmp_path, capsys, folder):
    (tmp_path / "empty").mkdir()
    code = cli_main(["export", str(tmp_path / folder), "--format", "obj"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert (
        err.strip() == f"bb-usd: error: {tmp_path / folder}: no building.usda in this folder "
        f"(is it a bb-usd output folder?)"
    )
    assert [p.name for p in tmp_path.iterdir()] == ["empty"] and not list((tmp_path / "empty").iterdir())


def uv_over_3d_area(vertices: np.ndarray, faces: np.ndarray, uv: np.ndarray) -> float:
    """Total UV area over total 3-D area: 1 when the UVs are in metres."""
    corners, uvs = vertices[faces], uv[faces]
    area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1).sum()
    e1, e2 = uvs[:, 1] - uvs[:, 0], uvs[:, 2] - uvs[:, 0]
    return float(np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum() / area)


@pytest.mark.parametrize("fmt, suffix", [("gltf", ".glb"), ("obj", ".obj")])
def test_every_exported_mesh_carries_its_metre_uvs(small_house_lean, tmp_path, fmt, suffix):
    out = export_building(small_house_lean, fmt, tmp_path / f"house{suffix}")
    scene = trimesh.load(out, process=False)
    geometries = list(scene.geometry.values())
    # trimesh reads an OBJ back as one geometry per material; a glb keeps one per mesh prim
    meshes = stage_materials(small_house_lean)
    assert len(geometries) == (len(meshes) if fmt == "gltf" else len(set(meshes.values())))
    for geometry in geometries:
        uv = geometry.visual.uv
        assert uv is not None and len(uv) == len(geometry.vertices)
        # glTF stores v flipped (its origin is the image's top-left); areas do not care.
        assert uv_over_3d_area(np.asarray(geometry.vertices), np.asarray(geometry.faces), np.asarray(uv)) == (
            pytest.approx(1.0, rel=1e-3)
        )
