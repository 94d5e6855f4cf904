"""Structural metrics on hand-made layouts in metres."""

import pytest

from bb_usd.layout import Box
from bb_usd.metrics.structure import (category_histogram, count_histogram, floating_counts,
                                      histogram_distances, jensen_shannon, layout_structure,
                                      overlap_stats, set_structure, supported_mask, total_variation)


def box(category, center, size):
    return Box(category=category, center=center, size=size)


def house(extra=()):
    """A 10 x 8 x 6 m box of four walls, a floor slab and a flat roof, plus `extra` boxes."""
    return [
        box("wall", (0, -4, 3), (10, 0.3, 6)), box("wall", (0, 4, 3), (10, 0.3, 6)),
        box("wall", (-5, 0, 3), (0.3, 8, 6)), box("wall", (5, 0, 3), (0.3, 8, 6)),
        box("floor", (0, 0, 0.1), (10, 8, 0.2)),
        box("roof", (0, 0, 6.2), (10.4, 8.4, 0.4)),
        *extra,
    ]


IN_WALL = box("window", (2, -4, 3.5), (1.2, 0.3, 1.4))          # inside the front wall's slab
OUT_OF_WALL = box("window", (2, -7, 3.5), (1.2, 0.3, 1.4))      # 3 m in front of the facade
DOOR = box("door", (-2, -4, 1.05), (1.0, 0.3, 2.1))


def test_a_window_outside_any_wall_floats():
    counts = floating_counts(house([IN_WALL, OUT_OF_WALL, DOOR]))
    assert counts["openings"] == 3
    assert counts["floating_openings"] == 1
    stats = set_structure([house([IN_WALL, OUT_OF_WALL, DOOR])])
    assert stats["floating_openings"] == pytest.approx(1 / 3)


def test_no_floating_openings_when_all_sit_in_walls():
    stats = set_structure([house([IN_WALL, DOOR])])
    assert stats["floating_openings"] == 0.0
    assert stats["floating_attachable"] == 0.0


def test_attachable_rate_counts_a_chimney_far_from_the_roof():
    chimney_far = box("chimney", (0, 0, 15), (0.6, 0.6, 1.5))    # 8 m above the roof
    stats = set_structure([house([IN_WALL, chimney_far])])
    assert stats["floating_openings"] == 0.0
    assert stats["floating_attachable"] == pytest.approx(1 / 2)   # window ok, chimney floats


def test_support_of_a_floating_box():
    hovering = box("accessory", (0, 0, 12), (1, 1, 1))            # nothing near it
    above_roof = box("accessory", (2, 2, 6.9), (1, 1, 0.5))      # bottom 6.65, roof top 6.4
    standing = box("accessory", (2, 2, 6.4 + 0.25), (1, 1, 0.5))  # bottom exactly on the roof top
    boxes = house([hovering, standing, IN_WALL])
    mask = supported_mask(boxes)
    assert not mask[6]
    assert mask[7]
    assert mask[8]                    # the window hangs in its wall
    assert mask[:6].all()             # walls and floor on the ground, roof on the walls
    assert not supported_mask(house([above_roof]))[6]   # 0.25 m above the roof: not resting
    assert set_structure([boxes])["support"] == pytest.approx(8 / 9)


def test_support_of_a_box_on_the_ground_and_on_another():
    lower = box("floor", (0, 0, 0.5), (2, 2, 1))
    upper = box("accessory", (0, 0, 1.5), (1, 1, 1))
    hanging_below = box("accessory", (0, 0, 5.0), (1, 1, 1))    # touches nothing
    assert supported_mask([lower, upper]).tolist() == [True, True]
    assert supported_mask([lower, upper, hanging_below]).tolist() == [True, True, False]


def test_non_wall_overlap_ignores_wall_pairs():
    mean, pairs, over = overlap_stats(house([IN_WALL]))
    # IN_WALL overlaps the front wall (excluded); floor, roof and window do not overlap.
    assert pairs == 3
    assert mean == 0.0 and over == 0
    dup = box("balcony", (0, -5, 3), (3, 1.5, 0.2))
    mean, pairs, over = overlap_stats([dup, dup])
    assert mean == pytest.approx(1.0) and over == 1
    half = box("balcony", (1.5, -5, 3), (3, 1.5, 0.2))           # half of dup's x-range
    assert overlap_stats([dup, half])[0] == pytest.approx(1 / 3)


def test_histogram_distances_zero_for_identical_sets_and_positive_otherwise():
    a = [house([IN_WALL]), house([IN_WALL, DOOR]), house()]
    d = histogram_distances(a, a)
    assert d == {"box_count_tv": 0.0, "box_count_js": 0.0, "category_tv": 0.0, "category_js": 0.0}
    b = [house([IN_WALL] * 10)] * 3                                 # more boxes, more windows
    d = histogram_distances(b, a)
    assert d["box_count_tv"] == pytest.approx(1.0)                  # disjoint count bins
    assert 0 < d["category_tv"] < 1 and 0 < d["category_js"] < 1


def test_histogram_helpers():
    assert count_histogram([house()]).sum() == pytest.approx(1.0)
    assert category_histogram([house()]).sum() == pytest.approx(1.0)
    import numpy as np
    p, q = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    assert total_variation(p, q) == 1.0 and jensen_shannon(p, q) == pytest.approx(1.0)


def test_empty_layout_is_handled():
    s = layout_structure([])
    assert s["boxes"] == 0 and s["overlap_iou"] is None
    stats = set_structure([[], house()])
    assert stats["empty_layouts"] == 1
    assert stats["support"] == 1.0
