"""The data model: categories, BoxLayout tensors/padding/augmentation, RuleLayout validation."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bb_usd  # noqa: F401
from bb_usd.errors import InputError
from bb_usd.layout import (
    CATEGORIES,
    EMPTY_INDEX,
    NUM_CLASSES,
    SLOT_DIM,
    Box,
    BoxLayout,
    MetricLayout,
    RuleLayout,
    canonical_category,
)
from bb_usd.layout_files import parse_layout, read_layout


def test_thirteen_categories_in_the_papers_order():
    assert CATEGORIES == (
        "accessory",
        "awning",
        "balcony",
        "chimney",
        "door",
        "floor",
        "pillar",
        "pipe",
        "railing",
        "roof",
        "stair",
        "wall",
        "window",
    )
    assert EMPTY_INDEX == 13 and NUM_CLASSES == 14 and SLOT_DIM == 20


@pytest.mark.parametrize(
    "alias, category",
    [
        ("wallWithManyWindow", "wall"),
        ("column", "pillar"),
        ("stairs", "stair"),
        ("slab", "floor"),
        ("Window", "window"),
    ],
)
def test_aliases_map_onto_categories(alias, category):
    assert canonical_category(alias) == category


def test_unknown_category_is_an_error():
    with pytest.raises(ValueError, match="unknown category 'spaceship'"):
        canonical_category("spaceship")


def _house() -> list[Box]:
    return [
        Box(category="wall", center=(0, 0, 3), size=(10, 0.3, 6)),
        Box(category="window", center=(2, 0, 1.5), size=(1.2, 0.3, 1.4)),
        Box(category="roof", center=(0, 3, 7), size=(10, 6, 2)),
    ]


def test_normalisation_puts_the_building_in_the_unit_cube():
    unit = BoxLayout.from_metric(_house())
    lo = np.min([b.min for b in unit.boxes], axis=0)
    hi = np.max([b.max for b in unit.boxes], axis=0)
    assert np.isclose(np.max(hi - lo), 1.0)
    assert np.allclose((lo + hi) / 2, 0.5)
    assert unit.scale_m == pytest.approx(10.0)


def test_metres_are_recovered_from_the_scale():
    boxes = _house()
    back = BoxLayout.from_metric(boxes).to_metric()
    for a, b in zip(boxes, back):
        assert np.allclose(a.center, b.center) and np.allclose(a.size, b.size)


def test_array_round_trip_and_network_ranges():
    unit = BoxLayout.from_metric(_house())
    array = unit.to_array(8, padding="zero")
    assert array.shape == (8, SLOT_DIM) and array.dtype == np.float32
    assert array.min() >= -1 and array.max() <= 1
    assert set(np.unique(array[:, 6:])) == {-1.0, 1.0}
    assert np.all(array[3:, 6 + EMPTY_INDEX] == 1) and np.all(array[3:, :6] == 0)
    decoded = BoxLayout.from_array(array, unit.scale_m, unit.origin_m)
    assert [b.category for b in decoded.boxes] == ["wall", "window", "roof"]
    for a, b in zip(unit.boxes, decoded.boxes):
        assert np.allclose(a.center, b.center, atol=1e-6) and np.allclose(a.size, b.size, atol=1e-6)


def test_padreal_copies_real_boxes_and_redraws():
    unit = BoxLayout.from_metric(_house())
    first = unit.to_array(16, padding="real", rng=np.random.default_rng(0))
    real = {tuple(np.round(row[:6], 6)) for row in first[:3]}
    for row in first[3:]:
        assert tuple(np.round(row[:6], 6)) in real
        assert row[6 + EMPTY_INDEX] == 1 and row[6 : 6 + EMPTY_INDEX].max() == -1
    second = unit.to_array(16, padding="real", rng=np.random.default_rng(1))
    assert not np.array_equal(first, second)
    assert np.array_equal(first[:3], second[:3])


def test_too_many_boxes_for_the_slots():
    with pytest.raises(InputError, match="3 boxes do not fit in 2 slots"):
        BoxLayout.from_metric(_house()).to_array(2)


def test_decoding_clamps_sizes_positive():
    row = np.full((1, SLOT_DIM), -1.0, dtype=np.float32)
    row[0, 3:6] = -1.5  # size below zero in unit space
    row[0, 6 + CATEGORIES.index("door")] = 1
    decoded = BoxLayout.from_array(row, 10.0)
    assert all(s > 0 for s in decoded.boxes[0].size)


def test_eight_augmentations_are_distinct_and_invertible():
    unit = BoxLayout.from_metric(_house())
    variants = unit.augmentations()
    keys = {tuple(np.round(np.concatenate([np.ravel(b.center) for b in v.boxes]), 6)) for v in variants}
    assert len(keys) == 8
    quarter = unit.augmented(1)
    assert quarter.boxes[0].size == (unit.boxes[0].size[1], unit.boxes[0].size[0], unit.boxes[0].size[2])
    full_turn = unit
    for _ in range(4):
        full_turn = full_turn.augmented(1)
    for a, b in zip(unit.boxes, full_turn.boxes):
        assert np.allclose(a.center, b.center) and np.allclose(a.size, b.size)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(CATEGORIES), st.tuples(*[st.floats(-50, 50)] * 3), st.tuples(*[st.floats(0.05, 20)] * 3)
        ),
        min_size=1,
        max_size=20,
    ),
    st.integers(0, 7),
)
def test_augmentations_stay_in_the_unit_cube(raw, k):
    boxes = [Box(category=c, center=ctr, size=s) for c, ctr, s in raw]
    augmented = BoxLayout.from_metric(boxes).augmented(k)
    for b in augmented.boxes:
        assert np.all(b.min >= -1e-9) and np.all(b.max <= 1 + 1e-9)


# --- Rule layouts and bad input --------------------------------------------------------------------


def _rule(**override) -> dict:
    data = {
        "prompt": "a house",
        "seed": 0,
        "scale_m": 10.0,
        "generator": {"source": "user"},
        "components": [
            {"id": "Wall_0000", "category": "wall", "center_m": [0, 0, 3], "size_m": [10, 0.3, 6]},
            {
                "id": "Window_0001",
                "category": "window",
                "center_m": [2, 0, 1.5],
                "size_m": [1.2, 0.3, 1.4],
                "parent": "Wall_0000",
                "attachment": {"target": "Wall_0000", "face": "-y", "uv": [0.7, 0.25]},
            },
        ],
    }
    data.update(override)
    return data


def test_rule_layout_json_round_trip(tmp_path):
    layout = parse_layout(_rule())
    assert isinstance(layout, RuleLayout)
    path = tmp_path / "layout.json"
    path.write_text(layout.to_json())
    assert read_layout(path) == layout


def test_json_schema_names_the_fields():
    schema = RuleLayout.model_json_schema()
    assert {"components", "scale_m", "generator"} <= set(schema["properties"])


def _bad_component(field: str, value) -> dict:
    data = _rule()
    data["components"][1][field] = value
    return data


@pytest.mark.parametrize(
    "data, message",
    [
        (_bad_component("size_m", [1.2, 0.0, 1.4]), "component Window_0001: size_m[1]: Input should be greater than 0"),
        (_bad_component("size_m", [1.2, -1, 1.4]), "component Window_0001: size_m[1]: Input should be greater than 0"),
        (
            _bad_component("center_m", [float("nan"), 0, 1]),
            "component Window_0001: center_m[0]: Input should be a finite number",
        ),
        (
            _bad_component("center_m", [0, float("inf"), 1]),
            "component Window_0001: center_m[1]: Input should be a finite number",
        ),
        (_bad_component("category", "spaceship"), "component Window_0001: category: unknown category 'spaceship'"),
        (_bad_component("id", "Wall_0000"), "component Wall_0000: id: duplicate id"),
        (
            _bad_component("attachment", {"target": "Wall_9999", "face": "-y", "uv": [0, 0]}),
            "component Window_0001: attachment.target: 'Wall_9999' does not exist",
        ),
        (_bad_component("parent", "Roof_0007"), "component Window_0001: parent: 'Roof_0007' does not exist"),
        (_bad_component("id", "../../etc/passwd"), "component ../../etc/passwd: id: String should match pattern"),
    ],
)
def test_bad_rule_layouts_name_component_and_field(data, message):
    with pytest.raises(InputError) as info:
        parse_layout(data, "layout.json")
    assert str(info.value).startswith("layout.json: " + message)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "boxes, message",
    [
        (
            [{"category": "wall", "center": [0, 0, 0], "size": [1, 0, 1]}],
            "box 0 (wall): size[1]: Input should be greater than 0",
        ),
        (
            [{"category": "blob", "center": [0, 0, 0], "size": [1, 1, 1]}],
            "box 0 (blob): category: unknown category 'blob'",
        ),
        ([{"category": "wall", "center": [0, 0], "size": [1, 1, 1]}], "box 0 (wall): center[2]: Field required"),
    ],
)
def test_bad_box_layouts_name_box_and_field(boxes, message):
    with pytest.raises(InputError) as info:
        parse_layout({"boxes": boxes}, "boxes.json")
    assert str(info.value).startswith("boxes.json: " + message)


def test_box_count_is_checked_against_the_slots():
    layout = MetricLayout(boxes=[Box(category="wall", center=(i, 0, 0), size=(1, 1, 1)) for i in range(5)])
    with pytest.raises(InputError, match="5 boxes do not fit in 4 slots"):
        layout.check_slots(4, "boxes.json")


def test_malformed_json_names_file_and_position(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"boxes": [}')
    with pytest.raises(InputError, match=r"broken.json: malformed JSON at line 1 column 12"):
        read_layout(path)


def test_nan_in_json_text_is_rejected(tmp_path):
    path = tmp_path / "nan.json"
    path.write_text(
        json.dumps({"boxes": [{"category": "wall", "center": [0, 0, 0], "size": [1, 1, 1]}]}).replace(
            "[0, 0, 0]", "[NaN, 0, 0]"
        )
    )
    with pytest.raises(InputError, match="box 0 \\(wall\\): center\\[0\\]: Input should be a finite number"):
        read_layout(path)
