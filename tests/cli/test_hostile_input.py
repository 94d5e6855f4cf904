"""Hostile input, property-based: whatever arrives, the answer is a value or one InputError
line, never another exception; names from input never become paths outside the folder."""

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bb_usd.edit_ops import parse_add, parse_move, parse_set
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, RuleLayout
from bb_usd.layout_files import parse_layout
from bb_usd.options import BuildOptions
from bb_usd.pipeline import build
from bb_usd.prompt import parse_prompt
from bb_usd.usd.stage import prim_paths

HOSTILE_TEXT = st.one_of(
    st.text(max_size=200),
    st.sampled_from(
        [
            "../../etc/passwd",
            "/abs/path",
            "a\x00b",
            "\u202eevil",
            "Wall_0000/../x",
            "Wall_0000.style=",
            "..",
            ".",
            "",
            " ",
            "\n",
            "Wall_0000.size=nan,1,1",
            "Wall_0000=1e309,0,0",
        ]
    ),
)
JSON = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | HOSTILE_TEXT,
    lambda children: st.lists(children, max_size=4) | st.dictionaries(HOSTILE_TEXT, children, max_size=4),
    max_leaves=20,
)


def one_line(exc: InputError) -> bool:
    return "\n" not in str(exc) and str(exc).strip() == str(exc) and str(exc)


@settings(max_examples=300, deadline=None)
@given(text=HOSTILE_TEXT)
def test_edit_operations_parse_or_refuse_in_one_line(text):
    for parse in (parse_set, parse_move):
        try:
            parse(text)
        except InputError as exc:
            assert one_line(exc)


@settings(max_examples=200, deadline=None)
@given(category=HOSTILE_TEXT, on=HOSTILE_TEXT, uv=HOSTILE_TEXT, size=HOSTILE_TEXT)
def test_an_add_parses_or_refuses_in_one_line(category, on, uv, size):
    try:
        op = parse_add(category, on, uv, size)
    except InputError as exc:
        assert one_line(exc)
    else:
        assert op.category in CATEGORIES


def component(**overrides) -> dict:
    base = {"id": "Wall_0000", "category": "wall", "center_m": [0, 0, 1.5], "size_m": [6, 0.3, 3]}
    return {**base, **overrides}


@settings(max_examples=300, deadline=None)
@given(
    data=st.one_of(
        JSON,
        st.fixed_dictionaries({"components": JSON}),
        st.fixed_dictionaries({"boxes": JSON}),
        st.builds(
            lambda c: {"scale_m": 6, "generator": {"source": "user"}, "components": [c]},
            st.dictionaries(st.sampled_from(list(component())), JSON).map(lambda d: component(**d)),
        ),
    )
)
def test_layout_json_validates_or_refuses_in_one_line(data):
    try:
        layout = parse_layout(data, "fuzz.json")
    except InputError as exc:
        assert one_line(exc) and str(exc).startswith("fuzz.json")
    else:
        if isinstance(layout, RuleLayout):  # every id that got through is one path element
            for path in prim_paths(layout).values():
                assert all(element.isidentifier() for element in path.pathString.strip("/").split("/"))


@pytest.mark.parametrize("name", ["../../escaped", "/abs", "a/b", "Wall\x000", "..", "\u202eWall_0000"])
def test_a_component_name_that_would_escape_the_folder_is_refused_and_nothing_is_written(tmp_path, name):
    layout = {"scale_m": 6, "generator": {"source": "user"}, "components": [component(id=name)]}
    source = tmp_path / "layout.json"
    source.write_text(json.dumps(layout))
    out = tmp_path / "out"
    with pytest.raises(InputError, match=r"id"):
        build(source, out, options=BuildOptions(preview=False))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["layout.json"]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    prompt=st.one_of(
        st.text(max_size=500),
        st.just("x" * 100_000),
        st.just("\x00\x01\x02\x1b[31m"),
        st.just("\u05d1\u05d9\u05ea \u05d0\u05d3\u05d5\u05dd \u202e3 storeys"),
    )
)
def test_prompt_parsing_takes_any_text(prompt):
    attrs = parse_prompt(prompt)
    assert attrs.storeys is None or 1 <= attrs.storeys <= 200
