"""Every look carries a texture slot wired to the meshes' metre UVs: a UsdUVTexture reading `st`
through a UsdPrimvarReader_float2, left out of the surface until an artist fills it."""

import shutil

import pytest
from pxr import Gf, Sdf, Usd, UsdShade

from bb_usd.usd.stage import EDITS_FILE


@pytest.fixture
def house(small_house_lean, tmp_path):
    return shutil.copytree(small_house_lean, tmp_path / "house")


def looks(stage: Usd.Stage) -> list[UsdShade.Material]:
    return [UsdShade.Material(p) for p in stage.GetPrimAtPath("/Building/Looks").GetChildren()]


def test_every_look_has_a_texture_slot_reading_st_with_its_colour_as_fallback(small_house_lean):
    stage = Usd.Stage.Open(str(small_house_lean / "building.usda"), Usd.Stage.LoadNone)
    materials = looks(stage)
    assert len(materials) > 10
    for material in materials:
        surface = material.ComputeSurfaceSource()[0]
        texture = UsdShade.Shader(material.GetPrim().GetChild("diffuse_texture"))
        assert texture.GetIdAttr().Get() == "UsdUVTexture"
        (source,) = texture.GetInput("st").GetConnectedSources()[0]
        reader = UsdShade.Shader(source.source.GetPrim())
        assert reader.GetIdAttr().Get() == "UsdPrimvarReader_float2" and reader.GetInput("varname").Get() == "st"
        assert [texture.GetInput(w).Get() for w in ("wrapS", "wrapT")] == ["repeat", "repeat"]
        colour = surface.GetInput("diffuseColor").Get()
        assert texture.GetInput("fallback").Get() == Gf.Vec4f(*colour, 1.0)
        assert not surface.GetInput("diffuseColor").HasConnectedSource()  # unset: the colour draws


def test_an_artist_fills_the_slot_with_two_opinions_in_edits_usda(house):
    look = "/Building/Looks/brick_red"
    stage = Usd.Stage.Open(str(house / "building.usda"), Usd.Stage.LoadNone)
    edits = Sdf.Layer.FindOrOpen(str(house / EDITS_FILE))
    stage.SetEditTarget(stage.GetEditTargetForLocalLayer(edits))
    surface = UsdShade.Shader(stage.GetPrimAtPath(f"{look}/PreviewSurface"))
    texture = UsdShade.Shader(stage.GetPrimAtPath(f"{look}/diffuse_texture"))
    surface.GetInput("diffuseColor").ConnectToSource(texture.GetOutput("rgb"))
    texture.GetInput("file").Set("./textures/brick.png")
    edits.Save()
    assert "diffuse_texture" in edits.ExportToString() and "brick.png" in edits.ExportToString()
    composed = Usd.Stage.Open(str(house / "building.usda"), Usd.Stage.LoadNone)
    surface = UsdShade.Material(composed.GetPrimAtPath(look)).ComputeSurfaceSource()[0]
    (source,) = surface.GetInput("diffuseColor").GetConnectedSources()[0]
    assert source.source.GetPath() == Sdf.Path(f"{look}/diffuse_texture") and source.sourceName == "rgb"
    assert UsdShade.Shader(source.source.GetPrim()).GetInput("file").Get().path == "./textures/brick.png"
