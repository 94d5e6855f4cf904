"""The prompt-attribute parser: phrasing variants, negations, traps, and the round trip over
every description the grammar writes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bb_usd.dataset.grammar import generate_building, sample_spec
from bb_usd.prompt import PromptAttributes, parse_prompt


@pytest.mark.parametrize(
    "text, expected",
    [
        (
            "a three-storey red brick townhouse with a gable roof and two balconies",
            dict(storeys=3, wall_material="brick_red", function="townhouse", roof="gable", balconies=2),
        ),
        ("3 storey office tower, flat roof", dict(storeys=3, function="office", roof="flat")),
        ("A house of five stories", dict(storeys=5, function="house")),
        ("two-floor villa", dict(storeys=2, function="villa")),
        ("a 12-storey skyscraper", dict(storeys=12, function="office")),
        ("single-storey bungalow", dict(storeys=1, function="house")),
        ("a low bungalow with a gable roof", dict(storeys=1, function="house", roof="gable")),
        ("a two-storey bungalow", dict(storeys=2, function="house")),
        ("ten storeys tall apartment block", dict(storeys=10, function="apartment")),
        ("cottage with a pitched roof", dict(function="house", roof="gable")),
        ("a flat-roofed school", dict(function="school", roof="flat")),
        ("a domed church", dict(function="church", roof="dome")),
        ("temple crowned by a cupola", dict(function="church", roof="dome")),
        ("a hipped roof", dict(roof="hip")),
        ("a lean-to roof over the workshop", dict(roof="shed", function="warehouse")),
        ("mansard-roofed block of flats", dict(roof="mansard", function="apartment")),
        ("pyramidal roof on a garden pavilion", dict(roof="pyramid", function="pavilion")),
        ("corner store", dict(function="shop")),
        ("an old factory", dict(function="warehouse")),
        ("a row house", dict(function="townhouse")),
        ("terraced house", dict(function="townhouse")),
        ("a stone chapel", dict(function="church", wall_material="stone")),
        ("a timber cabin", dict(function="house", wall_material="timber")),
        ("a wooden house", dict(function="house", wall_material="timber")),
        ("a yellow brick school", dict(function="school", wall_material="brick_yellow")),
        ("concrete apartment block with glass railings", dict(function="apartment", wall_material="concrete")),
        ("glass office building", dict(function="office", wall_material="glass")),
        ("a metal-clad warehouse", dict(function="warehouse", wall_material="metal_panel")),
        ("rendered villa", dict(function="villa", wall_material="stucco")),
        ("a seaside villa with a balcony and white walls", dict(function="villa", wall_material="stucco", balconies=1)),
        ("a cream-walled cottage", dict(function="house", wall_material="stucco")),
        ("a small white fisherman's cottage", dict(function="house", wall_material="stucco")),
        ("a white glass tower", dict(wall_material="glass")),
        ("a red brick house with white windows", dict(function="house", wall_material="brick_red")),
        ("house with stone steps", dict(function="house", has_stair=True)),
        ("a house with two brick chimneys", dict(function="house", chimneys=2)),
        ("a house with a copper dome", dict(function="house", roof="dome")),
        ("no balconies, without a chimney", dict(balconies=0, chimneys=0)),
        ("a pair of balconies and twin chimneys", dict(balconies=2, chimneys=2)),
        ("a single balcony", dict(balconies=1)),
        ("3 small projecting balconies", dict(balconies=3)),
        (
            "a 5 floor block of flats with balconies on every level",
            dict(storeys=5, function="apartment", wants_balconies=True),
        ),
        (
            "a three-storey house with a balcony on each floor",
            dict(storeys=3, function="house", wants_balconies=True),
        ),  # not one
        ("a villa with balconies", dict(function="villa", wants_balconies=True)),
        ("a villa with two balconies and no chimney", dict(function="villa", balconies=2, chimneys=0)),
        ("a house with no balconies", dict(function="house", balconies=0)),
        ("an L-shaped school", dict(footprint="L", function="school")),
        ("a U-shaped villa around a courtyard", dict(footprint="U", function="villa")),
        ("an office with stepped setbacks", dict(footprint="setback", function="office")),
        ("Victorian house", dict(region="victorian", function="house")),
        ("a contemporary villa", dict(region="modern", function="villa")),
        ("Scandinavian timber house", dict(region="north_european", function="house", wall_material="timber")),
        ("with a porch", dict(has_porch=True)),
        ("with no porch and no front steps", dict(has_porch=False, has_stair=False)),
        ("", dict()),
    ],
)
def test_examples(text, expected):
    assert parse_prompt(text) == PromptAttributes(**expected)


@pytest.mark.parametrize(
    "text, field",
    [
        ("three storeys with balconies", "balconies"),  # a count of storeys is not a count of balconies
        ("five storeys", "function"),  # "storeys" is not "store"
        ("a block of flats", "roof"),  # "flats" is not a flat roof
        ("stone steps and glass railings", "wall_material"),
        ("a building on the ground floor", "storeys"),
        ("the third floor", "storeys"),
    ],
)
def test_traps_state_nothing(text, field):
    assert getattr(parse_prompt(text), field) is None


def test_earliest_function_wins():
    assert parse_prompt("a shop with flats above").function == "shop"
    assert parse_prompt("flats above a shop").function == "apartment"


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_never_raises_on_odd_text(text):
    assert isinstance(parse_prompt(text), PromptAttributes)


def test_round_trip_over_grammar_descriptions():
    """parse(description) states exactly what the description claims, for every template."""
    checked = 0
    for i in range(400):
        rng = np.random.default_rng([11, i])
        building = generate_building(sample_spec(rng), rng)
        for description in building.descriptions:
            assert parse_prompt(description.text) == description.stated, description.text
            checked += 1
    assert checked >= 1200


def test_parsed_prompt_drives_the_grammar():
    attrs = parse_prompt("a three-storey red brick townhouse with a gable roof and two balconies")
    spec = sample_spec(np.random.default_rng(0), attrs)
    assert (spec.storeys, spec.roof, spec.function, spec.wall_material, spec.balconies) == (
        3,
        "gable",
        "townhouse",
        "brick_red",
        2,
    )
