"""What the val sweeps read off best of K's winners (`bb_usd.metrics.chosen`)."""

import pytest

from bb_usd.attachment import settle
from bb_usd.candidates import Chosen
from bb_usd.layout import Verdict
from bb_usd.metrics.chosen import chosen_readings
from bb_usd.prompt import PromptAttributes

from layout_helpers import box, house


def chosen(boxes):
    return Chosen(
        sampled=boxes,
        settled=settle(boxes),
        verdict=Verdict(candidates=1, chosen=0, penalty=0.0, parts={}, penalties=[0.0]),
    )


def test_a_window_far_from_every_wall_is_read_as_dropped_and_the_house_as_closed_and_roofed():
    sound = house(storeys=2)
    stray = sound + [box("window", (20, 20, 1.5), (1.2, 0.3, 1.4))]
    readings = chosen_readings(
        [PromptAttributes(storeys=2), PromptAttributes(storeys=3)], [chosen(sound), chosen(stray)]
    )
    assert readings["sampled_openings"] == 5
    assert readings["dropped_openings_share"] == pytest.approx(1 / 5)
    assert readings["wall_ends_met"] == 1.0
    assert readings["roof_cover"] == pytest.approx(1.0)
    assert readings["checks"]["storeys_exact"] == {"share": 0.5, "prompts": 2}


def test_glazing_reads_each_windows_width_along_its_wall_and_the_glazed_share_of_the_faces():
    from bb_usd.metrics.structure import glazing

    wall = box("wall", (0, 0, 3), (10, 0.3, 6))
    side = box("wall", (5, 4, 3), (0.3, 8, 6))
    windows = [box("window", (-2, 0, 1.5), (1.2, 0.3, 1.4)), box("window", (5, 3, 1.5), (0.3, 0.9, 1.4))]
    widths, share = glazing([wall, side, *windows])
    assert widths == pytest.approx([1.2, 0.9])
    assert share == pytest.approx((1.2 + 0.9) * 1.4 / (10 * 6 + 8 * 6))
