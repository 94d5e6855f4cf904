"""The two-pass sampler: the second pass holds the first pass's settled structure exactly,
resamples only what attaches to it, and is kept only when the verifier prefers it."""

import numpy as np
import pytest

from bb_usd.candidates import STRUCTURE, best_layouts, second_pass
from bb_usd.errors import InputError
from bb_usd.layout_sources import shipped_model
from bb_usd.model.sample import SamplerSettings

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

PROMPT = "a three-storey brick house with two chimneys and a gable roof"
FAST = SamplerSettings(steps=10)


@pytest.fixture(scope="module")
def first():
    return best_layouts(shipped_model(), [PROMPT], candidates=3, seed=0, settings=FAST, passes=1)[0]


def test_the_second_pass_keeps_the_structure_and_never_scores_worse(first):
    chosen = second_pass(shipped_model(), first, PROMPT, candidates=3, seed=1, settings=FAST)
    assert chosen.verdict.penalty <= first.verdict.penalty
    if chosen is first:
        assert not chosen.verdict.second_pass
        return
    assert chosen.verdict.second_pass and chosen.verdict.penalty < first.verdict.penalty
    held = [b for b in first.settled.boxes if b.category in STRUCTURE]
    got = chosen.settled.boxes[: len(held)]
    assert [b.category for b in got] == [b.category for b in held]
    assert all(np.array_equal(a.min, b.min) and np.array_equal(a.max, b.max) for a, b in zip(got, held))
    new = chosen.settled.boxes[len(held) :]
    assert not [b for b in new if b.category in ("floor", "roof")]  # structure is never resampled


def test_best_layouts_with_two_passes_is_the_second_pass_of_the_first(first):
    (two,) = best_layouts(shipped_model(), [PROMPT], candidates=3, seed=0, settings=FAST, passes=2)
    again = second_pass(shipped_model(), first, PROMPT, candidates=3, seed=1, settings=FAST)
    assert two.verdict == again.verdict
    assert [b.center for b in two.settled.boxes] == [b.center for b in again.settled.boxes]


def test_passes_other_than_one_or_two_are_refused():
    with pytest.raises(InputError, match="--passes: must be 1 or 2, got 3"):
        best_layouts(shipped_model(), [PROMPT], candidates=1, seed=0, settings=FAST, passes=3)
