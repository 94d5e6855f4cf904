"""Structural metrics on hand-made layouts in metres."""

import pytest

from bb_usd.layout import Box
from bb_usd.metrics.structure import (
    category_histogram,
    count_histogram,
    floating_counts,
    histogram_distances,
    jensen_shannon,
    layout_structure,
    opening_precision,
    overlap_stats,
    set_structure,
    supported_mask,
    total_variation,
    wall_roof_readings,
)


def box(category, center, size):
    return Box(category=category, center=center, size=size)


def house(extra=()):
    """A 10 x 8 x 6 m box of four walls, a floor slab and a flat roof, plus `extra` boxes."""
    return [
        box("wall", (0, -4, 3), (10, 0.3, 6)),
        box("wall", (0, 4, 3), (10, 0.3, 6)),
        box("wall", (-5, 0, 3), (0.3, 8, 6)),
        box("wall", (5, 0, 3), (0.3, 8, 6)),
        box("floor", (0, 0, 0.1), (10, 8, 0.2)),
        box("roof", (0, 0, 6.2), (10.4, 8.4, 0.4)),
        *extra,
    ]


IN_WALL = box("window", (2, -4, 3.5), (1.2, 0.3, 1.4))  # inside the front wall's slab
OUT_OF_WALL = box("window", (2, -7, 3.5), (1.2, 0.3, 1.4))  # 3 m in front of the facade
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
    chimney_far = box("chimney", (0, 0, 15), (0.6, 0.6, 1.5))  # 8 m above the roof
    stats = set_structure([house([IN_WALL, chimney_far])])
    assert stats["floating_openings"] == 0.0
    assert stats["floating_attachable"] == pytest.approx(1 / 2)  # window ok, chimney floats


def test_support_of_a_floating_box():
    hovering = box("accessory", (0, 0, 12), (1, 1, 1))  # nothing near it
    above_roof = box("accessory", (2, 2, 6.9), (1, 1, 0.5))  # bottom 6.65, roof top 6.4
    standing = box("accessory", (2, 2, 6.4 + 0.25), (1, 1, 0.5))  # bottom exactly on the roof top
    boxes = house([hovering, standing, IN_WALL])
    mask = supported_mask(boxes)
    assert not mask[6]
    assert mask[7]
    assert mask[8]  # the window hangs in its wall
    assert mask[:6].all()  # walls and floor on the ground, roof on the walls
    assert not supported_mask(house([above_roof]))[6]  # 0.25 m above the roof: not resting
    assert set_structure([boxes])["support"] == pytest.approx(8 / 9)


def test_support_of_a_box_on_the_ground_and_on_another():
    lower = box("floor", (0, 0, 0.5), (2, 2, 1))
    upper = box("accessory", (0, 0, 1.5), (1, 1, 1))
    hanging_below = box("accessory", (0, 0, 5.0), (1, 1, 1))  # touches nothing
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
    half = box("balcony", (1.5, -5, 3), (3, 1.5, 0.2))  # half of dup's x-range
    assert overlap_stats([dup, half])[0] == pytest.approx(1 / 3)


def test_histogram_distances_zero_for_identical_sets_and_positive_otherwise():
    a = [house([IN_WALL]), house([IN_WALL, DOOR]), house()]
    d = histogram_distances(a, a)
    assert d == {"box_count_tv": 0.0, "box_count_js": 0.0, "category_tv": 0.0, "category_js": 0.0}
    b = [house([IN_WALL] * 10)] * 3  # more boxes, more windows
    d = histogram_distances(b, a)
    assert d["box_count_tv"] == pytest.approx(1.0)  # disjoint count bins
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


# --- precision ------------------------------------------------------------------------------------


def test_opening_precision_reads_slab_and_gap():
    in_front_of_slab = box("window", (2, -4.3, 3.5), (1.2, 0.3, 1.4))  # touching the face, centre outside
    reading = opening_precision(house([IN_WALL, OUT_OF_WALL, in_front_of_slab]))
    assert reading["openings"] == 3 and reading["inside_slab"] == 1
    assert reading["gaps_m"] == pytest.approx([0.0, 2.7, 0.0], abs=1e-9)  # the proud one still touches
    stats = set_structure([house([IN_WALL, OUT_OF_WALL, in_front_of_slab])])
    assert stats["openings_inside_slab"] == pytest.approx(1 / 3)
    assert stats["opening_gap_median_m"] == 0.0
    assert stats["opening_gap_p90_m"] == pytest.approx(0.8 * 2.7)


def test_an_opening_beside_a_wall_but_past_its_end_is_not_in_its_slab():
    past_the_end = box("window", (7, -4, 3.5), (1.2, 0.3, 1.4))  # on the wall's line, beyond x = 5.15
    reading = opening_precision(house([past_the_end]))
    assert reading["inside_slab"] == 0
    assert reading["gaps_m"][0] == pytest.approx(7 - 0.6 - 5.15)


def test_wall_ends_meet_at_closed_corners_and_not_at_a_gap():
    closed = wall_roof_readings(house())
    assert closed["wall_ends"] == 8 and closed["wall_ends_met"] == 8
    opened = house()
    opened[3] = box("wall", (5.5, 0, 3), (0.3, 8, 6))  # the east wall pulled 0.5 m out
    reading = wall_roof_readings(opened)
    assert reading["wall_ends_met"] == 4  # both ends of the east wall and the two walls' ends at it


def test_roof_cover_and_seating():
    full = wall_roof_readings(house())
    assert full["roof_cover"] == pytest.approx(1.0) and full["roofs_on_walls"] == 1
    half = house()
    half[5] = box("roof", (-2.575, 0, 7.2), (5.15, 8.3, 0.4))  # half the plan, a metre above the walls
    reading = wall_roof_readings(half)
    assert reading["roof_cover"] == pytest.approx(0.5, abs=1 / 64)
    assert reading["roofs_on_walls"] == 0
    assert wall_roof_readings(house()[:5])["roof_cover"] == 0.0  # no roof at all


def test_roof_edges_over_walls_see_an_open_front_and_not_a_seam_or_a_colonnade():
    closed = wall_roof_readings(house())
    assert closed["roof_edge_points"] > 0 and closed["roof_edge_points_walled"] == closed["roof_edge_points"]
    open_front = wall_roof_readings([b for i, b in enumerate(house()) if i != 0])
    share = open_front["roof_edge_points_walled"] / open_front["roof_edge_points"]
    front = 2 * (5 - 0.15 - 1.0)  # the front edge between what the side walls reach
    assert share == pytest.approx(1 - front / (2 * 10.4 + 2 * 8.4), abs=0.015)
    wings = house()
    wings[5:6] = [box("roof", (-2.7, 0, 6.2), (5.0, 8.4, 0.4)), box("roof", (2.7, 0, 6.2), (5.0, 8.4, 0.4))]
    seam = wall_roof_readings(wings)
    assert seam["roof_edge_points_walled"] == seam["roof_edge_points"]
    posts = [box("pillar", (x, y, 3), (0.3, 0.3, 6)) for x in (-5, -1.5, 1.5, 5) for y in (-4, 4)]
    colonnade = wall_roof_readings([*posts, box("roof", (0, 0, 6.2), (10.4, 8.4, 0.4))])
    assert colonnade["roof_edge_points_walled"] / colonnade["roof_edge_points"] > 0.6
    assert wall_roof_readings(house()[:5])["roof_edge_points"] == 0  # no roof: no edge


def test_same_category_duplicates_are_counted_once_per_extra_box():
    reading = wall_roof_readings(house([IN_WALL, IN_WALL, IN_WALL]))
    assert reading["duplicates"] == 2
