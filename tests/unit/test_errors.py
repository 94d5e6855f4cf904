"""bb_usd.errors.one_line: the reason an exception gives, on one line, whatever raised it."""

import pytest
from pxr import Sdf, Tf

from bb_usd.errors import InputError, one_line
from bb_usd.layout import Box


def test_a_pydantic_error_gives_its_first_error_where_and_what():
    with pytest.raises(ValueError) as caught:
        Box(category="window", center=(0, 0, 0), size=(1, -2, 1))
    assert one_line(caught.value).startswith("size.1: Input should be greater than 0")


def test_a_tf_error_gives_the_commentary_of_its_first_error(tmp_path):
    broken = tmp_path / "broken.usda"
    broken.write_text('#usda 1.0\ndef Xform "A" {\n', encoding="utf-8")
    with pytest.raises(Tf.ErrorException) as caught:
        Sdf.Layer.FindOrOpen(str(broken))
    reason = one_line(caught.value)
    assert "\n" not in reason and "Error in" not in reason and "broken.usda" in reason


def test_other_exceptions_give_their_first_line_or_their_type():
    assert one_line(RuntimeError("\n  first  reason \nsecond")) == "first reason"
    assert one_line(KeyError()) == "KeyError"
    assert one_line(InputError("layout: boxes: empty")) == "layout: boxes: empty"
