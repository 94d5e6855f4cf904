"""Templates come from the asset library only: a new asset file extends them and every planner."""

import shutil
from importlib import resources
from pathlib import Path

import pytest

from bb_usd.assets.library import AssetLibrary, load_library
from bb_usd.assets.templates import build_template, templates
from bb_usd.authoring.library import StyleEntry, write_style_asset
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, Generator, RuleLayout
from bb_usd.planners.chat_schema import palette_keys, style_schema
from bb_usd.planners.embedding import EmbeddingPlanner

from planner_helpers import accessorised_layout


def test_every_category_has_a_template_from_the_library():
    library = load_library()
    for category in CATEGORIES:
        template = templates()[category]
        styles = library.styles(category)
        assert template.style_names == tuple(s.name for s in styles)
        assert template.material_names == library.materials(category)
        for style in styles:
            assert template.subcomponents[style.name] == style.subcomponents
            assert template.style_default_material[style.name] == style.default_material
            assert template.style_default_material[style.name] in template.style_materials[style.name]
        assert all(v.description for v in (*template.styles, *template.materials))


def test_a_value_outside_the_template_is_a_one_line_error_listing_the_allowed():
    with pytest.raises(
        InputError,
        match=r"^Wall_0001\.style: 'gothic' is not a wall style "
        r"\(allowed: curtain, industrial, panelled, plain, rusticated, timber_frame\)$",
    ):
        templates()["wall"].check("style", "gothic", "Wall_0001.style")
    with pytest.raises(InputError, match=r"'colour' is not a wall attribute \(attributes: style, material\)"):
        templates()["wall"].allowed("colour")


@pytest.fixture(scope="module")
def extended_library(tmp_path_factory) -> AssetLibrary:
    """The shipped library plus one wall style written by the asset generator."""
    folder = tmp_path_factory.mktemp("assets") / "asset_prims"
    shutil.copytree(Path(str(resources.files("bb_usd.asset_prims"))), folder)
    write_style_asset(
        folder,
        "wall",
        ("glass", "concrete"),
        "glass",
        StyleEntry("glass_block", "a wall of translucent glass blocks laid like bricks", ("modern",), (6.0, 0.2, 3.0)),
    )
    return AssetLibrary(folder)


def test_a_new_asset_file_extends_the_templates_the_llm_schema_and_the_embedding_planner(extended_library):
    vocabulary = {c: build_template(extended_library, c) for c in CATEGORIES}
    assert "glass_block" in vocabulary["wall"].style_names
    schema = style_schema({"wall": ("wall", vocabulary["wall"].styles)}, vocabulary)
    assert "glass_block" in schema["properties"]["wall"]["properties"]["family"]["enum"]

    wall = {"id": "Wall_0000", "category": "wall", "center_m": (0, 0, 1.5), "size_m": (0.3, 6, 3)}
    layout = RuleLayout(scale_m=6, generator=Generator(source="user"), components=[wall])
    styled = EmbeddingPlanner(vocabulary).plan("a pavilion of translucent glass blocks", layout)
    assert styled.components[0].style.family == "glass_block"


def test_an_accessory_takes_a_style_that_stands_on_what_it_is_attached_to():
    accessory = templates()["accessory"]
    assert [v.name for v in accessory.styles_on("wall")] == ["lamp", "sign"]
    assert [v.name for v in accessory.styles_on("roof")] == ["antenna", "dormer", "rooftop_unit"]
    assert [v.name for v in accessory.styles_on("roof", "gable")] == ["antenna", "dormer", "rooftop_unit"]
    assert [v.name for v in accessory.styles_on("roof", "flat")] == ["antenna", "rooftop_unit"]
    assert templates()["window"].styles_on("wall") == templates()["window"].styles
    library = load_library()
    assert library.retrieve("accessory", None, (1.5, 1.5, 1.5)).name == "dormer"  # the nearest ratio
    assert library.retrieve("accessory", None, (1.5, 1.5, 1.5), "wall").name in ("lamp", "sign")

    layout = accessorised_layout()
    styled = {c.id: c.style.family for c in EmbeddingPlanner().plan("a cottage with dormers", layout).components}
    assert styled["Accessory_0003"] == "dormer" and styled["Accessory_0002"] in ("lamp", "sign")

    keys = palette_keys(layout, templates())
    assert list(keys) == ["wall", "roof", "accessory on wall", "accessory on roof"]
    schema = style_schema(keys, templates())
    assert schema["properties"]["accessory on wall"]["properties"]["family"]["enum"] == ["lamp", "sign"]
    assert schema["properties"]["accessory on roof"]["properties"]["family"]["enum"] == [
        "antenna",
        "dormer",
        "rooftop_unit",
    ]


@pytest.mark.parametrize(
    "prompt, roof, accessory",
    [
        ("a cottage with dormers and a gable roof", "gable", "dormer"),
        ("a cottage with dormers and a flat roof", "flat", ("antenna", "rooftop_unit")),
    ],
)
def test_a_dormer_stands_only_on_a_pitched_roof(prompt, roof, accessory):
    styled = {c.id: c.style.family for c in EmbeddingPlanner().plan(prompt, accessorised_layout()).components}
    assert styled["Roof_0001"] == roof
    assert styled["Accessory_0003"] in accessory
