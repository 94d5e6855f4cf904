"""The embedding planner: MiniLM zero-shot, coherent per building, position-aware, deterministic."""

import pytest

from bb_usd.layout import Box, Generator, RuleLayout
from bb_usd.layout_sources import procedural_layout
from bb_usd.options import BuildOptions
from bb_usd.planners import check_styles, get_planner
from bb_usd.planners.phrases import has_content, split_phrases
from bb_usd.rules import build_rule_layout

OFFICE = "a modern glass office tower with metal window frames"


@pytest.fixture(scope="module")
def planner():
    return get_planner("embedding")


@pytest.fixture(scope="module")
def office():
    return procedural_layout(OFFICE, 0, BuildOptions())


def test_the_default_planner_is_embedding(planner):
    assert get_planner().name == "embedding" == planner.name


def test_a_glass_office_gets_glass_curtain_walls_and_metal_glazed_windows(planner, office):
    styled = planner.plan(OFFICE, office)
    check_styles(styled)
    by_category = {}
    for comp in styled.components:
        by_category.setdefault(comp.category, set()).add((comp.style.family, comp.style.material))
        assert comp.style.source == "embedding" and comp.style.rationale
    assert by_category["wall"] == {("curtain", "glass")}
    ((window_style, window_material),) = by_category["window"]
    assert window_style == "curtain" and window_material in ("aluminium", "steel")
    window = next(c for c in styled.components if c.category == "window")
    assert "metal window frames" in window.style.rationale


def test_planning_is_deterministic(planner, office):
    assert planner.plan(OFFICE, office) == planner.plan(OFFICE, office)


def test_one_palette_per_category_when_the_prompt_does_not_split_it(planner, office):
    styled = planner.plan("a red brick townhouse with sash windows", office)
    for category in ("wall", "window"):
        assert len({c.style.model_dump_json() for c in styled.components if c.category == category}) == 1
    assert {c.style.material for c in styled.components if c.category == "wall"} == {"brick_red"}


def user_layout(boxes: list[Box], storeys: int) -> RuleLayout:
    return build_rule_layout(boxes, prompt="", seed=0, generator=Generator(source="user"), storeys=storeys)


def storey_walls() -> RuleLayout:
    """Two storeys of 3 m, each with its own wall box and a window: the ground storey's
    facade and the upper one's can differ."""
    boxes = [
        Box(category="wall", center=(0, 0, 1.5), size=(8, 0.3, 3)),
        Box(category="wall", center=(0, 0, 4.5), size=(8, 0.3, 3)),
        Box(category="window", center=(0, 0, 1.6), size=(1.2, 0.3, 1.4)),
        Box(category="window", center=(0, 0, 4.6), size=(1.2, 0.3, 1.4)),
        Box(category="roof", center=(0, 2, 6.5), size=(8, 4, 1)),
    ]
    return user_layout(boxes, storeys=2)


def test_position_aware_glass_ground_floor_brick_above(planner):
    styled = planner.plan("a shop with a glass ground floor, red brick above", storey_walls())
    ground, upper = (c for c in styled.components if c.category == "wall")
    assert ground.style.material == "glass" and "ground floor" in ground.style.rationale
    assert upper.style.material == "brick_red" and "above" in upper.style.rationale


def test_a_named_value_is_taken_as_said(planner):
    styled = planner.plan("a house with arched windows and a slate roof", storey_walls())
    windows = [c for c in styled.components if c.category == "window"]
    assert {c.style.family for c in windows} == {"arched"}
    roof = next(c for c in styled.components if c.category == "roof")
    assert roof.style.material == "slate" and "named in" in roof.style.rationale


@pytest.mark.parametrize(
    "prompt",
    [
        "a three-storey red brick townhouse with a gable roof and two balconies",
        "a two-storey Victorian house with a porch, a chimney and a slate hip roof",
        "an Edwardian terraced house",
    ],
)
def test_a_bay_is_never_a_nearest_description_pick_only_a_named_one(planner, prompt):
    styled = planner.plan(prompt, storey_walls())
    assert "bay" not in {c.style.family for c in styled.components if c.category == "window"}
    named = planner.plan(prompt + " with bay windows", storey_walls())
    assert {c.style.family for c in named.components if c.category == "window"} == {"bay"}


@pytest.mark.parametrize(
    "text, expected",
    [
        (
            "a modern glass office tower with metal window frames",
            [("a modern glass office tower", set(), None), ("metal window frames", {"window"}, None)],
        ),
        ("glass ground floor, brick above", [("glass ground floor", set(), "ground"), ("brick above", set(), "upper")]),
        (
            "Villa | 2 floors | hipped roof",
            [("Villa", set(), None), ("2 floors", set(), None), ("hipped roof", {"roof"}, None)],
        ),
    ],
)
def test_phrases_name_their_categories_and_storey(text, expected):
    assert [(p.text, set(p.categories), p.zone) for p in split_phrases(text)] == expected


def test_a_phrase_that_only_names_a_category_has_no_content():
    assert not has_content(split_phrases("two chimneys")[0])
    assert has_content(split_phrases("bay windows")[0])


# --- Edit instructions in words --------------------------------------------------------------------


def three_storeys() -> RuleLayout:
    """Front (-y) and back (+y) walls over three 3 m storeys, a window per storey on the front,
    one on the back, a roof and a chimney."""
    boxes = [
        Box(category="wall", center=(0, -3, 4.5), size=(8, 0.3, 9)),
        Box(category="wall", center=(0, 3, 4.5), size=(8, 0.3, 9)),
        Box(category="window", center=(-2, -3, 1.6), size=(1.2, 0.3, 1.4)),
        Box(category="window", center=(-2, -3, 4.6), size=(1.2, 0.3, 1.4)),
        Box(category="window", center=(-2, -3, 7.6), size=(1.2, 0.3, 1.4)),
        Box(category="window", center=(2, 3, 1.6), size=(1.2, 0.3, 1.4)),
        Box(category="roof", center=(0, 0, 9.5), size=(8, 6.3, 1)),
        Box(category="chimney", center=(2, 0, 10.5), size=(0.7, 0.7, 1.2)),
    ]
    return user_layout(boxes, storeys=3)


def test_words_become_set_and_remove_operations_for_the_storey_they_name(planner):
    reading = planner.instruct("make the ground-floor windows arched and remove the chimney", three_storeys())
    assert [op.model_dump() for op in reading.ops] == [
        {"op": "set", "target": "Window_0002", "key": "style", "value": "arched"},
        {"op": "set", "target": "Window_0005", "key": "style", "value": "arched"},
        {"op": "remove", "target": "Chimney_0007"},
    ]
    assert reading.unmapped == []


def test_a_side_limits_the_components(planner):
    reading = planner.instruct("clad the front wall in red brick", three_storeys())
    assert [(op.target, op.key, op.value) for op in reading.ops] == [("Wall_0000", "material", "brick_red")]
    upper = planner.instruct("use sliding windows on the upper floors", three_storeys())
    assert {op.target for op in upper.ops} == {"Window_0003", "Window_0004"}


def test_adding_a_window_in_words_finds_a_free_spot_on_the_named_side(planner):
    layout = three_storeys()
    (op,) = planner.instruct("add a window to the back wall", layout).ops
    assert op.op == "add" and op.category == "window" and op.on == "Wall_0001"
    assert 0 <= op.uv[0] <= 1 and op.uv[1] < 1 / 3  # on the ground storey
    assert op.uv[0] != pytest.approx(0.75)  # not on top of Window_0005


def test_what_cannot_be_mapped_is_said(planner):
    reading = planner.instruct("make it prettier and remove the pool and make the walls", three_storeys())
    assert reading.ops == []
    assert reading.unmapped == [
        "'make it prettier': names no component category, storey or side",
        "'remove the pool': names no component category, storey or side",
        "'make the walls': names no wall style or material",
    ]
