"""The attachment and alignment step: it fixes what a sampler gets slightly wrong, reports what
it drops, leaves the grammar's buildings alone and is idempotent."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bb_usd.attachment import bare_storeys, hidden_openings, settle
from bb_usd.attachment.tolerances import MIN_WALL_LENGTH_M
from bb_usd.dataset.grammar import generate_building, sample_spec
from bb_usd.layout import Box, Generator
from bb_usd.metrics.structure import wall_roof_readings
from bb_usd.rules import build_rule_layout


def box(category, center, size):
    return Box(category=category, center=center, size=size)


def walls(front_y=-4.0, right_x=5.0):
    """A 10 x 8 m ring of 0.3 m walls, 6 m tall, corners built as the grammar builds them."""
    return [
        box("wall", (0, front_y, 3), (10.3, 0.3, 6)),
        box("wall", (0, 4, 3), (10.3, 0.3, 6)),
        box("wall", (-5, 0, 3), (0.3, 8.3, 6)),
        box("wall", (right_x, 0, 3), (0.3, 8.3, 6)),
    ]


def windows_of(settled) -> list[Box]:
    return [b for b in settled.boxes if b.category == "window"]


def same(a: list[Box], b: list[Box], atol=1e-3) -> bool:
    return len(a) == len(b) and all(
        np.allclose(x.min, y.min, atol=atol) and np.allclose(x.max, y.max, atol=atol) and x.category == y.category
        for x, y in zip(a, b)
    )


@pytest.mark.parametrize("i", range(30))
def test_grammar_buildings_are_left_unchanged(i):
    rng = np.random.default_rng([23, i])
    boxes = [box(b.category, b.center, b.size) for b in generate_building(sample_spec(rng, None), rng).boxes]
    settled = settle(boxes)
    assert settled.dropped == []
    assert same(settled.boxes, boxes)


def test_a_window_in_front_of_its_wall_is_moved_into_the_slab_at_the_walls_depth():
    window = box("window", (2, -4.8, 3.5), (1.2, 0.1, 1.4))
    settled = settle([*walls(), window])
    moved = windows_of(settled)[-1]
    assert moved.center == pytest.approx((2, -4, 3.5))
    assert moved.size == pytest.approx((1.2, 0.3, 1.4))
    assert settled.openings_snapped == 1


def test_a_slit_window_and_a_low_door_grow_to_the_grammars_smallest_keeping_sill_and_centre():
    slit = box("window", (2, -4, 3.5), (0.2, 0.3, 0.6))
    low_door = box("door", (-2, -4, 0.9), (0.7, 0.3, 1.8))
    settled = settle([*walls(), slit, low_door])
    window, door = settled.boxes[4], settled.boxes[5]
    assert window.size == pytest.approx((0.8, 0.3, 1.0)) and window.center[0] == pytest.approx(2)
    assert window.min[2] == pytest.approx(3.2)  # the sill stays
    assert door.size == pytest.approx((0.9, 0.3, 2.1)) and door.min[2] == pytest.approx(0.0)


def test_a_window_drawn_deeper_than_wide_turns_its_width_onto_the_wall():
    turned = box("window", (2, -4, 3.5), (0.5, 1.3, 1.4))  # 1.3 m along the front wall's normal
    settled = settle([*walls(), turned])
    assert windows_of(settled)[-1].size == pytest.approx((1.3, 0.3, 1.4))
    assert windows_of(settled)[-1].center == pytest.approx((2, -4, 3.5))


def test_a_missing_window_of_a_walls_grid_is_added_where_it_fits_and_said_so():
    # Two columns by two rows on the front wall, one place empty; a door under the right column
    # blocks the ground row there on the back wall, so nothing is added beside it.
    front = [box("window", (x, -4, z), (1.2, 0.3, 1.4)) for x, z in ((-2, 1.6), (2, 1.6), (-2, 4.6))]
    back = [
        box("window", (-2, 4, 4.6), (1.2, 0.3, 1.4)),
        box("window", (2, 4, 4.6), (1.2, 0.3, 1.4)),
        box("window", (-2, 4, 1.6), (1.2, 0.3, 1.4)),
        box("door", (2, 4, 1.05), (1.0, 0.3, 2.1)),
    ]
    settled = settle([*walls(), *front, *back])
    assert len(settled.boxes) == 12
    added = settled.boxes[-1]
    assert (
        added.category == "window"
        and added.center == pytest.approx((2, -4, 4.6))
        and added.size == pytest.approx((1.2, 0.3, 1.4))
    )
    assert [(a.id, a.reason) for a in settled.added] == [
        ("Window_0011", "completes the window grid of Wall_0000: the column of Window_0005, the row of Window_0006")
    ]
    assert settle(settled.boxes).boxes == settled.boxes


def test_a_wall_with_one_row_of_windows_gets_none_added():
    row = [box("window", (x, -4, 1.6), (1.2, 0.3, 1.4)) for x in (-3, 0, 3)]
    assert [a for a in settle([*walls(), *row]).added if a.category == "window"] == []


def tall_walls():
    """A 10 x 8 m ring of 0.3 m walls, 9 m tall, with floor slabs topping out at 3 and 6 m."""
    ring = [
        box("wall", (0, -4, 4.5), (10.3, 0.3, 9)),
        box("wall", (0, 4, 4.5), (10.3, 0.3, 9)),
        box("wall", (-5, 0, 4.5), (0.3, 8.3, 9)),
        box("wall", (5, 0, 4.5), (0.3, 8.3, 9)),
    ]
    return ring + [box("floor", (0, 0, z - 0.1), (9.7, 7.7, 0.2)) for z in (3.0, 6.0)]


def test_a_storey_a_windowed_wall_leaves_bare_gets_its_fullest_row_at_the_same_height():
    # The front's windows stand on the middle storey only; the ground storey has a door beside
    # where its row would go, the top storey nothing.
    row = [box("window", (x, -4, 4.6), (1.2, 0.3, 1.4)) for x in (-3, 0, 3)]
    door = box("door", (-1.5, -4, 1.05), (1.0, 0.3, 2.1))
    settled = settle([*tall_walls(), *row, door])
    added = settled.boxes[len(settled.boxes) - len(settled.added) :]
    assert [b.center for b in added] == [pytest.approx((x, -4, 7.6)) for x in (-3, 0, 3)]
    assert all(b.size == pytest.approx((1.2, 0.3, 1.4)) for b in added)
    assert settled.added[0].reason == "repeats Window_0006 on the storey at 6.00 m of Wall_0000"
    assert settle(settled.boxes).boxes == settled.boxes


def test_a_row_whose_storey_reads_tall_repeats_low_enough_to_fit_and_a_wall_without_floors_gets_none():
    # One slab at 3 m only: the upper storey reads 6 m tall and its window stands 4.1 m above
    # that floor; repeated into the 3 m ground storey it stands as high as fits under its ceiling.
    ring, slabs = tall_walls()[:4], tall_walls()[4:5]
    window = box("window", (0, -4, 7.8), (1.2, 0.3, 1.4))
    settled = settle([*ring, *slabs, window])
    assert [b.center for b in windows_of(settled)[1:]] == [pytest.approx((0, -4, 3.0 - 0.3 - 0.7))]
    assert [a.category for a in settle([*walls(), box("window", (0, -4, 4.6), (1.2, 0.3, 1.4))]).added] == ["door"]


def test_bare_storeys_counts_the_storeys_of_windowed_walls_that_have_no_opening():
    row = [box("window", (x, -4, 4.6), (1.2, 0.3, 1.4)) for x in (-3, 0, 3)]
    door = box("door", (-1.5, -4, 1.05), (1.0, 0.3, 2.1))
    assert bare_storeys([*tall_walls(), *row, door]) == (3, 1)  # the top storey
    assert bare_storeys([*tall_walls()[:4], *row, door]) == (0, 0)  # no slab: one storey
    assert bare_storeys([*tall_walls()[:4], *row, door], storeys=3) == (3, 1)
    assert bare_storeys(settle([*tall_walls(), *row, door]).boxes) == (3, 0)


def test_a_storey_tall_for_the_stated_storeys_is_cut_and_each_part_gets_the_row():
    # No slab at all: the 9 m walls read one storey unless the prompt says three.
    ring = tall_walls()[:4]
    row = [box("window", (x, -4, 1.7), (1.2, 0.3, 1.4)) for x in (-3, 3)]
    door = box("door", (0, -4, 1.05), (1.0, 0.3, 2.1))
    assert settle([*ring, *row, door]).added == []
    settled = settle([*ring, *row, door], storeys=3)
    assert sorted(b.center for b in windows_of(settled)[2:]) == [
        pytest.approx(c) for c in sorted((x, -4, z) for x in (-3, 3) for z in (4.7, 7.7))
    ]
    assert settled.added[0].reason.startswith("repeats Window_0004 on the storey at 3.00 m")
    assert settle(settled.boxes, storeys=3).boxes == settled.boxes


def test_a_repeated_row_takes_the_sill_of_the_buildings_windows_on_that_storey():
    # The back's upper row stands 1.3 m above its floor; the front's repeats there, not 1.0 m up.
    back = [box("window", (x, 4, z), (1.2, 0.3, 1.4)) for x in (-3, 3) for z in (1.7, 5.0)]
    front = [box("window", (x, -4, 1.7), (1.2, 0.3, 1.4)) for x in (-3, 3)]
    door = box("door", (0, -4, 1.05), (1.0, 0.3, 2.1))
    settled = settle([*tall_walls(), *back, *front, door])
    added = settled.boxes[len(settled.boxes) - len(settled.added) :]
    assert {round(b.min[2], 3) for b in added if b.center[1] < 0 and b.min[2] < 6} == {4.3}


def test_a_ribbon_running_into_its_corners_stops_at_the_walls_that_meet_it_and_one_a_hand_in_stays():
    ribbon = box("window", (0, -4, 1.6), (10.3, 0.3, 1.4))
    settled = settle([*walls(), ribbon])
    kept = windows_of(settled)[0]
    assert (kept.min[0], kept.max[0]) == (pytest.approx(-4.85), pytest.approx(4.85))
    near = box("window", (4.25, 4, 1.6), (1.4, 0.3, 1.4))  # 0.1 m into the right wall
    assert windows_of(settle([*walls(), near]))[0] == near


def test_a_narrow_window_in_a_row_widens_to_the_rows_widest_where_it_fits_and_a_shop_front_row_stays():
    row = [
        box("window", (-3, -4, 1.6), (1.4, 0.3, 1.4)),
        box("window", (0, -4, 1.6), (0.8, 0.3, 1.4)),
        box("window", (3, -4, 1.6), (1.0, 0.3, 1.4)),
    ]
    door = box("door", (0, 4, 1.05), (1.0, 0.3, 2.1))
    settled = settle([*walls(), *row, door])
    assert [round(w.size[0], 3) for w in windows_of(settled)] == [1.4, 1.4, 1.4]
    assert [w.center[0] for w in windows_of(settled)] == [pytest.approx(x) for x in (-3, 0, 3)]
    shop = [box("window", (-2, -4, 1.6), (4.0, 0.3, 1.4)), box("window", (3, -4, 1.6), (1.0, 0.3, 1.4))]
    assert windows_of(settle([*walls(), *shop, door])) == shop


def test_a_band_too_long_for_the_end_margins_repeats_where_it_runs():
    band = box("window", (0, -4, 4.6), (9.4, 0.3, 1.4))  # 0.15 m from the side walls' faces
    door = box("door", (0, 4, 1.05), (1.0, 0.3, 2.1))
    settled = settle([*tall_walls(), band, door])
    repeated = [w for w in windows_of(settled) if w.min[2] > 6]
    assert [(w.min[0], w.max[0], w.min[2]) for w in repeated] == [
        (pytest.approx(-4.7), pytest.approx(4.7), pytest.approx(6.0 + 4.6 - 0.7 - 3.0))
    ]


def test_a_door_halfway_up_its_facade_comes_down_to_the_ground_storey_floor_and_one_onto_a_balcony_stays():
    high = box("door", (-2, -4, 4.0), (1.0, 0.3, 2.2))  # its sill 2.9 m up
    settled = settle([*walls(), high])
    assert [d.min[2] for d in settled.boxes if d.category == "door"] == [pytest.approx(0.0)]
    raised = box("floor", (0, 0, 0.9), (9.7, 7.7, 0.2))  # a raised ground floor, its top 1.0 m up
    settled = settle([*walls(), raised, high])
    assert [d.min[2] for d in settled.boxes if d.category == "door"] == [pytest.approx(1.0)]
    balcony = box("balcony", (-2, -4.85, 2.8), (2.0, 1.4, 0.2))  # its top at the door's sill
    settled = settle([*walls(), high, balcony])
    assert [d.min[2] for d in settled.boxes if d.category == "door"] == [pytest.approx(2.9)]


def test_a_balcony_on_the_ground_storey_goes_and_one_a_storey_up_stays():
    low = box("balcony", (2, -4.85, 1.9), (2.0, 1.4, 0.2))  # its base 1.8 m up
    up = box("balcony", (-2, -4.85, 3.1), (2.0, 1.4, 0.2))  # its base 3.0 m up
    settled = settle([*walls(), low, up])
    assert [b.center[2] for b in settled.boxes if b.category == "balcony"] == [pytest.approx(3.1)]
    assert [d.reason for d in settled.dropped if d.category == "balcony"] == ["starts 1.8 m up, on the ground storey"]


def test_a_window_with_no_room_at_its_width_takes_the_grammars_smallest_before_it_is_dropped():
    # 0.9 m free between a band and a window: the 1.4 m window overlapping the band fits there at 0.8 m.
    band = box("window", (-1.525, -4, 1.6), (6.05, 0.3, 1.4))
    right = box("window", (3.775, -4, 1.6), (1.55, 0.3, 1.4))
    squeezed = box("window", (1.7, -4, 1.6), (1.4, 0.3, 1.4))
    settled = settle([*walls(), band, right, squeezed])
    assert settled.dropped == []
    assert windows_of(settled)[-1].min[0] == pytest.approx(1.8) and windows_of(settled)[-1].size[0] == pytest.approx(
        0.8
    )


def test_windows_a_storey_apart_and_a_little_off_each_others_column_line_up_but_a_band_does_not():
    ground = [box("window", (x, -4, 1.6), (1.2, 0.3, 1.4)) for x in (-3, 0, 3)]
    upper = [box("window", (x, -4, 4.6), (1.2, 0.3, 1.4)) for x in (-2.6, 3.5)]
    band = box("window", (0.4, 4, 4.6), (7.0, 0.3, 1.4))  # on the back wall
    back = box("window", (0, 4, 1.6), (1.2, 0.3, 1.4))
    settled = settle([*walls(), *ground, *upper, band, back])
    assert [b.center[0] for b in settled.boxes[7:9]] == pytest.approx([-3, 3])
    assert settled.boxes[9].center[0] == pytest.approx(0.4) and settled.boxes[10].center[0] == pytest.approx(0)
    assert settle(settled.boxes).boxes == settled.boxes


def test_a_window_past_the_walls_top_is_clamped_into_the_face():
    settled = settle([*walls(), box("window", (2, -4, 6.2), (1.2, 0.3, 1.4))])
    assert windows_of(settled)[-1].max[2] == pytest.approx(6.0)
    assert windows_of(settled)[-1].size[2] == pytest.approx(1.4)


def test_an_opening_far_from_every_wall_is_dropped_and_said_so():
    settled = settle([*walls(), box("window", (2, -9, 3.5), (1.2, 0.3, 1.4))])
    assert len(settled.boxes) == 4
    assert [(d.id, d.reason) for d in settled.dropped] == [("Window_0004", "4.7 m from the nearest wall")]


def test_an_open_corner_closes_and_a_hovering_roof_sits_down():
    gappy = walls(right_x=6.2)  # the right wall stands 1.2 m off the corners
    roof = box("roof", (0, 0, 7.0), (11, 9, 1.0))  # 0.5 m above the walls' top
    settled = settle([*gappy, roof])
    readings = wall_roof_readings(settled.boxes)
    assert readings["wall_ends_met"] == readings["wall_ends"] == 8
    assert readings["roofs_on_walls"] == 1
    assert settled.boxes[-1].min[2] == pytest.approx(6.0)


def test_a_roof_the_walls_pierce_far_goes_up_onto_them_and_a_porch_roof_stays():
    tall = [
        box("wall", (0, -4, 8), (10.3, 0.3, 16)),
        box("wall", (0, 4, 8), (10.3, 0.3, 16)),
        box("wall", (-5, 0, 8), (0.3, 8.3, 16)),
        box("wall", (5, 0, 8), (0.3, 8.3, 16)),
    ]
    roof = box("roof", (0, 0, 10.25), (10.6, 8.6, 0.5))  # 5.5 m below the walls' top
    porch_roof = box("roof", (0, -5.2, 3.1), (3, 2.4, 0.2))  # over the front door, on pillars
    pillars = [box("pillar", (x, -6.2, 1.5), (0.2, 0.2, 3.0)) for x in (-1.3, 1.3)]
    settled = settle([*tall, roof, porch_roof, *pillars])
    assert settled.boxes[4].min[2] == pytest.approx(16.0)
    assert settled.boxes[5].min[2] == pytest.approx(3.0)


def test_a_duplicate_wall_is_merged_and_reported():
    twin = box("wall", (0.1, -4.05, 3), (9.8, 0.3, 5.9))
    settled = settle([*walls(), twin])
    assert len(settled.boxes) == 4
    assert settled.dropped[0].id == "Wall_0004"
    assert "Wall_0000" in settled.dropped[0].reason


def test_settling_twice_changes_nothing():
    rng = np.random.default_rng(4)
    messy = [*walls(right_x=6.0), box("wall", (0.2, -3.9, 3), (9.0, 0.3, 6)), box("roof", (0, 0, 7.5), (11, 9, 1))]
    messy += [
        box("window", (rng.uniform(-6, 6), rng.uniform(-6, 6), rng.uniform(1, 5)), (1.2, 0.3, 1.4)) for _ in range(12)
    ]
    once = settle(messy)
    twice = settle(once.boxes)
    assert twice.dropped == []
    assert same(twice.boxes, once.boxes, atol=1e-9)


def test_an_upper_slab_reaching_out_of_the_walls_is_clipped_and_the_plinth_left():
    plinth = box("floor", (0, 0, 0.1), (13, 11, 0.2))  # at the ground: left as it is
    shelf = box("floor", (1.5, 0, 3.1), (12, 7.7, 0.2))  # 2.5 m out past the right wall
    stray = box("floor", (12, 0, 3.1), (3, 3, 0.2))  # wholly outside the walls
    settled = settle([*walls(), plinth, shelf, stray])
    assert settled.boxes[4].size == pytest.approx((13, 11, 0.2))
    assert settled.boxes[5].min[0] == pytest.approx(-4.5) and settled.boxes[5].max[0] == pytest.approx(5.15 - 0.3)
    assert settled.floors_clipped == 1
    assert [(d.id, d.reason) for d in settled.dropped] == [("Floor_0006", "outside the walls' plan")]


def test_side_walls_crossing_a_middle_wall_are_not_cut_to_stubs():
    """The sampled tenement that became a sheet: its front and back walls drawn down the middle of
    the plan, and both ends of each side wall cut onto that one wall, leaving 0.05 m posts."""
    middle = box("wall", (0, -0.2, 8), (4.8, 0.22, 16))
    left, right = box("wall", (-2.4, -0.3, 8), (0.3, 5.7, 16)), box("wall", (2.4, -0.2, 8), (0.3, 5.6, 16))
    settled = settle([middle, left, right])
    lengths = [max(b.size[:2]) for b in settled.boxes]
    assert min(lengths) >= MIN_WALL_LENGTH_M
    assert settled.sides_added == 1  # the back, across the two side walls
    lo, hi = np.min([b.min for b in settled.boxes], axis=0), np.max([b.max for b in settled.boxes], axis=0)
    assert hi[1] - lo[1] == pytest.approx(2.91)
    readings = wall_roof_readings(settled.boxes)
    assert readings["wall_ends_met"] == readings["wall_ends"]


def test_a_wall_overshooting_its_corner_a_little_is_cut_back_onto_it():
    overshooting = walls()
    overshooting[2] = box("wall", (-5, -0.2, 3), (0.3, 8.7, 6))  # 0.4 m past the front wall
    settled = settle(overshooting)
    assert settled.boxes[2].min[1] == pytest.approx(-4.15)
    assert settled.corners_closed == 1


def test_a_floor_sampled_as_a_stack_of_thin_slabs_keeps_one_slab():
    slabs = [box("floor", (0, 0, top - 0.1), (9.7, 7.7, 0.2)) for top in (3.2, 3.5, 3.9)]
    slabs[1] = box("floor", (0.25, 0, 3.4), (9.2, 7.7, 0.2))
    upper = box("floor", (0, 0, 5.8), (9.7, 7.7, 0.2))  # a storey up: kept
    settled = settle([*walls(), *slabs, upper])
    assert [b.max[2] for b in settled.boxes if b.category == "floor"] == pytest.approx([3.2, 5.9])
    assert sorted((d.id, d.kind) for d in settled.dropped) == [("Floor_0005", "duplicate"), ("Floor_0006", "duplicate")]
    assert all("Floor_0004" in d.reason for d in settled.dropped)


def test_a_slab_standing_apart_from_the_walls_is_dropped_and_a_deck_against_them_kept():
    deck = box("floor", (0, -5.65, 0.1), (4, 3, 0.2))  # against the front wall
    apart = box("floor", (0, -9.25, 0.1), (4, 2, 0.2))  # 4.1 m in front of it
    settled = settle([*walls(), deck, apart])
    assert [b.category for b in settled.boxes] == ["wall"] * 4 + ["floor"]
    assert [(d.id, d.reason) for d in settled.dropped] == [
        ("Floor_0005", "touches no wall: 4.1 m from the nearest wall")
    ]


def test_a_house_drawn_with_only_its_front_and_back_gets_its_sides():
    front, back = box("wall", (0, -4, 3), (10.3, 0.3, 6)), box("wall", (0, 4, 3), (10.3, 0.3, 6))
    settled = settle([front, back])
    assert settled.sides_added == 2 and len(settled.boxes) == 4
    assert settled.source_index == [0, 1, 2, 3]
    assert [(a.id, a.category) for a in settled.added] == [("Wall_0002", "wall"), ("Wall_0003", "wall")]
    assert all(a.reason == "the side wall closing the open end between Wall_0000 and Wall_0001" for a in settled.added)
    layout = build_rule_layout(
        settled.boxes,
        prompt="",
        seed=0,
        generator=Generator(source="user"),
        box_indices=settled.source_index,
        added=settled.added,
    )
    assert [a.id for a in layout.added] == ["Wall_0002", "Wall_0003"]
    assert {c.id for c in layout.components} >= {"Wall_0002", "Wall_0003"}
    readings = wall_roof_readings(settled.boxes)
    assert readings["wall_ends_met"] == readings["wall_ends"] == 8
    assert settle(settled.boxes).sides_added == 0


def test_openings_that_nearly_share_a_sill_head_or_column_are_aligned():
    # Three windows on the front wall (slab y in -4.15..-3.85), sills and heads a few cm apart;
    # the upper one is nearly above the first; the fourth, a door, is another category.
    front = [
        box("window", (-3.0, -4.0, 1.6), (1.2, 0.3, 1.4)),
        box("window", (0.0, -4.0, 1.7), (1.2, 0.3, 1.4)),
        box("window", (3.0, -4.0, 1.55), (1.2, 0.3, 1.3)),
        box("window", (-2.95, -4.0, 4.6), (1.2, 0.3, 1.4)),
        box("door", (1.5, -4.0, 1.05), (1.0, 0.3, 2.1)),
    ]
    settled = settle([*walls(), *front])
    windows = [b for b in settled.boxes if b.category == "window"]
    assert {round(float(b.min[2]), 6) for b in windows[:3]} == {0.9}  # the median sill
    assert len({round(float(b.max[2]), 6) for b in windows[:3]}) == 1
    assert windows[3].center[0] == pytest.approx(windows[0].center[0]) == pytest.approx(-2.975)  # their median
    assert windows[3].min[2] == pytest.approx(3.9)  # a storey up: its own sill
    door = next(b for b in settled.boxes if b.category == "door")
    assert door.min[2] == pytest.approx(0.0) and door.max[2] == pytest.approx(2.1)
    assert settled.openings_aligned == 4
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)


def test_alignment_takes_a_fixed_openings_values():
    layout = [
        *walls(),
        box("window", (-3.0, -4.0, 1.6), (1.2, 0.3, 1.4)),
        box("window", (0.0, -4.0, 1.75), (1.2, 0.3, 1.4)),
    ]
    settled = settle(layout, fixed={5})
    assert settled.boxes[5].min[2] == pytest.approx(1.05) and settled.boxes[4].min[2] == pytest.approx(1.05)


def test_of_two_overlapping_openings_on_a_wall_the_smaller_moves_to_the_nearest_free_place():
    big, small = box("window", (-2.0, -4.0, 1.6), (1.6, 0.3, 1.4)), box("window", (-1.0, -4.0, 1.3), (0.8, 0.3, 1.2))
    door = box("door", (2.0, -4.0, 1.05), (1.0, 0.3, 2.1))  # on the same wall, clear of both
    settled = settle([*walls(), big, small, door])
    assert settled.dropped == [] and settled.openings_moved == 1
    moved = settled.boxes[5]
    assert moved.min[0] == pytest.approx(-1.2 + 0.3)  # a pier's width right of the big one
    assert moved.min[2] == pytest.approx(settled.boxes[4].min[2]) == pytest.approx(0.8)  # the sills aligned, then
    assert moved.max[2] == pytest.approx(small.max[2])  # moved at its own height
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)
    held = settle([*walls(), big, small, door], fixed={5})  # a fixed one stays; the other moves
    assert same([held.boxes[5]], [small], atol=1e-9) and held.boxes[4].max[0] <= small.min[0] - 0.3 + 1e-6


def test_an_overlapping_opening_with_no_free_place_on_its_wall_is_dropped():
    short = [
        box("wall", (0, -4, 3), (3.3, 0.3, 6)),
        box("wall", (0, 4, 3), (3.3, 0.3, 6)),
        box("wall", (-1.5, 0, 3), (0.3, 8.3, 6)),
        box("wall", (1.5, 0, 3), (0.3, 8.3, 6)),
    ]
    big, small = box("window", (0.0, -4.0, 1.6), (1.6, 0.3, 1.4)), box("window", (0.5, -4.0, 1.3), (0.8, 0.3, 1.2))
    settled = settle([*short, big, small])
    assert [(d.id, d.kind, d.reason) for d in settled.dropped] == [
        ("Window_0005", "overlapping", "overlaps Window_0004 on Wall_0000, with no free place on that wall")
    ]


def test_a_small_roof_standing_within_a_larger_one_on_the_same_base_is_dropped():
    main_roof, small = box("roof", (0, 0, 7.0), (10.6, 8.6, 2.0)), box("roof", (1, 1, 7.4), (4.0, 3.0, 2.8))
    porch = box("roof", (0, -5.5, 3.1), (3.0, 2.0, 0.2))  # its own base, lower down: kept
    settled = settle([*walls(), main_roof, small, porch])
    assert [(d.id, d.kind, d.reason) for d in settled.dropped] == [
        ("Roof_0005", "duplicate", "stands within Roof_0004 in plan")
    ]
    assert len([b for b in settled.boxes if b.category == "roof"]) == 2


def test_of_two_roofs_one_over_the_other_the_one_resting_on_the_walls_is_kept():
    resting, hovering = box("roof", (0, 0, 7.0), (10.6, 8.6, 2.0)), box("roof", (0, 0, 10.5), (11.0, 9.0, 2.0))
    settled = settle([*walls(), hovering, resting])  # 3.5 m up: too far to seat, and larger
    assert [(d.id, d.reason) for d in settled.dropped] == [("Roof_0004", "stands within Roof_0005 in plan")]
    assert [b.min[2] for b in settled.boxes if b.category == "roof"] == [pytest.approx(6.0)]


def test_a_pillar_under_no_roof_is_dropped_and_a_porch_pillar_kept():
    roof, porch_roof = box("roof", (0, 0, 7.0), (10.6, 8.6, 2.0)), box("roof", (0, -5.5, 3.1), (3.0, 2.0, 0.2))
    porch, stray = box("pillar", (1.2, -6.2, 1.5), (0.3, 0.3, 3.0)), box("pillar", (0, 7.5, 1.5), (0.3, 0.3, 3.0))
    settled = settle([*walls(), roof, porch_roof, porch, stray])
    assert [(d.id, d.kind, d.reason) for d in settled.dropped] == [("Pillar_0007", "unattached", "under no roof")]
    assert settle([*walls(), roof, porch_roof, stray], fixed={6}).dropped == []


def test_a_pillar_short_of_its_porch_roof_reaches_it_and_one_far_below_the_main_roof_is_dropped():
    roof, porch_roof = box("roof", (0, 0, 7.0), (10.6, 8.6, 2.0)), box("roof", (0, -5.5, 3.1), (3.0, 2.0, 0.2))
    carrying = box("pillar", (-1.2, -6.2, 1.5), (0.3, 0.3, 3.0))  # the porch roof sits on it at 3.0 m
    short = box("pillar", (1.2, -6.2, 1.2), (0.3, 0.3, 2.4))  # its twin stops 0.6 m short
    post = box("pillar", (-4.0, -4.6, 1.2), (0.3, 0.3, 2.4))  # under the main roof's eaves, 3.6 m short
    settled = settle([*walls(), roof, porch_roof, carrying, short, post])
    assert settled.boxes[7].max[2] == pytest.approx(3.0) and settled.boxes[7].min[2] == pytest.approx(0.0)
    assert settled.pillars_seated == 1
    assert [(d.id, d.reason) for d in settled.dropped] == [
        ("Pillar_0008", "carries no roof: the nearest roof over it starts 3.6 m above its top")
    ]


def test_two_pillars_in_front_of_a_wall_under_no_roof_get_the_porch_roof_the_grammar_builds():
    roof = box("roof", (0, 0, 7.0), (10.6, 8.6, 2.0))
    pillars = [box("pillar", (x, -6.4, 1.4), (0.3, 0.3, h)) for x, h in ((-1.5, 2.8), (1.5, 2.6))]
    settled = settle([*walls(), roof, *pillars])
    assert settled.dropped == []
    porch = settled.boxes[-1]
    assert porch.category == "roof"
    assert porch.min == pytest.approx((-1.65, -6.55, 2.75)) and porch.max == pytest.approx((1.65, -4.15, 3.05))
    assert [b.max[2] for b in settled.boxes[5:7]] == pytest.approx([2.75, 2.75])  # their median top
    assert [(a.id, a.reason) for a in settled.added] == [
        ("Roof_0007", "the porch roof on Pillar_0005, Pillar_0006 in front of Wall_0000")
    ]
    assert settle(settled.boxes).boxes == settled.boxes


def test_a_pillar_drawn_above_the_porch_roofs_base_leaves_the_porch_and_is_dropped():
    roof = box("roof", (0, 0, 7.0), (10.6, 8.6, 2.0))
    pillars = [
        box("pillar", (x, -6.4, z), (0.3, 0.3, h)) for x, z, h in ((-1.5, 1.4, 2.8), (1.5, 1.3, 2.6), (0.0, 3.75, 1.5))
    ]  # 3.0 to 4.5 m up
    settled = settle([*walls(), roof, *pillars])
    assert [(d.id, d.reason) for d in settled.dropped] == [("Pillar_0007", "under no roof")]
    assert [(a.id, a.reason) for a in settled.added] == [
        ("Roof_0008", "the porch roof on Pillar_0005, Pillar_0006 in front of Wall_0000")
    ]
    assert all(b.size[2] > 0 for b in settled.boxes)


def test_a_hovering_pillar_under_the_eaves_stands_on_the_ground_and_the_roof_grows_over_it():
    roof = box("roof", (0, 0, 7.0), (10.6, 8.6, 2.0))  # base at 6.0 m, plan to y = -4.3
    pillar = box("pillar", (0, -4.8, 3.2), (0.4, 0.4, 4.8))  # 0.8 to 5.6 m, out to y = -5.0
    settled = settle([*walls(), roof, pillar])
    assert settled.boxes[5].min[2] == pytest.approx(0.0) and settled.boxes[5].max[2] == pytest.approx(6.0)
    assert settled.boxes[4].min[1] == pytest.approx(-5.0)
    assert settle(settled.boxes).boxes == settled.boxes


def test_a_pillar_poking_out_of_a_held_roof_steps_in_under_it():
    # The second pass holds the first pass's roof: it cannot grow over a pillar sampled beside it.
    roof = box("roof", (0, 0, 7.0), (10.6, 8.6, 2.0))  # plan to y = -4.3
    pillar = box("pillar", (0, -4.8, 3.0), (0.4, 0.4, 6.0))  # out to y = -5.0
    settled = settle([*walls(), roof, pillar], fixed={0, 1, 2, 3, 4})
    assert settled.boxes[4] == roof
    assert settled.boxes[5].min[1] == pytest.approx(-4.3) and settled.boxes[5].max[2] == pytest.approx(6.0)


def test_a_stair_hovering_on_the_facade_comes_down_to_the_ground_and_one_on_a_terrace_stays():
    hovering = box("stair", (2, -5.0, 3.0), (1.5, 1.6, 0.7))  # 2.65 m up, on nothing
    deck = box("floor", (-2, -5.5, 0.25), (3, 2.6, 0.5))
    on_deck = box("stair", (-2, -5.5, 0.85), (1.2, 1.0, 0.7))  # stands on the deck's top
    settled = settle([*roofed(), hovering, deck, on_deck])
    assert settled.stairs_grounded == 1
    assert settled.boxes[5].min[2] == pytest.approx(0.0) and settled.boxes[5].size == pytest.approx((1.5, 1.6, 0.7))
    assert settled.boxes[7] == on_deck
    assert settle(settled.boxes).boxes == settled.boxes


def test_a_box_sunk_below_the_ground_is_lifted_onto_it():
    slab = box("floor", (0, 0, -0.6), (9.8, 7.8, 0.4))  # 0.8 m into the ground
    settled = settle([*walls(), slab], fixed={0, 1, 2, 3})
    assert settled.boxes_lifted == 1
    assert settled.boxes[4].min[2] == pytest.approx(0.0) and settled.boxes[4].size[2] == pytest.approx(0.4)
    assert settle(settled.boxes, fixed={0, 1, 2, 3}).boxes_lifted == 0


def test_a_wall_thicker_than_any_wall_is_thinned_keeping_its_outer_face():
    ring = walls()
    ring[0] = box("wall", (0, -3.6, 3), (10.3, 1.1, 6))  # front wall 1.1 m thick, outer face y = -4.15
    window = box("window", (0, -3.6, 1.5), (1.2, 1.1, 1.4))
    settled = settle([*ring, window])
    front = settled.boxes[0]
    assert settled.walls_thinned == 1
    assert front.min[1] == pytest.approx(-4.15) and front.size[1] == pytest.approx(0.3)
    assert settled.boxes[4].size[1] == pytest.approx(0.3) and settled.boxes[4].min[1] == pytest.approx(-4.15)


def test_overlapping_openings_on_an_added_side_wall_are_reported():
    front, back = box("wall", (0, -4, 3), (10.3, 0.3, 6)), box("wall", (0, 4, 3), (10.3, 0.3, 6))
    # Two overlapping windows where the missing right-hand wall (x = 5) will be added.
    big, small = box("window", (5.0, 0.0, 1.6), (0.3, 6.0, 1.4)), box("window", (5.0, 3.0, 1.4), (0.3, 0.8, 1.0))
    settled = settle([front, back, big, small])
    assert settled.sides_added == 2
    overlapping = [d for d in settled.dropped if d.kind == "overlapping"]
    assert [(d.id, d.reason) for d in overlapping] == [
        ("Window_0003", "overlaps Window_0002 on the side wall added there, with no free place on that wall")
    ]


def bay_house():
    """A 10 x 8 m house whose left side stands open between two cross walls (y = -1 and y = 2):
    the left wall is in two pieces, 3 m apart."""
    return [
        box("wall", (0, -4, 3), (10.3, 0.3, 6)),
        box("wall", (0, 4, 3), (10.3, 0.3, 6)),
        box("wall", (5, 0, 3), (0.3, 8.3, 6)),
        box("wall", (-5, -2.5, 3), (0.3, 3.3, 6)),
        box("wall", (-5, 3.0, 3), (0.3, 2.3, 6)),
        box("wall", (0, -1, 3), (10.3, 0.3, 6)),
        box("wall", (0, 2, 3), (10.3, 0.3, 6)),
    ]


def test_a_facade_open_between_two_cross_walls_under_the_roof_is_closed():
    roof = box("roof", (0, 0, 7.0), (10.8, 8.8, 2.0))
    settled = settle([*bay_house(), roof])
    assert settled.facades_closed == 1 and settled.added == [] and settled.dropped == []
    left = settled.boxes[3]
    assert left.min[1] == pytest.approx(-4.15) and left.max[1] == pytest.approx(1.85)  # across to the cross wall
    assert left.min[0] == pytest.approx(-5.15) and left.size[0] == pytest.approx(0.3)
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)


def test_a_notch_that_no_roof_covers_stays_open():
    front_roof, back_roof = box("roof", (0, -2.5, 7.0), (10.8, 3.4, 2.0)), box("roof", (0, 3.0, 7.0), (10.8, 2.4, 2.0))
    layout = [*bay_house(), front_roof, back_roof]
    settled = settle(layout)
    assert settled.facades_closed == 0
    assert same(settled.boxes, layout)


def test_a_stretch_stopped_only_by_cross_walls_gets_a_wall_of_its_own():
    # The right side: its wall pieces end at the cross walls' faces (y = -1.15 and y = 2.15), so
    # the 2.7 m between the cross walls touches no piece of it.
    ring = [
        box("wall", (0, -4, 3), (10.3, 0.3, 6)),
        box("wall", (0, 4, 3), (10.3, 0.3, 6)),
        box("wall", (-5, 0, 3), (0.3, 8.3, 6)),
        box("wall", (5, -2.65, 3), (0.3, 3.0, 6)),
        box("wall", (5, 3.15, 3), (0.3, 2.0, 6)),
        box("wall", (0, -1, 3), (10.3, 0.3, 6)),
        box("wall", (0, 2, 3), (10.3, 0.3, 6)),
    ]
    settled = settle([*ring, box("roof", (0, 0, 7.0), (10.8, 8.8, 2.0))])
    assert settled.facades_closed == 1
    assert [(a.id, a.reason) for a in settled.added] == [
        ("Wall_0008", "the wall closing the open facade under the roof between Wall_0005 and Wall_0006")
    ]
    new = settled.boxes[-1]
    assert new.min[1] == pytest.approx(-0.85) and new.max[1] == pytest.approx(1.85)
    assert new.max[0] == pytest.approx(5.15) and new.size[0] == pytest.approx(0.3)
    assert new.min[2] == pytest.approx(0.0) and new.max[2] == pytest.approx(6.0)


def test_a_facade_set_back_under_a_roofs_open_edge_comes_out_to_it_with_its_window_and_closes_it():
    # As best of 8 drew a block of flats: the right wall 1.4 m inside the roof's edge and stopping
    # 5 m short of the back wall, which runs on past it to the edge: half the right side stands open.
    ring = [
        box("wall", (-0.7, -4, 3), (8.9, 0.3, 6)),
        box("wall", (0, 4, 3), (10.3, 0.3, 6)),
        box("wall", (-5, 0, 3), (0.3, 8.3, 6)),
        box("wall", (3.6, -2.575, 3), (0.3, 3.15, 6)),
    ]
    window = box("window", (3.6, -2.5, 3.5), (0.3, 1.2, 1.4))
    balcony = box("balcony", (4.35, -2.5, 2.7), (1.2, 1.6, 0.2))  # on its outer face
    roof = box("roof", (0, 0, 7.0), (10.8, 8.8, 2.0))
    settled = settle([*ring, window, balcony, roof])
    assert settled.roof_edges_closed >= 1 and settled.dropped == []
    assert [a.category for a in settled.added] == ["railing", "door"]  # the balcony's, the house's
    right, moved, hung = settled.boxes[3], settled.boxes[4], settled.boxes[5]
    assert right.min[0] == pytest.approx(4.85) and right.max[0] == pytest.approx(5.15)  # on the roof's eaves line
    assert right.min[1] == pytest.approx(-4.15) and right.max[1] == pytest.approx(4.15)  # across the open stretch
    assert moved.center == pytest.approx((5.0, -2.5, 3.5))  # its window came along
    assert hung.center == pytest.approx((5.75, -2.5, 2.7))  # and its balcony
    assert settled.boxes[0].max[0] == pytest.approx(5.15)  # the front meets it
    assert wall_roof_readings(settled.boxes)["wall_ends_met"] == 8
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)


def test_a_roofs_edge_with_no_wall_near_gets_a_facade_of_its_own():
    # As best of 8 drew a ten-storey office: front and back stop half-way, a cross wall runs the
    # whole width, and nothing stands under the roof's right half.
    ring = [
        box("wall", (-2.575, -4, 3), (5.15, 0.3, 6)),
        box("wall", (-2.575, 4, 3), (5.15, 0.3, 6)),
        box("wall", (-5, 0, 3), (0.3, 8.3, 6)),
        box("wall", (0, 0, 3), (10.3, 0.3, 6)),
    ]
    settled = settle([*ring, box("roof", (0, 0, 7.0), (10.8, 8.8, 2.0))])
    added = {a.reason: settled.boxes[settled.source_index.index(int(a.id.split("_")[1]))] for a in settled.added}
    right = added["the facade under the open edge of Roof_0004"]
    assert right.min[0] == pytest.approx(4.85) and right.max[0] == pytest.approx(5.15)
    assert right.min[1] == pytest.approx(-4.15) and right.max[1] == pytest.approx(4.15)
    assert right.min[2] == pytest.approx(0.0) and right.max[2] == pytest.approx(6.0)
    assert settled.boxes[0].max[0] == pytest.approx(5.15) and settled.boxes[1].max[0] == pytest.approx(5.15)
    readings = wall_roof_readings(settled.boxes)
    assert readings["wall_ends_met"] == readings["wall_ends"]
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)


def test_a_wing_drawn_without_its_roof_gets_a_flat_one_and_a_shell_with_no_roof_none():
    # A roofed 10 x 8 m block and, behind it, a 4 m deep wing of three walls 4.5 m tall, roofless.
    wing = [
        box("wall", (0, 8, 2.25), (10.3, 0.3, 4.5)),
        box("wall", (-5, 6, 2.25), (0.3, 4.3, 4.5)),
        box("wall", (5, 6, 2.25), (0.3, 4.3, 4.5)),
    ]
    settled = settle([*roofed(), *wing])
    added = [a for a in settled.added if a.category == "roof"]
    assert [a.reason for a in added] == ["the roof over Wall_0005, Wall_0006, Wall_0007, under none"]
    # Its roof reaches over the block's back wall, so it seats on that wall's top, and the
    # wing's walls rise to it (the walls say how tall a roof stands).
    roof = settled.boxes[-1]
    assert roof.min[2] == pytest.approx(6.0) and roof.size[2] == pytest.approx(0.3)
    assert roof.max[1] == pytest.approx(8.15) and roof.min[0] == pytest.approx(-5.15)
    assert all(b.max[2] == pytest.approx(6.0) for b in settled.boxes[5:8])
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)
    assert [a for a in settle([*walls(), *wing]).added if a.category == "roof"] == []


def test_a_facade_the_step_adds_takes_the_windows_of_the_facade_across():
    ring = [
        box("wall", (-2.575, -4, 3), (5.15, 0.3, 6)),
        box("wall", (-2.575, 4, 3), (5.15, 0.3, 6)),
        box("wall", (-5, 0, 3), (0.3, 8.3, 6)),
        box("wall", (0, 0, 3), (10.3, 0.3, 6)),
    ]
    left = [box("window", (-5, y, 3.5), (0.3, 1.2, 1.4)) for y in (-2.5, 2.5)]
    settled = settle([*ring, *left, box("roof", (0, 0, 7.0), (10.8, 8.8, 2.0))])
    copied = {
        a.reason: settled.boxes[settled.source_index.index(int(a.id.split("_")[1]))]
        for a in settled.added
        if a.category == "window"
    }
    assert sorted(copied) == [
        f"takes Window_000{i} from the facade across, onto the side wall added there" for i in (4, 5)
    ]
    assert sorted(b.center for b in copied.values()) == [pytest.approx((5.0, y, 3.5)) for y in (-2.5, 2.5)]
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)


def test_the_seam_between_two_units_roofs_is_no_open_edge():
    # The grammar's terrace: two units under their own roofs 0.8 m apart, no party wall.
    ring = [
        box("wall", (-2.5, -4, 3), (5.0, 0.3, 6)),
        box("wall", (2.5, -4, 3), (5.0, 0.3, 6)),
        box("wall", (-2.5, 4, 3), (5.0, 0.3, 6)),
        box("wall", (2.5, 4, 3), (5.0, 0.3, 6)),
        box("wall", (-5, 0, 3), (0.3, 8.3, 6)),
        box("wall", (5, 0, 3), (0.3, 8.3, 6)),
    ]
    roofs = [box("roof", (-2.55, 0, 6.2), (4.3, 7.7, 0.4)), box("roof", (2.55, 0, 6.2), (4.3, 7.7, 0.4))]
    settled = settle([*ring, *roofs])
    assert settled.roof_edges_closed == 0 and same(settled.boxes, [*ring, *roofs])


def test_a_wall_below_its_roof_is_raised_to_it_and_one_on_nothing_lowered():
    ring = walls()
    ring[0] = box("wall", (0, -4, 2), (10.3, 0.3, 4))  # the front stops 2 m short of the roof
    ring[3] = box("wall", (5, 0, 3.6), (0.3, 8.3, 4.8))  # the right one hovers 1.2 m up
    plinth = box("floor", (0, 0, 0.15), (10.3, 8.3, 0.3))
    settled = settle([*ring, plinth, box("roof", (0, 0, 7.0), (10.8, 8.8, 2.0))])
    assert settled.walls_raised == 1 and settled.walls_lowered == 1
    assert settled.boxes[0].max[2] == pytest.approx(6.0) and settled.boxes[0].min[2] == pytest.approx(0.0)
    assert settled.boxes[3].min[2] == pytest.approx(0.3) and settled.boxes[3].max[2] == pytest.approx(6.0)
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)


def test_a_roof_short_of_its_back_wall_widens_over_it_and_the_wall_rises_to_it():
    ring = walls()
    ring[1] = box("wall", (0, 4, 2), (10.3, 0.3, 4))  # the back wall, 2 m short of the roof
    roof = box("roof", (0, -1, 6.15), (10.6, 6.6, 0.3))  # stops 1.7 m before the back wall
    settled = settle([*ring, roof])
    assert settled.roofs_widened == 1 and settled.walls_raised == 1
    widened = settled.boxes[-1]
    assert widened.max[1] == pytest.approx(4.15) and widened.min[1] == pytest.approx(-4.3)
    assert settled.boxes[1].max[2] == pytest.approx(6.0)
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)


def test_a_roof_far_wider_than_its_walls_is_trimmed_to_its_eaves_and_a_porch_roof_is_not():
    ring = walls()  # outer faces x -5.15..5.15, y -4.15..4.15
    dome = box("roof", (0, 0, 8), (18.3, 8.6, 4))  # 4 m past the side walls, 0.15 m past the others
    porch_roof = box("roof", (0, -5.6, 3.15), (4, 2.9, 0.3))  # from the front wall out to its pillars
    pillars = [box("pillar", (x, -6.85, 1.5), (0.4, 0.4, 3)) for x in (-1.8, 1.8)]
    settled = settle([*ring, dome, porch_roof, *pillars])
    assert settled.roofs_trimmed == 1
    trimmed, porch = settled.boxes[4], settled.boxes[5]
    assert trimmed.min[0] == pytest.approx(-5.9) and trimmed.max[0] == pytest.approx(5.9)
    assert trimmed.min[1] == pytest.approx(-4.3) and trimmed.max[1] == pytest.approx(4.3)  # within its eaves: kept
    assert same([porch], [porch_roof])
    assert same(settle(settled.boxes).boxes, settled.boxes, atol=1e-9)


def test_a_roof_trimmed_to_its_eaves_is_not_trimmed_again_for_float32_rounding():
    shift = np.array([2.77, 0, 0])  # an offset at which float32 rounds past the eaves
    ring = [box("wall", np.array(w.center) + shift, w.size) for w in walls()]
    settled = settle([*ring, box("roof", shift + (0, 0, 8), (18.3, 8.6, 4))])
    assert settled.roofs_trimmed == 1
    assert settle(settled.boxes).roofs_trimmed == 0


def test_an_upper_tier_on_its_terrace_and_a_held_wall_stay_as_they_are():
    podium = walls()
    terrace = box("floor", (0, 0, 5.85), (9.7, 7.7, 0.3))  # its top at 6 m, as the grammar lays it
    tier = [
        box("wall", (0, -2, 8.75), (6.3, 0.3, 5.5)),
        box("wall", (0, 2, 8.75), (6.3, 0.3, 5.5)),
        box("wall", (-3, 0, 8.75), (0.3, 4.3, 5.5)),
        box("wall", (3, 0, 8.75), (0.3, 4.3, 5.5)),
    ]
    layout = [*podium, terrace, *tier, box("roof", (0, 0, 11.65), (6.3, 4.3, 0.3))]
    assert same(settle(layout).boxes, layout)
    low = walls()
    low[0] = box("wall", (0, -4, 2), (10.3, 0.3, 4))
    held = [*low, box("roof", (0, 0, 7.0), (10.8, 8.8, 2.0))]
    assert same(settle(held, fixed={0}).boxes, held)


# Walls and windows weighted up, as layouts have them; every category is drawn.
CATEGORIES = (
    "wall",
    "wall",
    "wall",
    "window",
    "window",
    "door",
    "roof",
    "floor",
    "balcony",
    "chimney",
    "pillar",
    "pillar",
    "stair",
    "pipe",
    "railing",
    "awning",
    "accessory",
)


@st.composite
def layouts(draw):
    """Arbitrary boxes in metres, walls thin along one axis, a fifth of them held fixed."""
    boxes = []
    for _ in range(draw(st.integers(1, 24))):
        category = draw(st.sampled_from(CATEGORIES))
        centre = tuple(draw(st.floats(-8, 8)) for _ in range(2)) + (draw(st.floats(-1, 9)),)
        if category == "wall":
            along, thick, tall = draw(st.floats(1, 14)), draw(st.floats(0.1, 1.5)), draw(st.floats(2, 9))
            size = (along, thick, tall) if draw(st.booleans()) else (thick, along, tall)
        else:
            size = tuple(draw(st.floats(0.2, 10)) for _ in range(3))
        boxes.append(box(category, centre, size))
    fixed = draw(st.sets(st.integers(0, len(boxes) - 1), max_size=len(boxes) // 5))
    return boxes, frozenset(fixed)


@settings(max_examples=40, deadline=None)
@given(layouts())
def test_settle_takes_any_layout_and_never_moves_a_fixed_box(layout):
    # Arbitrary box soups (six-metre doors, walls inside roofs) are not always a fixed point of
    # one settle call; the sampled and grammar layouts are (the tests above), so this checks
    # only that any layout settles, fixed boxes untouched, into finite boxes.
    boxes, fixed = layout
    once = settle(boxes, fixed)
    assert {s for s in once.source_index if s < len(boxes)} >= fixed
    for i, source in enumerate(once.source_index):
        if source in fixed:
            assert same([once.boxes[i]], [boxes[source]], atol=0)
    assert all(np.all(np.isfinite(b.min)) and np.all(np.asarray(b.size) > 0) for b in once.boxes)


def roofed():
    return [*walls(), box("roof", (0, 0, 7), (10.6, 8.6, 2))]


def test_a_pipe_standing_off_its_wall_moves_against_it_and_a_balcony_takes_its_railing_along():
    pipe = box("pipe", (3, -5.2, 3), (0.2, 0.2, 6))  # 1.05 m in front of the front wall
    balcony = box("balcony", (-2, -6.0, 3.2), (2.5, 1.2, 0.2))  # 1.25 m out, with its railing on it
    railing = box("railing", (-2, -6.55, 3.8), (2.5, 0.1, 1.0))
    settled = settle([*roofed(), pipe, balcony, railing])
    moved = {b.category: b for b in settled.boxes[5:]}
    front = -4.15  # the front wall's outer face
    assert moved["pipe"].max[1] == pytest.approx(front) and moved["pipe"].center[0] == pytest.approx(3)
    assert moved["balcony"].max[1] == pytest.approx(front)
    # its railing came along, and takes the balcony's plan on its top, as the grammar's all do
    assert moved["railing"].min[:2] == pytest.approx(moved["balcony"].min[:2])
    assert moved["railing"].max[:2] == pytest.approx(moved["balcony"].max[:2])
    assert moved["railing"].min[2] == pytest.approx(moved["balcony"].max[2]) and moved["railing"].size[
        2
    ] == pytest.approx(1.0)
    assert settled.attachables_moved == 3 and settled.dropped == []
    assert same(settle(settled.boxes).boxes, settled.boxes)


def test_a_railing_drawn_askew_below_its_balcony_takes_the_balconys_plan_on_its_top():
    # As the demo's townhouse drew one: 1.25 m deep, hanging 0.35 m below the balcony's top.
    balcony = box("balcony", (2.8, -4.75, 3.2), (1.7, 1.2, 0.4))
    railing = box("railing", (2.3, -4.9, 2.9), (2.0, 1.25, 0.95))
    settled = settle([*roofed(), balcony, railing])
    fitted = settled.boxes[-1]
    assert fitted.min == pytest.approx(np.array([1.95, -5.35, 3.4])) and fitted.max == pytest.approx(
        np.array([3.65, -4.15, 4.4])
    )
    assert same(settle(settled.boxes).boxes, settled.boxes)


def test_a_balcony_drawn_as_a_block_with_no_railing_becomes_a_slab_and_gets_its_railing():
    # As a townhouse drew one: 0.6 m thick against the front wall, nothing on it.
    balcony = box("balcony", (0, -4.9, 3.3), (2.2, 1.5, 0.6))
    settled = settle([*roofed(), balcony])
    slab, railing = settled.boxes[-2:]
    assert slab.category == "balcony" and slab.max[2] == pytest.approx(3.6) and slab.size[2] == pytest.approx(0.2)
    assert railing.category == "railing"
    assert railing.min == pytest.approx(np.array([-1.1, -5.65, 3.6])) and railing.max == pytest.approx(
        np.array([1.1, -4.15, 4.6])
    )
    assert [a.reason for a in settled.added] == ["the railing of Balcony_0005, which had none"]
    assert same(settle(settled.boxes).boxes, settled.boxes)


def test_a_house_with_windows_and_no_door_gets_one_at_the_ground_floor_of_its_most_windowed_wall():
    ground_slab = box("floor", (0, 0, 0.1), (9.7, 7.7, 0.2))
    front = [box("window", (x, -4, z), (1.2, 0.3, 1.4)) for x in (-3, 3) for z in (1.6, 4.6)]
    back = [box("window", (0, 4, 4.6), (1.2, 0.3, 1.4))]
    settled = settle([*walls(), ground_slab, *front, *back])
    door = [b for b in settled.boxes if b.category == "door"]
    assert len(door) == 1  # centred on the front, on the slab
    assert door[0].min == pytest.approx(np.array([-0.5, -4.15, 0.2])) and door[0].max == pytest.approx(
        np.array([0.5, -3.85, 2.43])
    )
    assert [a.reason for a in settled.added] == ["the door of a building with none, on Wall_0000"]
    assert same(settle(settled.boxes).boxes, settled.boxes)


def test_a_stair_against_a_wall_with_no_door_gets_one_at_its_top_and_the_house_no_other():
    stair = box("stair", (5.9, 1.0, 0.4), (1.5, 1.2, 0.8))  # against the right wall's outer face
    settled = settle([*walls(), box("window", (0, -4, 1.6), (1.2, 0.3, 1.4)), stair])
    doors = [b for b in settled.boxes if b.category == "door"]
    assert len(doors) == 1
    assert doors[0].min == pytest.approx(np.array([4.85, 0.5, 0.8])) and doors[0].max == pytest.approx(
        np.array([5.15, 1.5, 3.03])
    )
    assert [a.reason for a in settled.added] == ["the door at the top of Stair_0005, on Wall_0003"]
    assert same(settle(settled.boxes).boxes, settled.boxes)


def test_a_stair_beside_the_door_of_its_wall_slides_onto_it_and_one_far_from_it_gets_its_own():
    door = box("door", (-2, -4, 1.1), (1.0, 0.3, 2.2))
    near = box("stair", (0.5, -4.75, 0.3), (1.5, 1.2, 0.6))  # 2.5 m along the front from the door
    settled = settle([*walls(), door, near])
    assert settled.boxes[-1].center == pytest.approx((-2, -4.75, 0.3)) and settled.stairs_led_to_doors == 1
    far = box("stair", (3.5, -4.75, 0.3), (1.5, 1.2, 0.6))  # 5.5 m from it
    settled = settle([*walls(), door, far])
    assert settled.boxes[5].center == pytest.approx((3.5, -4.75, 0.3))
    assert [a.reason for a in settled.added] == ["the door at the top of Stair_0005, on Wall_0000"]
    assert settled.boxes[-1].min == pytest.approx(np.array([3.0, -4.15, 0.6]))
    upstairs = box("door", (0.5, -4, 4.1), (1.0, 0.3, 2.2))  # a balcony's door above it: out of reach
    its_balcony = box("balcony", (0.5, -4.85, 2.9), (2.0, 1.4, 0.2))
    settled = settle([*walls(), upstairs, near, its_balcony])
    stair, door = settled.boxes[5], settled.boxes[-1]
    assert [a.category for a in settled.added] == ["railing", "door"] and door.min[2] == pytest.approx(0.6)
    assert door.center[0] == pytest.approx(stair.center[0])  # its own door, not the one upstairs


def test_a_door_with_no_free_place_takes_the_place_of_the_window_nearest_the_middle():
    row = [box("window", (x, -4, 1.6), (1.2, 0.3, 1.4)) for x in (-3.6, -1.8, 0, 1.8, 3.6)]  # 0.6 m piers
    settled = settle([box("wall", (0, -4, 3), (10.3, 0.3, 6)), *row])
    assert [(d.id, d.kind) for d in settled.dropped] == [("Window_0003", "replaced")]
    door = [b for b in settled.boxes if b.category == "door"][0]
    assert door.center[0] == pytest.approx(0.0) and door.min[2] == pytest.approx(0.0)
    assert len(windows_of(settled)) == 4


def test_a_layout_with_a_door_or_without_windows_gets_no_door():
    door = box("door", (0, -4, 1.1), (1.0, 0.3, 2.2))
    assert [a.category for a in settle([*walls(), door, box("window", (3, -4, 1.6), (1.2, 0.3, 1.4))]).added] == []
    assert settle(walls()).added == []


def test_a_facade_standing_on_the_first_floors_slab_with_nothing_under_it_comes_down():
    # As a glass tower drew its front: from the 3 m slab up, the ground storey open beneath it.
    front, *rest = tall_walls()[:4]
    rest.append(box("floor", (0, 0, 2.9), (10.3, 8.3, 0.2)))  # its slab runs under the front,
    raised = box("wall", (0, -4, 6.0), (10.3, 0.34, 6.0))  # still under it once clipped
    settled = settle([raised, *rest])
    assert settled.boxes[0].min[2] == pytest.approx(0.0) and settled.boxes[0].max[2] == pytest.approx(9.0)
    # an upper tier set back on its podium's roof, with the podium's wall under its edge, stays
    podium = [box("wall", (0, -4, 1.5), (10.3, 0.3, 3.0))]
    settled = settle([raised, *rest, *podium])
    assert settled.boxes[0].min[2] == pytest.approx(3.0)


def settled_balcony(centre, plan) -> Box:
    """The balcony of a 3.4 m high slab `plan` (x, y) at `centre`, with its railing on top, once
    settled in the roofed ring; its railing followed it, and settling again changes nothing."""
    balcony = box("balcony", (centre[0], centre[1], 3.5), (*plan, 0.2))
    railing = box("railing", (centre[0], centre[1], 4.1), (*plan, 1.0))
    settled = settle([*roofed(), balcony, railing])
    slab, rail = settled.boxes[5], settled.boxes[6]
    assert rail.min[:2] == pytest.approx(slab.min[:2]) and rail.max[:2] == pytest.approx(slab.max[:2])
    assert same(settle(settled.boxes).boxes, settled.boxes)
    return slab


def test_a_balcony_hanging_past_the_end_of_its_wall_slides_onto_the_face_with_its_railing():
    # As a canal house drew one: on the front's face, but 2.5 m of its 3 m past the corner.
    slab = settled_balcony((-6.0, -4.95), (3.0, 1.6))
    assert slab.min[0] == pytest.approx(-5.15) and slab.max[1] == pytest.approx(-4.15)


def test_a_balcony_hung_inside_the_building_goes_out_onto_the_facade():
    # As a block of flats drew one: on the inner side of the front wall, over the rooms.
    slab = settled_balcony((1.0, -3.15), (2.5, 1.4))
    assert slab.max[1] == pytest.approx(-4.15) and slab.min[1] == pytest.approx(-5.55)


def test_a_balcony_sunk_into_its_wall_comes_out_to_stand_flush_on_its_face():
    # As the tutorial's townhouse drew one: centred 0.1 m outside the front's centre line, half in the wall.
    balcony = box("balcony", (1.0, -4.1, 3.5), (2.5, 1.3, 0.2))
    settled = settle([*roofed(), balcony])
    slab = settled.boxes[5]
    assert (
        slab.max[1] == pytest.approx(-4.15)
        and slab.min[1] == pytest.approx(-5.45)
        and slab.center[0] == pytest.approx(1.0)
    )


def test_stairs_drawn_over_one_another_become_one_and_a_stair_beside_another_stays():
    door = box("door", (2.0, -4, 1.3), (1.0, 0.3, 2.2))
    big = box("stair", (2.0, -4.95, 0.35), (2.0, 1.6, 0.7))
    over = box("stair", (2.2, -4.9, 0.4), (1.4, 1.1, 0.8))  # its plan wholly inside the big one's
    beside = box("stair", (-3.0, -4.95, 0.35), (1.5, 1.6, 0.7))
    settled = settle([*walls(), door, big, over, beside])
    assert [(d.id, d.reason) for d in settled.dropped] == [("Stair_0006", "stands over Stair_0005's plan")]
    assert sum(b.category == "stair" for b in settled.boxes) == 2
    # a stair drawn on top of a smaller one it covers comes down with it, and gets one door
    lower = box("stair", (2.0, -4.95, 0.35), (1.4, 1.2, 0.7))
    upper = box("stair", (2.0, -4.95, 1.05), (2.0, 1.6, 0.7))
    settled = settle([*walls(), box("window", (-3, -4, 1.6), (1.2, 0.3, 1.4)), lower, upper])
    stairs = [b for b in settled.boxes if b.category == "stair"]
    doors = [b for b in settled.boxes if b.category == "door"]
    assert len(stairs) == 1 and stairs[0].min[2] == pytest.approx(0.0)
    assert len(doors) == 1 and doors[0].min[2] == pytest.approx(0.7)


def test_windows_in_a_wall_behind_the_facade_move_onto_the_facade_and_a_courtyards_stay_hidden_from_none():
    # A second skin 2 m behind the front, under the roof, with the windows the front lacks.
    skin = [box("wall", (0, -2, 3), (9.7, 0.3, 6)), *(box("window", (x, -2, 1.6), (1.2, 0.3, 1.4)) for x in (-2, 2))]
    settled = settle([*roofed(), *skin])
    moved = windows_of(settled)
    assert [w.center for w in moved] == [pytest.approx((-2, -4, 1.6)), pytest.approx((2, -4, 1.6))]
    # with no roof over the strip in front of it, that strip is a courtyard and the wall a facade
    back_roof = box("roof", (0, 1.0, 7), (10.6, 6.3, 2))
    assert hidden_openings([*walls(), back_roof, *skin]) == 0
    assert hidden_openings([*roofed(), *skin]) == 2


def test_balconies_within_a_storey_of_each_other_are_one_balcony_and_one_a_storey_up_is_another():
    low = box("balcony", (0, -4.85, 3.4), (2.5, 1.4, 0.2))
    double = box("balcony", (0.1, -4.85, 3.7), (2.3, 1.4, 0.2))  # 0.3 m above it
    askew = box("balcony", (1.9, -4.85, 4.6), (2.0, 1.4, 0.2))  # 1.2 m up, a fifth of it over
    upper = box("balcony", (0, -4.85, 6.4), (2.5, 1.4, 0.2))  # a storey up
    settled = settle([*roofed(), low, double, askew, upper])
    assert [(d.id, d.reason) for d in settled.dropped] == [
        ("Balcony_0006", "within a storey of Balcony_0005, over or under it"),
        ("Balcony_0007", "within a storey of Balcony_0005, over or under it"),
    ]
    assert sum(b.category == "balcony" for b in settled.boxes) == 2
    assert sum(b.category == "railing" for b in settled.boxes) == 2


def test_a_chimney_beside_its_roof_moves_into_its_plan_and_one_far_from_everything_is_dropped():
    chimney = box("chimney", (6.0, 0, 8.5), (0.6, 0.6, 2))  # 0.4 m past the roof's edge
    stray = box("pipe", (12, 0, 3), (0.2, 0.2, 6))
    settled = settle([*roofed(), chimney, stray])
    kept = settled.boxes[5]
    assert kept.category == "chimney" and kept.max[0] == pytest.approx(5.3) and kept.center[2] == pytest.approx(8.5)
    assert [(d.id, d.reason) for d in settled.dropped] == [("Pipe_0006", "6.6 m from the nearest wall or roof")]
