"""The built-stage eval's faithfulness: the roof kind is read from the built roofs' style, the
other attributes from the built boxes."""

from bb_usd.built_eval import built_faithfulness
from bb_usd.layout import RuleLayout, Style
from bb_usd.prompt import parse_prompt

from planner_helpers import small_house


def roofed(layout: RuleLayout, family: str) -> RuleLayout:
    return layout.model_copy(
        update={
            "components": [
                c.model_copy(update={"style": Style(family=family, material="slate")}) if c.category == "roof" else c
                for c in layout.components
            ]
        }
    )


def test_the_roof_kind_is_the_built_roofs_style_family():
    house = small_house()
    assert any(c.category == "roof" for c in house.components)
    pairs = [
        (parse_prompt("a cottage with a gable roof"), roofed(house, "gable")),
        (parse_prompt("a cottage with a flat roof"), roofed(house, "gable")),
        (parse_prompt("a hip-roofed cottage"), roofed(house, "hip")),
        (parse_prompt("a cottage"), roofed(house, "flat")),
    ]  # states no roof: not counted
    checks = built_faithfulness(pairs)
    assert checks["roof_kind_built"] == {"share": 2 / 3, "prompts": 3}
    assert checks["roof_present"] == {"share": 1.0, "prompts": 3}


def test_a_building_without_a_roof_misses_the_stated_kind():
    house = small_house()
    bare = house.model_copy(update={"components": [c for c in house.components if c.category != "roof"]})
    checks = built_faithfulness([(parse_prompt("a shed-roofed barn"), bare)])
    assert checks["roof_kind_built"] == {"share": 0.0, "prompts": 1}
