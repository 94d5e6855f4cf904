"""`build` from a hand-made box layout: the file set, the hierarchy, variants, payloads, geometry."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from manifold3d import Manifold, Mesh
from pxr import Sdf, Usd, UsdGeom, UsdSemantics, UsdShade

import bb_usd  # noqa: F401
from bb_usd.assets.library import load_library
from bb_usd.edit_ops import EditSet, SetVariant
from bb_usd.errors import InputError
from bb_usd.options import BuildOptions
from bb_usd.pcg.payload import is_placeholder
from bb_usd.pipeline import build
from bb_usd.usd import schemas as S
from bb_usd.usd.edits import apply_edit_set
from bb_usd.usd.validation import validate_building

from conftest import SMALL_HOUSE


@pytest.fixture(scope="module")
def house(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("house") / "out"
    build(SMALL_HOUSE, out, options=BuildOptions())
    return out


def test_the_file_set(house):
    for name in (
        "building.usda",
        "layout.usda",
        "styles.usda",
        "edits.usda",
        "layout.json",
        "preview.png",
        "layout.png",
    ):
        assert (house / name).is_file(), name
    assert sorted(p.name for p in (house / "geometry" / "Window_0005").iterdir()) == [
        "arched.usdc",
        "bay.usdc",
        "casement.usdc",
        "curtain.usdc",
        "double_hung.usdc",
        "round.usdc",
        "sliding.usdc",
    ]
    assert not [p for p in house.parent.iterdir() if p.name.startswith(".")], "temporary folders left behind"


def test_root_layer_sublayers_strongest_first(house):
    root = Sdf.Layer.FindOrOpen(str(house / "building.usda"))
    assert list(root.subLayerPaths) == ["./edits.usda", "./styles.usda", "./layout.usda"]
    assert root.defaultPrim == "Building"


@pytest.mark.parametrize(
    "name", ["building.usda", "layout.usda", "styles.usda", "edits.usda", "geometry/Wall_0000/plain.usdc"]
)
def test_every_layer_has_units_up_axis_and_default_prim(house, name):
    stage = Usd.Stage.Open(str(house / name), Usd.Stage.LoadNone)
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert stage.GetRootLayer().defaultPrim


def test_hierarchy_is_assembly_group_component(house):
    stage = Usd.Stage.Open(str(house / "building.usda"))
    building = stage.GetPrimAtPath("/Building")
    assert building.GetTypeName() == S.BUILDING_TYPE
    assert Usd.ModelAPI(building).GetKind() == "assembly"
    components = [p for p in stage.Traverse() if p.GetTypeName() == S.COMPONENT_TYPE]
    assert len(components) == len(json.loads(SMALL_HOUSE.read_text())["boxes"])
    for prim in components:
        assert Usd.ModelAPI(prim).GetKind() == "group"
        assert Usd.ModelAPI(prim.GetParent()).GetKind() in ("group", "assembly")
        geom = prim.GetChild("Geom")
        assert Usd.ModelAPI(geom).GetKind() == "component"
        assert geom.HasAuthoredPayloads()
        assert UsdGeom.ModelAPI(prim).GetExtentsHint() and UsdGeom.ModelAPI(geom).GetExtentsHint()
        labels = UsdSemantics.LabelsAPI(prim, "category").GetLabelsAttr().Get()
        assert list(labels) == [prim.GetAttribute(S.ATTR_CATEGORY).Get()]
    payload_prims = [p for p in stage.Traverse() if p.HasAuthoredPayloads()]
    assert all(p.GetName() == "Geom" for p in payload_prims)


def test_every_opening_is_under_its_wall_and_targets_it(house):
    stage = Usd.Stage.Open(str(house / "building.usda"))
    openings = [
        p
        for p in stage.Traverse()
        if p.GetTypeName() == S.COMPONENT_TYPE and p.GetAttribute(S.ATTR_CATEGORY).Get() in ("window", "door")
    ]
    assert len(openings) == 5
    for prim in openings:
        parent = prim.GetParent()
        assert parent.GetAttribute(S.ATTR_CATEGORY).Get() == "wall"
        assert prim.HasAPI(S.ATTACHMENT_API)
        assert prim.GetRelationship(S.REL_ATTACHMENT_TARGET).GetTargets() == [parent.GetPath()]


def test_transforms_place_components_at_their_boxes(house):
    stage = Usd.Stage.Open(str(house / "building.usda"))
    cache = UsdGeom.XformCache()
    boxes = json.loads(SMALL_HOUSE.read_text())["boxes"]
    layout = json.loads((house / "layout.json").read_text())
    for comp in layout["components"]:
        prim = next(p for p in stage.Traverse() if p.GetName() == comp["id"])
        world = cache.GetLocalToWorldTransform(prim).ExtractTranslation()
        assert np.allclose(world, comp["center_m"], atol=1e-6)
        assert np.allclose(comp["center_m"], boxes[comp["box_index"]]["center"], atol=0.02)


def _payload_of(stage, prim_path):
    geom = stage.GetPrimAtPath(prim_path).GetChild("Geom")
    for spec in geom.GetPrimStack():
        if spec.payloadList.GetAddedOrExplicitItems():
            return spec.payloadList.GetAddedOrExplicitItems()[0].assetPath
    return None


def test_style_switch_in_a_new_layer_changes_the_payload(house, tmp_path):
    stage = Usd.Stage.Open(str(house / "building.usda"))
    path = "/Building/Wall_0000/Window_0005"
    before = stage.GetPrimAtPath(path).GetVariantSets().GetVariantSelection("style")
    assert _payload_of(stage, path).endswith(f"/{before}.usdc")
    other = "arched" if before != "arched" else "round"

    override = Sdf.Layer.CreateNew(str(tmp_path / "my_edit.usda"))
    stage.GetRootLayer().subLayerPaths.insert(0, str(tmp_path / "my_edit.usda"))
    with Usd.EditContext(stage, override):
        stage.GetPrimAtPath(path).GetVariantSets().GetVariantSet("style").SetVariantSelection(other)
    assert _payload_of(stage, path).endswith(f"/{other}.usdc")
    assert stage.GetPrimAtPath(path + "/Geom/glass").IsValid()
    stage.GetRootLayer().subLayerPaths.remove(str(tmp_path / "my_edit.usda"))


def test_material_switch_changes_the_binding_not_the_geometry(house):
    stage = Usd.Stage.Open(str(house / "building.usda"))
    wall = stage.GetPrimAtPath("/Building/Wall_0000")
    body = stage.GetPrimAtPath("/Building/Wall_0000/Geom/body")
    points = np.asarray(UsdGeom.Mesh(body).GetPointsAttr().Get())
    stage.SetEditTarget(stage.GetSessionLayer())
    for material in ("stone", "concrete"):
        wall.GetVariantSets().GetVariantSet("material").SetVariantSelection(material)
        bound, _ = UsdShade.MaterialBindingAPI(body).ComputeBoundMaterial()
        assert bound.GetPath() == Sdf.Path(f"/Building/Looks/{material}")
        assert np.array_equal(np.asarray(UsdGeom.Mesh(body).GetPointsAttr().Get()), points)


def test_planner_choices_live_in_styles_usda(house):
    """On the wall's choices class (usd/classes.py), in styles.usda over the default in layout.usda."""
    styles = Sdf.Layer.FindOrOpen(str(house / "styles.usda"))
    spec = styles.GetPrimAtPath("/_choices/Wall_0000")
    assert spec.specifier == Sdf.SpecifierOver
    assert spec.variantSelections["material"] == "brick_red"  # "red brick" in the prompt
    layout_layer = Sdf.Layer.FindOrOpen(str(house / "layout.usda"))
    assert layout_layer.GetPrimAtPath("/_choices/Wall_0000").variantSelections["style"]
    assert dict(layout_layer.GetPrimAtPath("/Building/Wall_0000").variantSelections) == {}  # the class can win
    stage = Usd.Stage.Open(str(house / "building.usda"), Usd.Stage.LoadNone)
    assert stage.GetPrimAtPath("/Building/Wall_0000").GetVariantSets().GetVariantSelection("material") == "brick_red"


def _mesh(path: Path, prim: str) -> trimesh.Trimesh:
    stage = Usd.Stage.Open(str(path))
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath(prim))
    faces = np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
    return trimesh.Trimesh(np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64), faces, process=True)


def test_wall_is_carved_through_by_its_openings(house):
    wall = _mesh(house / "geometry/Wall_0000/plain.usdc", "/Geom/body")
    assert wall.is_watertight
    boxes = json.loads(SMALL_HOUSE.read_text())["boxes"]
    slab = np.prod(boxes[0]["size"])
    holes = sum(
        np.prod(b["size"][:1] + b["size"][2:]) * 0.3
        for b in boxes
        if b["category"] in ("door", "window") and abs(b["center"][1] + 4) < 0.01
    )
    assert wall.volume == pytest.approx(slab - holes, rel=1e-3)
    # A thin rod pushed through the middle of the door meets no wall material (the mesh is in
    # the wall's local frame, centred on (0, -4, 3)).
    solid = Manifold(
        Mesh(vert_properties=np.asarray(wall.vertices, np.float32), tri_verts=np.asarray(wall.faces, np.uint32))
    )
    rod = Manifold.cube((0.05, 2.0, 0.05), True).translate((0.0, 0.0, -2.0))
    assert (solid ^ rod).volume() == pytest.approx(0.0, abs=1e-9)
    beside = Manifold.cube((0.05, 2.0, 0.05), True).translate((1.5, 0.0, -2.0))
    assert (solid ^ beside).volume() > 0


def test_window_frame_keeps_its_border_and_glass_fills_it(house):
    frame = _mesh(house / "geometry/Window_0005/casement.usdc", "/Geom/frame")
    glass = _mesh(house / "geometry/Window_0005/casement.usdc", "/Geom/glass")
    assert frame.is_watertight and glass.is_watertight
    fx = frame.bounds[1] - frame.bounds[0]
    gx = glass.bounds[1] - glass.bounds[0]
    assert fx[0] - gx[0] == pytest.approx(0.12, abs=1e-4)  # two 6 cm borders


def test_rebuilding_replaces_the_folder(house, tmp_path):
    out = tmp_path / "again"
    build(SMALL_HOUSE, out, options=BuildOptions(preview=False))
    (out / "layout.json").write_text("stale")
    build(SMALL_HOUSE, out, options=BuildOptions(preview=False))
    assert json.loads((out / "layout.json").read_text())["components"]


def test_a_foreign_non_empty_folder_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="is not empty and holds no bb-usd building"):
        build(SMALL_HOUSE, tmp_path, options=BuildOptions(preview=False))
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_no_bake_builds_only_selected_and_default_variants_and_a_rebuild_bakes_a_switched_one(tmp_path):
    out = tmp_path / "lean"
    build(SMALL_HOUSE, out, options=BuildOptions(bake_all=False, preview=False))
    files = sorted((out / "geometry" / "Window_0005").iterdir())
    baked = [p for p in files if not is_placeholder(Sdf.Layer.FindOrOpen(str(p)))]
    assert 1 <= len(baked) <= 2 and len(files) == len(load_library().styles("window"))
    report = validate_building(out, max_combinations=8)  # every arc resolves; the rest is "not baked"
    assert report.error_count == 0, [i.line() for i in report.issues]
    assert any("is not baked (built with --no-bake)" in i.message for i in report.issues)

    unbaked = next(p.stem for p in files if p not in baked)
    edit_set = EditSet(ops=[SetVariant(target="Window_0005", key="style", value=unbaked)])
    assert "Window_0005" in apply_edit_set(out, edit_set, bake_all=False).rebuilt
    assert not is_placeholder(Sdf.Layer.FindOrOpen(str(out / "geometry" / "Window_0005" / f"{unbaked}.usdc")))
    assert validate_building(out, max_combinations=8).error_count == 0


def test_a_rule_layout_keeps_its_given_styles(house, tmp_path):
    layout = json.loads((house / "layout.json").read_text())
    for comp in layout["components"]:
        if comp["category"] == "wall":
            comp["style"] = {
                "family": "timber_frame",
                "material": "timber",
                "params": {},
                "source": "user",
                "rationale": "mine",
            }
        elif comp["category"] == "roof":
            comp["style"] = None
    path = tmp_path / "styled.json"
    path.write_text(json.dumps(layout))
    out = tmp_path / "out"
    build(path, out, options=BuildOptions(preview=False))
    again = json.loads((out / "layout.json").read_text())
    walls = [c for c in again["components"] if c["category"] == "wall"]
    assert {(c["style"]["family"], c["style"]["source"]) for c in walls} == {("timber_frame", "user")}
    roof = next(c for c in again["components"] if c["category"] == "roof")
    assert roof["style"]["source"] == "embedding"


def test_what_the_attachment_step_changed_is_recorded_in_the_stage(house, tmp_path):
    layout = json.loads((house / "layout.json").read_text())
    wall = next(c["id"] for c in layout["components"] if c["category"] == "wall")
    layout["added"] = [{"id": wall, "category": "wall", "reason": "the side wall closing an open end"}]
    layout["dropped"] = [
        {"id": "Window_0099", "category": "window", "kind": "unattached", "reason": "4.6 m from the nearest wall"}
    ]
    path = tmp_path / "settled.json"
    path.write_text(json.dumps(layout))
    out = tmp_path / "out"
    build(path, out, options=BuildOptions(preview=False, bake_all=False))
    data = Sdf.Layer.FindOrOpen(str(out / "layout.usda")).customLayerData
    assert list(data["bb:added"]) == [f"{wall}: the side wall closing an open end"]
    assert list(data["bb:dropped"]) == ["Window_0099: 4.6 m from the nearest wall"]


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("family", "gothic", "component Wall_0000: style.family: 'gothic' is not a wall style"),
        ("material", "cheese", "component Wall_0000: style.material: 'cheese' is not a wall material"),
    ],
)
def test_a_given_style_outside_the_library_is_refused(house, tmp_path, field, value, message):
    layout = json.loads((house / "layout.json").read_text())
    layout["components"][0]["style"][field] = value
    path = tmp_path / "styled.json"
    path.write_text(json.dumps(layout))
    with pytest.raises(InputError, match=message):
        build(path, tmp_path / "out", options=BuildOptions(preview=False))
    assert not (tmp_path / "out").exists()


def test_rebuilding_keeps_the_users_edits(tmp_path):
    out = tmp_path / "kept"
    build(SMALL_HOUSE, out, options=BuildOptions(preview=False))
    edits = Sdf.Layer.FindOrOpen(str(out / "edits.usda"))
    spec = Sdf.CreatePrimInLayer(edits, "/Building/Wall_0000")
    spec.specifier = Sdf.SpecifierOver
    spec.variantSelections["style"] = "rusticated"
    edits.Save()
    before = (out / "edits.usda").read_bytes()
    build(SMALL_HOUSE, out, options=BuildOptions(preview=False))
    assert (out / "edits.usda").read_bytes() == before
    stage = Usd.Stage.Open(str(out / "building.usda"))
    wall = stage.GetPrimAtPath("/Building/Wall_0000")
    assert wall.GetVariantSets().GetVariantSelection("style") == "rusticated"


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("fails_at", ["writing the stage", "publishing"])
def test_a_regeneration_that_fails_leaves_the_building_as_it_was(tmp_path, monkeypatch, fails_at):
    import bb_usd.pipeline as pipeline

    out = tmp_path / "house"
    options = BuildOptions(bake_all=False, preview=False)
    build(SMALL_HOUSE, out, options=options)
    before = _tree(out)
    if fails_at == "writing the stage":

        def broken(tmp, *args, **kwargs):
            (tmp / "layout.usda").write_text("#usda 1.0\n")  # half a building in the temporary folder
            raise RuntimeError("killed mid-write")

        monkeypatch.setattr(pipeline, "write_stage", broken)
    else:
        real_replace = pipeline.os.replace

        def broken(src, dst):
            if Path(dst) == out and ".tmp-" in Path(src).name:
                raise OSError("disk gone while publishing")
            real_replace(src, dst)

        monkeypatch.setattr(pipeline.os, "replace", broken)
    with pytest.raises((RuntimeError, OSError)):
        build(SMALL_HOUSE, out, options=options)
    monkeypatch.undo()
    assert _tree(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["house"]  # no temporary or swapped-out folder


@pytest.mark.parametrize("option", ["storeys", "height"])
def test_storeys_and_height_rescale_a_user_layout_as_it_is_built(tmp_path, option):
    """`build --storeys 4` (a house: a 3.58 m ground storey and three of 2.88 m) and `--height 9`
    rescale the user's metres before anything is built."""
    options = BuildOptions(
        preview=False, bake_all=False, **({"storeys": 4} if option == "storeys" else {"height_m": 9.0})
    )
    build(SMALL_HOUSE, tmp_path / "house", options=options)
    components = json.loads((tmp_path / "house" / "layout.json").read_text())["components"]

    def extent(cs):
        return max(c["center_m"][2] + c["size_m"][2] / 2 for c in cs) - min(
            c["center_m"][2] - c["size_m"][2] / 2 for c in cs
        )

    if option == "storeys":
        assert extent([c for c in components if c["category"] == "wall"]) == pytest.approx(3.58 + 3 * 2.88, abs=0.01)
    else:
        assert extent(components) == pytest.approx(9.0, abs=0.01)


def test_no_payload_authors_an_empty_mesh(house):
    """A part its size leaves without faces (a one-pane window's muntins) is a Scope that keeps
    its path, not a Mesh with no points and a false extent at the origin (nor a typeless prim,
    which validators fail)."""
    empty, scopes = [], 0
    for path in sorted((house / "geometry").rglob("*.usdc")):
        stage = Usd.Stage.Open(str(path))  # held: its prims die with it
        for prim in stage.GetPrimAtPath("/Geom").GetChildren():
            if prim.IsA(UsdGeom.Mesh):
                mesh = UsdGeom.Mesh(prim)
                if not mesh.GetPointsAttr().Get() or not mesh.GetFaceVertexCountsAttr().Get():
                    empty.append(f"{path.parent.name}/{path.name}:{prim.GetName()}")
            else:
                assert prim.GetTypeName() == "Scope", prim.GetPath()
                scopes += 1
    assert not empty and scopes > 0  # the small house has one-pane windows
