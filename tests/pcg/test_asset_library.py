"""The asset library (asset_prims/): depth, metadata, regeneration, and assets that fail to load."""

import shutil
from importlib import resources
from pathlib import Path

import pytest
from pxr import Sdf, Usd, UsdGeom, UsdShade, Vt

from bb_usd.assets.library import STRETCH_RULES, AssetLibrary, load_library
from bb_usd.authoring.library import write_library
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES
from bb_usd.pcg.parts import build_parts
from bb_usd.pcg.placement import ComponentInputs

SHIPPED = Path(str(resources.files("bb_usd.asset_prims")))
RICH = {"wall", "window", "door", "roof"}


def test_every_category_has_enough_styles_and_material_variants():
    library = load_library()
    for category in CATEGORIES:
        assert len(library.styles(category)) >= (6 if category in RICH else 3), category
        assert len(library.materials(category)) >= 4, category


def test_every_asset_is_a_browsable_usd_file_with_its_metadata_and_sub_component_meshes():
    library = load_library()
    for category in CATEGORIES:
        for style in library.styles(category):
            stage = Usd.Stage.Open(str(style.path))
            root = stage.GetDefaultPrim()
            info = Usd.ModelAPI(root).GetAssetInfo()
            assert info["name"] == style.asset_id and info["identifier"].path and info["version"]
            assert Usd.ModelAPI(root).GetKind() == "component"
            assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0 and UsdGeom.GetStageUpAxis(stage) == "Z"
            assert style.description and style.tags and all(s > 0 for s in style.size_ratio)
            assert set(style.stretch.values()) <= set(STRETCH_RULES)
            for name in style.subcomponents:  # tiles too: built at the natural size
                mesh = UsdGeom.Mesh(root.GetChild(name))
                assert mesh and len(mesh.GetPointsAttr().Get()) > 0, f"{style.path}: {name}"
            variants = root.GetVariantSets().GetVariantSet("material")
            assert tuple(variants.GetVariantNames()) == tuple(sorted(style.materials))
            assert variants.GetVariantSelection() == style.default_material
            stage.SetEditTarget(stage.GetSessionLayer())  # selections below stay out of the file
            for material in style.materials:  # each look binds and resolves to a UsdPreviewSurface
                variants.SetVariantSelection(material)
                for name in style.subcomponents:
                    bound, _ = UsdShade.MaterialBindingAPI(root.GetChild(name)).ComputeBoundMaterial()
                    want = style.fixed_materials.get(name, material)
                    assert bound and bound.GetPrim().GetName() == want and bound.ComputeSurfaceSource()[0]


@pytest.mark.parametrize(
    "category,parts",
    [
        ("window", {"frame", "glass", "muntins"}),
        ("door", {"frame"}),
        ("pillar", {"base", "shaft", "capital"}),
        ("stair", {"steps"}),
        ("railing", set()),
        ("roof", set()),
    ],
)
def test_structured_categories_have_their_sub_components(category, parts):
    for style in load_library().styles(category):
        if style.projection_m:  # a bay: frame, glass and its own roof
            assert set(style.subcomponents) == {"frame", "glass", "roof"}
            continue
        assert parts <= set(style.subcomponents), style.name
        assert len(style.subcomponents) >= (1 if category in ("stair", "roof") else 2)


def test_windows_muntins_and_railing_posts_are_tiles_and_frames_are_fixed_border():
    library = load_library()
    for style in library.styles("window"):
        frame = "profile" if style.name == "round" else "fixed-border"  # its circle is drawn at each size
        assert style.stretch["frame"] == frame
        assert style.stretch.get("muntins") == ("tile" if style.name != "bay" else None)  # a bay has none
    curved = {(c, s.name) for c in ("window", "door") for s in library.styles(c) if "profile" in s.stretch.values()}
    assert curved == {("window", "arched"), ("window", "round"), ("door", "arched")}
    assert library.style("railing", "bars").stretch["posts"] == "tile"
    assert library.style("pipe", "downpipe").stretch["elbows"] == "fixed-border"


def test_the_checked_in_library_is_what_the_generator_writes(tmp_path):
    write_library(tmp_path)
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*.usda"))
    shipped = sorted(p.relative_to(SHIPPED) for p in SHIPPED.rglob("*.usda"))
    assert written == shipped
    for relative in written:
        assert (tmp_path / relative).read_text() == (SHIPPED / relative).read_text(), str(relative)


@pytest.fixture
def library_copy(tmp_path) -> Path:
    folder = tmp_path / "asset_prims"
    shutil.copytree(SHIPPED, folder)
    return folder


def test_an_asset_that_is_not_usd_names_the_file(library_copy):
    (library_copy / "window" / "casement.usda").write_text("#usda 1.0\nthis is not usd (\n")
    with pytest.raises(InputError, match=r"window/casement\.usda: cannot open asset layer"):
        AssetLibrary(library_copy)


def edit_metadata(path: Path, change) -> None:
    """Rewrite an asset file's `bb` customData through `change(dict)`."""
    layer = Sdf.Layer.FindOrOpen(str(path))
    prim = layer.GetPrimAtPath(f"/{layer.defaultPrim}")
    data = dict(prim.customData["bb"])
    change(data)
    prim.SetInfo("customData", {"bb": data})
    layer.Save()


def test_an_asset_without_its_metadata_names_the_file_and_the_key(library_copy):
    edit_metadata(library_copy / "door" / "panel.usda", lambda data: data.pop("stretch"))
    with pytest.raises(InputError, match=r"door/panel\.usda: asset metadata lacks 'stretch'"):
        AssetLibrary(library_copy)


def test_an_unknown_stretch_rule_names_the_file_and_the_part(library_copy):
    edit_metadata(
        library_copy / "roof" / "gable.usda",
        lambda data: data.update(stretch={**dict(data["stretch"]), "ridge": "melt"}),
    )
    with pytest.raises(InputError, match=r"roof/gable\.usda: sub-component 'ridge' has unknown stretch rule 'melt'"):
        AssetLibrary(library_copy)


@pytest.mark.parametrize("mount", ["gazebo", "roof:thatched"])
def test_a_mount_on_no_category_or_style_names_the_file(library_copy, mount):
    edit_metadata(library_copy / "accessory" / "dormer.usda", lambda data: data.update(mounts=Vt.StringArray([mount])))
    with pytest.raises(InputError, match=rf"accessory/dormer\.usda: mount '{mount}' names no category or style"):
        AssetLibrary(library_copy)


def _inputs(category, style):
    return ComponentInputs(category, 0, tuple(style.size_ratio), (0.0, 0.0, 0.0))


def test_a_missing_or_broken_sub_component_mesh_names_the_asset_and_the_part(library_copy):
    path = library_copy / "window" / "casement.usda"
    layer = Sdf.Layer.FindOrOpen(str(path))
    del layer.GetPrimAtPath("/casement").nameChildren["glass"]
    layer.Save()
    path = library_copy / "pillar" / "doric.usda"
    stage = Usd.Stage.Open(str(path))
    shaft = UsdGeom.Mesh(stage.GetPrimAtPath("/doric/shaft"))
    shaft.GetFaceVertexIndicesAttr().Set(list(shaft.GetFaceVertexIndicesAttr().Get())[3:])
    shaft.GetFaceVertexCountsAttr().Set(list(shaft.GetFaceVertexCountsAttr().Get())[1:])
    stage.GetRootLayer().Save()

    library = AssetLibrary(library_copy)
    casement = library.style("window", "casement")
    with pytest.raises(InputError, match=r"window/casement\.usda: sub-component 'glass' has no Mesh prim"):
        build_parts(casement, _inputs("window", casement))
    doric = library.style("pillar", "doric")
    with pytest.raises(InputError, match=r"pillar/doric\.usda: sub-component 'shaft'.*not a closed manifold mesh"):
        build_parts(doric, _inputs("pillar", doric))
