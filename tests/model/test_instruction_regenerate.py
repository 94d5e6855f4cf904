"""Regeneration in words: the offline instruction reader maps "regenerate the windows" and
"give it new windows" to a regeneration, and keeps "add a new window" an addition."""

import pytest

from bb_usd.planners.instructions import parse_instruction

from planner_helpers import small_house


@pytest.mark.parametrize(
    "text, categories",
    [
        ("regenerate the windows", ["window"]),
        ("give it new windows", ["window"]),
        ("redo the doors and windows", ["door", "window"]),
        ("resample the doors", ["door"]),
    ],
)
def test_regeneration_in_words(text, categories):
    reading = parse_instruction(text, small_house())
    assert reading.regenerate == categories
    assert reading.ops == [] and reading.unmapped == []


def test_adding_a_new_window_stays_an_addition():
    reading = parse_instruction("add a new window on the back", small_house())
    assert reading.regenerate == []
    assert [op.op for op in reading.ops] == ["add"]


def test_a_category_that_cannot_be_regenerated_is_said_so():
    reading = parse_instruction("regenerate the walls", small_house())
    assert reading.regenerate == []
    assert reading.unmapped == ["'regenerate the walls': only door, window, balcony, awning, pipe can be regenerated"]


def test_a_bare_clause_carries_the_verb_on():
    reading = parse_instruction("remove the door and the windows", small_house())
    removed = {op.target for op in reading.ops if op.op == "remove"}
    assert {c.id for c in small_house().components if c.category in ("door", "window")} == removed
