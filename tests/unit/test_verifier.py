"""The verifier's penalty: each part reads what it names, and the best candidate wins."""

import pytest

from bb_usd.attachment import Settled, settle
from bb_usd.layout import Box
from bb_usd.prompt import PromptAttributes
from bb_usd.verifier import BARE_WALLS_WEIGHT, HIDDEN_OPENINGS_WEIGHT, LEAST_GLAZED, choose, penalty_parts

from layout_helpers import box, house, storey_windows

NOTHING_STATED = PromptAttributes()


def parts_of(boxes, stated=NOTHING_STATED):
    openings = sum(b.category in ("door", "window") for b in boxes)
    return penalty_parts(settle(boxes), openings, stated)


def side_windows(storeys: int) -> list[Box]:
    """A window a storey on the back and both ends, beside `storey_windows` on the front: 6 % of
    the walls' faces glazed."""
    return [
        box("window", centre, size)
        for s in range(storeys)
        for centre, size in (
            ((2, 4, 1.5 + 3 * s), (1.2, 0.3, 1.4)),
            ((-5, 0, 1.5 + 3 * s), (0.3, 1.2, 1.4)),
            ((5, 0, 1.5 + 3 * s), (0.3, 1.2, 1.4)),
        )
    ]


def test_a_sound_house_that_says_what_was_asked_costs_nothing():
    parts = parts_of(house(storeys=3) + side_windows(3), PromptAttributes(storeys=3, roof="gable", chimneys=0))
    assert parts == {
        "dropped_openings": 0.0,
        "open_wall_ends": 0.0,
        "stub_walls": 0.0,
        "unsupported": 0.0,
        "roof_gap": 0.0,
        "shallow_plan": 0.0,
        "hidden_openings": 0.0,
        "bare_walls": 0.0,
        "storeys": 0.0,
        "roof": 0.0,
        "chimneys": 0.0,
    }


def test_walls_glazed_under_the_least_cost_their_shortfall():
    # Three 1.2 x 1.4 m windows over 334.8 m2 of wall: 1.5 % glazed, 0.62 of the way short of 4 %.
    assert parts_of(house(storeys=3))["bare_walls"] == pytest.approx(
        BARE_WALLS_WEIGHT * (1 - 5.04 / 334.8 / LEAST_GLAZED)
    )
    blank = [b for b in house(storeys=3) if b.category != "window"]
    assert parts_of(blank)["bare_walls"] == BARE_WALLS_WEIGHT


def test_a_plan_shallower_than_the_grammars_shallowest_costs_one():
    slab = [
        box("wall", (0, -1.2, 4.5), (10.3, 0.3, 9)),
        box("wall", (0, 1.2, 4.5), (10.3, 0.3, 9)),
        box("wall", (-5, 0, 4.5), (0.3, 2.7, 9)),
        box("wall", (5, 0, 4.5), (0.3, 2.7, 9)),
        box("roof", (0, 0, 10), (10.6, 3.0, 2)),
    ] + storey_windows(3)
    assert parts_of(slab)["shallow_plan"] == 1.0


def test_balconies_asked_for_without_a_count_cost_one_only_when_there_are_none():
    wanted = PromptAttributes(wants_balconies=True)
    assert parts_of(house(), wanted)["balconies"] == 1.0
    balcony = [box("balcony", (0, -4.85, 3.0), (2.0, 1.4, 0.2)), box("railing", (0, -4.85, 3.6), (2.0, 1.4, 1.0))]
    assert parts_of(house() + balcony, wanted)["balconies"] == 0.0


def test_windows_in_a_wall_inside_the_building_count_as_hidden():
    # A wall across the middle of the plan, under the roof, between the front and the back, with
    # two windows: scored as drawn (settling would move them onto the facades).
    partition = [
        box("wall", (0, 0, 4.5), (9.7, 0.3, 9.0)),
        box("window", (-2, 0, 1.5), (1.2, 0.3, 1.4)),
        box("window", (2, 0, 1.5), (1.2, 0.3, 1.4)),
    ]
    boxes = house(storeys=3) + partition
    drawn = Settled(boxes=boxes, source_index=list(range(len(boxes))), dropped=[])
    parts = penalty_parts(drawn, 5, PromptAttributes())
    assert parts["hidden_openings"] == pytest.approx(HIDDEN_OPENINGS_WEIGHT * 2 / 5, abs=1e-6)
    roofless = [b for b in boxes if b.category != "roof"]  # no roof at all: the walls alone decide
    assert penalty_parts(
        Settled(boxes=roofless, source_index=list(range(len(roofless))), dropped=[]), 5, PromptAttributes()
    )["hidden_openings"] == pytest.approx(HIDDEN_OPENINGS_WEIGHT * 2 / 5, abs=1e-6)


def test_an_opening_dropped_for_overlapping_counts_as_dropped():
    ribbon = box("window", (0, -4, 1.5), (8.5, 0.3, 1.4))  # a strip across the front: no room beside it
    parts = parts_of([*house(storeys=1), ribbon])
    assert parts["dropped_openings"] == pytest.approx(1 / 2)  # the storey's window, under the strip


def test_each_shortfall_shows_in_its_own_part():
    floating = box("window", (2, -12, 3), (1.2, 0.3, 1.4))
    parts = parts_of(
        [*house(storeys=2, roof=False, right_x=12), floating], PromptAttributes(storeys=4, roof="hip", balconies=2)
    )
    assert parts["dropped_openings"] == pytest.approx(1 / 3)
    # The attachment step adds the missing right side between front and back; the far right wall's
    # two ends (of ten) still meet nothing: 0.2, weight 2.
    assert parts["open_wall_ends"] == pytest.approx(2 * 0.2)
    assert parts["roof_gap"] == 1.0 and parts["roof"] == 1.0
    assert parts["storeys"] == 2.0
    assert parts["balconies"] == 2.0


def test_pillars_hidden_in_a_wall_are_no_porch():
    wanted = PromptAttributes(has_porch=True)
    buried = [box("pillar", (x, -4, 3), (0.3, 0.3, 6)) for x in (-1, 1)]
    out_front = [box("pillar", (x, -6, 1.5), (0.3, 0.3, 3)) for x in (-1, 1)]
    assert sum(b.category == "pillar" for b in settle(house() + buried).boxes) == 2  # kept, but hidden
    assert parts_of(house() + buried, wanted)["porch"] == 1.0
    assert parts_of(house() + out_front, wanted)["porch"] == 0.0


def test_a_wall_sampled_as_a_post_counts_as_a_stub():
    post = box("wall", (11, 0, 3), (0.3, 0.6, 6))  # beside the house, too far to join it
    parts = parts_of([*house(storeys=2), post])
    assert parts["stub_walls"] == pytest.approx(1 / 5)


def test_choose_keeps_the_lowest_penalty_and_records_every_candidate():
    stated = PromptAttributes(storeys=3)
    candidates = [
        house(storeys=2, roof=False) + side_windows(2),
        house(storeys=3) + side_windows(3),
        house(storeys=3, right_x=11) + side_windows(3),
    ]
    index, verdict = choose([(settle(c), 3) for c in candidates], stated)
    assert index == 1
    assert verdict.chosen == 1 and verdict.candidates == 3
    assert verdict.penalty == min(verdict.penalties) == 0.0
    assert len(verdict.penalties) == 3 and verdict.penalties[0] > 0 and verdict.penalties[2] > 0
