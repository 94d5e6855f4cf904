"""A generated building imported into real Blender (the `bpy` wheel, see interop_blender.py),
checked against what Pixar's USD composes from the same files: one object per mesh, world bounds,
the selected and the edited style variant, materials. Each check runs twice: with our schema
plugin on Blender's PXR_PLUGINPATH_NAME, and without it (our types fall back to Xform), because a
tool without the plugin must still see the transforms and the meshes."""

import os
import shutil

import numpy as np
import pytest
from interop_blender import blender_import
from pxr import Sdf, Usd, UsdGeom, UsdShade

from bb_usd.usd.purposes import is_drawn
from bb_usd.usd.schemas import plugin_folder

pytestmark = [pytest.mark.interop, pytest.mark.slow]

MM = 1e-3


def usd_meshes(usda, styles: dict[str, str] | None = None) -> dict[str, dict]:
    """Every non-empty drawn Mesh prim of the composed stage (render purpose: Blender leaves the
    proxy boxes out by default), payloads loaded -> its point count, world bbox and bound
    materials; `styles` (component path -> style) switches variants in memory."""
    stage = Usd.Stage.Open(str(usda))
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        for path, style in (styles or {}).items():
            stage.GetPrimAtPath(path).GetVariantSet("style").SetVariantSelection(style)
    meshes = {}
    for prim in stage.Traverse():
        points = prim.GetAttribute("points").Get() if prim.IsA(UsdGeom.Mesh) and is_drawn(prim) else None
        if not points:
            continue
        matrix = np.array(UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default()))
        world = np.array(points) @ matrix[:3, :3] + matrix[3, :3]  # Gf: row vectors
        bound = [prim, *(c for c in prim.GetChildren() if c.IsA(UsdGeom.Subset))]
        meshes[str(prim.GetPath())] = {
            "vertices": len(points),
            "bbox": [world.min(axis=0), world.max(axis=0)],
            "materials": sorted(
                {UsdShade.MaterialBindingAPI(p).ComputeBoundMaterial()[0].GetPath().name for p in bound}
            ),
        }
    return meshes


def diffuse_colours(usda) -> dict[str, tuple]:
    stage = Usd.Stage.Open(str(usda), Usd.Stage.LoadNone)
    looks = stage.GetDefaultPrim().GetChild("Looks")
    return {
        m.GetName(): tuple(UsdShade.Material(m).ComputeSurfaceSource()[0].GetInput("diffuseColor").Get())
        for m in looks.GetChildren()
    }


def signature(meshes: dict, component: str) -> list[tuple[str, int]]:
    """A component's own geometry: its Geom's meshes, by name, with their vertex counts."""
    geom = f"{component}/Geom/"
    return sorted((path[len(geom) :], m["vertices"]) for path, m in meshes.items() if path.startswith(geom))


def blender_meshes(scene) -> dict[str, dict]:
    by_path = {m["path"]: m for m in scene["meshes"]}
    assert len(by_path) == len(scene["meshes"]), "two Blender objects map to one prim path"
    return by_path


@pytest.fixture(scope="module")
def building(generated_house):
    return generated_house


@pytest.fixture(scope="module")
def switch(building):
    """(component, selected style, another style whose geometry differs): the first window."""
    stage = Usd.Stage.Open(str(building / "building.usda"), Usd.Stage.LoadNone)
    window = next(
        p
        for p in stage.Traverse()
        if p.GetTypeName() == "BBComponent" and p.GetAttribute("bb:category").Get() == "window"
    )
    path, styles = str(window.GetPath()), window.GetVariantSet("style")
    selected = styles.GetVariantSelection()
    shown = signature(usd_meshes(building / "building.usda"), path)
    other = next(
        s
        for s in styles.GetVariantNames()
        if signature(usd_meshes(building / "building.usda", {path: s}), path) != shown
    )
    return path, selected, other


@pytest.fixture(scope="module")
def edited(bb_usd, building, switch, tmp_path_factory):
    """A copy of the building with `bb-usd edit --set <window>.style=<other>`."""
    out = shutil.copytree(building, tmp_path_factory.mktemp("blender-edited") / "house")
    component, _, other = switch
    done = bb_usd("edit", out, "--set", f"{Sdf.Path(component).name}.style={other}")
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module", params=["plugin", "fallback"])
def blender_env(request):
    env = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    if request.param == "plugin":
        env["PXR_PLUGINPATH_NAME"] = plugin_folder()
    return request.param, env


@pytest.fixture(scope="module")
def scene(building, blender_env):
    return blender_import(building / "building.usda", blender_env[1])


@pytest.fixture(scope="module")
def edited_scene(edited, blender_env):
    return blender_import(edited / "building.usda", blender_env[1])


def test_blender_sees_our_schema_exactly_when_the_plugin_is_on_its_path(scene, blender_env):
    with_plugin = blender_env[0] == "plugin"
    assert scene["blender"] == "5.0.1"
    assert scene["plugin_registered"] is with_plugin
    assert scene["building_type"] == ("BBBuilding" if with_plugin else "Xform")


def test_one_blender_mesh_per_non_empty_mesh_prim_with_its_vertices(building, scene):
    ours = usd_meshes(building / "building.usda")
    theirs = blender_meshes(scene)
    assert len(ours) > 20
    assert sorted(theirs) == sorted(ours)
    assert {p: m["vertices"] for p, m in theirs.items()} == {p: m["vertices"] for p, m in ours.items()}


def test_world_bounding_boxes_agree_within_a_millimetre(building, scene):
    """Metres and Z up survive: Blender applies no unit scale and no axis swap."""
    ours = usd_meshes(building / "building.usda")
    theirs = blender_meshes(scene)
    deviation = max(np.abs(np.array(theirs[p]["bbox"]) - np.array(m["bbox"])).max() for p, m in ours.items())
    assert deviation < MM


def test_the_selected_style_variant_is_the_one_shown(building, scene, switch):
    component, selected, other = switch
    theirs = signature(blender_meshes(scene), component)
    assert theirs == signature(usd_meshes(building / "building.usda", {component: selected}), component)
    assert theirs != signature(usd_meshes(building / "building.usda", {component: other}), component)


def test_a_style_switched_in_edits_usda_is_shown(building, edited, edited_scene, switch):
    component, _, other = switch
    edits = Sdf.Layer.FindOrOpen(str(edited / "edits.usda"))  # held: a spec dies with its layer
    assert edits.GetPrimAtPath(component).variantSelections["style"] == other
    ours = usd_meshes(edited / "building.usda")
    theirs = blender_meshes(edited_scene)
    assert signature(theirs, component) == signature(
        usd_meshes(building / "building.usda", {component: other}), component
    )
    assert {p: m["vertices"] for p, m in theirs.items()} == {p: m["vertices"] for p, m in ours.items()}
    assert max(np.abs(np.array(theirs[p]["bbox"]) - np.array(m["bbox"])).max() for p, m in ours.items()) < MM


def test_each_mesh_has_its_bound_material_with_its_diffuse_colour(building, scene):
    ours = usd_meshes(building / "building.usda")
    theirs = blender_meshes(scene)
    assert {p: m["materials"] for p, m in theirs.items()} == {p: m["materials"] for p, m in ours.items()}
    colours = diffuse_colours(building / "building.usda")
    assert set(scene["materials"]) == set(colours)
    for name, colour in colours.items():
        assert scene["materials"][name]["base_color"] == pytest.approx(colour, abs=1e-6), name


def test_every_mesh_arrives_with_its_uv_maps_st_in_metres(scene):
    """primvars:st and st1 (the asset's own layout) become UV maps on every mesh object, st at
    one UV unit per metre."""
    meshes = list(blender_meshes(scene).values())
    layers = sorted({str(m["uv_layers"]) for m in meshes})
    assert meshes and all(sorted(m["uv_layers"]) == ["st", "st1"] for m in meshes), layers
    assert all(m["uv_over_area"] == pytest.approx(1.0, rel=1e-3) for m in meshes)
