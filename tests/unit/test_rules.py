"""Rules on hand-made layouts: attachment, hierarchy, alignment, grid and metric scale."""

import numpy as np
import pytest

import bb_usd  # noqa: F401
from bb_usd.dataset.measure import measured_storeys
from bb_usd.layout import Box, BoxLayout, Generator, MetricLayout
from bb_usd.rules import (
    WINDOW_HEIGHT_M,
    build_rule_layout,
    infer_storeys,
    metric_scale,
    recover_metres,
    rescale_metric,
    snap_to_grid,
    storeys_height_m,
)

from conftest import SMALL_HOUSE

USER = Generator(source="user")

MEDIAN_DOOR_M = 2.23  # the README's median door of the grammar, stated here rather than read from rules


def wall(x, y, sx, sy, h=6.0):
    return Box(category="wall", center=(x, y, h / 2), size=(sx, sy, h))


def rule(boxes):
    return build_rule_layout(boxes, prompt="", seed=0, generator=USER)


def test_window_attaches_to_the_wall_it_overlaps_most_on_its_outer_face():
    boxes = [
        wall(0, -4, 10, 0.3),
        wall(0, 4, 10, 0.3),
        Box(category="window", center=(2, -4, 1.5), size=(1.2, 0.3, 1.4)),
    ]
    layout = rule(boxes)
    window = layout.component("Window_0002")
    assert window.parent == "Wall_0000"
    assert window.attachment.target == "Wall_0000" and window.attachment.face == "-y"
    assert window.attachment.uv[0] == pytest.approx(0.7)
    assert not window.floating


def test_opening_spanning_two_walls_goes_to_the_larger_overlap():
    # A corner window: 0.7 m of it in the -y wall, 0.3 m in the +x wall's slab.
    boxes = [
        wall(0, -4, 10, 0.3),
        wall(5, 0, 0.3, 8),
        Box(category="window", center=(4.6, -4, 1.5), size=(1.0, 0.3, 1.4)),
    ]
    assert rule(boxes).component("Window_0002").parent == "Wall_0000"
    boxes[2] = Box(category="window", center=(5.0, -3.4, 1.5), size=(0.3, 1.6, 1.4))
    assert rule(boxes).component("Window_0002").parent == "Wall_0001"


def test_window_in_no_wall_is_floating():
    boxes = [wall(0, -4, 10, 0.3), Box(category="window", center=(0, 0, 1.5), size=(1.2, 0.3, 1.4))]
    window = rule(boxes).component("Window_0001")
    assert window.floating and window.parent is None and window.attachment is None


def test_wall_with_no_openings_stands_alone():
    layout = rule([wall(0, 0, 10, 0.3)])
    assert layout.components[0].parent is None and not layout.components[0].floating
    assert layout.children("Wall_0000") == []


def test_nested_attachment_railing_to_balcony_to_wall():
    boxes = [
        wall(0, -4, 10, 0.3),
        Box(category="balcony", center=(0, -4.9, 3.1), size=(3, 1.5, 0.2)),
        Box(category="railing", center=(0, -5.6, 3.7), size=(3, 0.05, 1.05)),
    ]
    layout = rule(boxes)
    balcony, railing = layout.component("Balcony_0001"), layout.component("Railing_0002")
    assert balcony.parent == "Wall_0000" and balcony.attachment.face == "-y"
    assert railing.parent == "Balcony_0001" and railing.attachment.face == "top"


def test_a_balcony_at_a_corner_hangs_on_the_wall_it_runs_along_not_the_one_whose_end_it_touches():
    # The side wall (x = 5) ends where the front runs; the balcony hangs on the side wall's outer
    # face, its back corner touching the front's end: the front comes first, at an equal gap.
    boxes = [
        wall(0, -4, 10.3, 0.3),
        wall(5, 0, 0.3, 8.3),
        Box(category="balcony", center=(5.9, -2.9, 3.1), size=(1.5, 2.0, 0.2)),
    ]
    balcony = rule(boxes).component("Balcony_0002")
    assert balcony.parent == "Wall_0001" and balcony.attachment.face == "+x"


def test_chimney_attaches_to_the_roof_and_floats_without_one():
    roof = Box(category="roof", center=(0, 0, 7), size=(10, 8, 2))
    chimney = Box(category="chimney", center=(3, 2, 8.5), size=(0.7, 0.7, 2))
    assert rule([roof, chimney]).component("Chimney_0001").attachment.target == "Roof_0000"
    assert rule([wall(0, 0, 10, 0.3), chimney]).component("Chimney_0001").floating


def test_far_away_balcony_is_floating():
    boxes = [wall(0, -4, 10, 0.3), Box(category="balcony", center=(0, -10, 3), size=(3, 1.5, 0.2))]
    assert rule(boxes).component("Balcony_0001").floating


def test_siblings_snap_sills_heads_and_centres():
    boxes = [
        wall(0, -4, 10, 0.3, h=6),
        Box(category="window", center=(-3.00, -4, 1.50), size=(1.2, 0.3, 1.4)),
        Box(category="window", center=(3.00, -4, 1.53), size=(1.2, 0.3, 1.4)),
        Box(category="window", center=(-2.98, -4, 4.50), size=(1.2, 0.3, 1.4)),
    ]
    layout = rule(boxes)
    w1, w2, w3 = (layout.component(f"Window_000{i}") for i in (1, 2, 3))
    sill = lambda c: c.center_m[2] - c.size_m[2] / 2  # noqa: E731
    assert sill(w1) == pytest.approx(sill(w2))
    assert w1.center_m[0] == pytest.approx(w3.center_m[0])
    assert sill(w3) != pytest.approx(sill(w1))  # another storey stays apart


def test_alignment_beyond_tolerance_is_left_alone():
    boxes = [
        wall(0, -4, 10, 0.3),
        Box(category="window", center=(-3, -4, 1.5), size=(1.2, 0.3, 1.4)),
        Box(category="window", center=(3, -4, 1.8), size=(1.2, 0.3, 1.4)),
    ]
    layout = rule(boxes)
    assert layout.component("Window_0002").center_m[2] == pytest.approx(1.8)


def test_coordinates_snap_to_a_millimetre_grid():
    box = snap_to_grid(Box(category="wall", center=(0.00041, 1.23456, 2.0), size=(1.00033, 0.3, 4)))
    for corner in (box.min, box.max):
        assert np.allclose(corner * 1000, np.round(corner * 1000), atol=1e-6)


def test_ids_are_category_and_box_index():
    layout = rule([wall(0, -4, 10, 0.3), Box(category="door", center=(0, -4, 1.05), size=(1, 0.3, 2.1))])
    assert [c.id for c in layout.components] == ["Wall_0000", "Door_0001"]
    assert [c.box_index for c in layout.components] == [0, 1]


def _unit_house():
    metric = [
        wall(0, -4, 10, 0.3),
        wall(0, 4, 10, 0.3),
        Box(category="door", center=(0, -4, 1.05), size=(1, 0.3, 2.1)),
        Box(category="window", center=(3, -4, 1.6), size=(1.2, 0.3, 1.4)),
        Box(category="window", center=(3, -4, 4.6), size=(1.2, 0.3, 1.4)),
    ]
    return BoxLayout.from_metric(metric)


def test_metric_scale_priority_height_then_storeys_then_doors():
    unit = _unit_house()
    height = max(b.max[2] for b in unit.boxes) - min(b.min[2] for b in unit.boxes)
    assert metric_scale(unit, height_m=12.0) == pytest.approx(12.0 / height)
    assert metric_scale(unit, storeys=4) == pytest.approx(storeys_height_m(4) / height)
    assert metric_scale(unit, storeys=4, function="warehouse") == pytest.approx(
        storeys_height_m(4, "warehouse") / height
    )
    door = next(b for b in unit.boxes if b.category == "door")
    assert metric_scale(unit) == pytest.approx(MEDIAN_DOOR_M / door.size[2])
    # Without a door the windows set the scale; counting their rows in unit coordinates would
    # read one storey for any building.
    doorless = unit.model_copy(update={"boxes": [b for b in unit.boxes if b.category != "door"]})
    window = next(b for b in doorless.boxes if b.category == "window")
    assert metric_scale(doorless) == pytest.approx(WINDOW_HEIGHT_M / window.size[2])


def test_storey_heights_recover_the_grammars_own_scale_better_than_three_metres_a_storey():
    # The grammar's buildings, normalised as a sample is, then scaled from their storeys and
    # function: the fitted heights land near the true scale where a flat 3 m a storey fell short.
    from bb_usd.dataset.grammar import generate_building, sample_spec

    fitted, flat = [], []
    for seed in range(60):
        rng = np.random.default_rng(seed)
        building = generate_building(sample_spec(rng), rng)
        boxes = building.to_metric_layout().boxes
        unit = BoxLayout.from_metric(boxes)
        spec = building.spec
        fitted.append(metric_scale(unit, storeys=spec.storeys, function=spec.function) / unit.scale_m)
        wall_height = max(b.max[2] for b in unit.boxes if b.category == "wall") - min(
            b.min[2] for b in unit.boxes if b.category == "wall"
        )
        flat.append(3.0 * spec.storeys / wall_height / unit.scale_m)
    fitted_error, flat_error = np.mean(np.abs(np.log(fitted))), np.mean(np.abs(np.log(flat)))
    assert fitted_error < 0.12 and fitted_error < flat_error / 2, (fitted_error, flat_error)


def test_recovered_metres_put_the_door_at_its_height_and_the_ground_at_zero():
    boxes = recover_metres(_unit_house())
    door = next(b for b in boxes if b.category == "door")
    assert door.size[2] == pytest.approx(MEDIAN_DOOR_M)
    assert min(b.min[2] for b in boxes) == pytest.approx(0.0)


def test_storeys_from_window_rows():
    assert infer_storeys(_unit_house().to_metric()) == 2


def test_windows_whose_sills_spread_within_a_storey_count_one_storey_as_the_verifier_counts():
    # Sampled windows of one storey start up to about a metre apart; layout.json's storeys must
    # agree with the verifier's and the eval's reading (4 here), not count a row per sill.
    boxes = [Box(category="wall", center=(5.0, 0.0, 6.0), size=(10.0, 0.3, 12.0))]
    boxes += [
        Box(category="window", center=(1.0 + 3 * i, 0.0, 3.0 * storey + sill + 0.6), size=(1.0, 0.2, 1.2))
        for storey in range(4)
        for i, sill in enumerate((0.9, 1.5, 1.8))
    ]
    assert infer_storeys(boxes) == measured_storeys(boxes) == 4


def test_height_and_storeys_rescale_a_metric_layout():
    """The README: `--height` and `--storeys` also rescale a metric layout. The small house's
    walls stand 6 m from the ground."""
    boxes = MetricLayout.model_validate_json(SMALL_HOUSE.read_text()).boxes
    for height in (9.0, 18.0):
        tall = rescale_metric(boxes, height_m=height)
        assert max(b.max[2] for b in tall) - min(b.min[2] for b in tall) == pytest.approx(height)
    # Four storeys of a house: a 3.58 m ground storey and three of 2.88 m (the README's example).
    four = rescale_metric(boxes, storeys=4, function="house")
    walls = [b for b in four if b.category == "wall"]
    assert max(b.max[2] for b in walls) - min(b.min[2] for b in walls) == pytest.approx(3.58 + 3 * 2.88, abs=0.01)
    # No function stated: the fallback row of every building, 4.33 m and then 3.03 m storeys.
    three = [b for b in rescale_metric(boxes, storeys=3) if b.category == "wall"]
    assert max(b.max[2] for b in three) - min(b.min[2] for b in three) == pytest.approx(4.33 + 2 * 3.03, abs=0.01)
    assert rescale_metric(boxes) == boxes  # neither given: the metres stay


def outside_by_roofs(wall, roofs) -> int | None:
    """The side of a wall whose ground 1 m out is under no roof (the grammar's eaves reach at most
    0.69 m), where exactly one side is: a truth `outer_sign` does not read."""
    lo, hi = np.subtract(wall.center_m, np.divide(wall.size_m, 2)), np.add(wall.center_m, np.divide(wall.size_m, 2))
    axis = 0 if wall.size_m[0] <= wall.size_m[1] else 1
    covered = {}
    for sign in (1, -1):
        probe = (lo + hi) / 2
        probe[axis] = (hi if sign > 0 else lo)[axis] + sign * 1.0
        covered[sign] = any(np.all(r.min[:2] <= probe[:2]) and np.all(probe[:2] <= r.max[:2]) for r in roofs)
    return None if covered[1] == covered[-1] else (-1 if covered[1] else 1)


@pytest.mark.parametrize("footprint", ["L", "U", "courtyard"])
def test_openings_face_the_open_ground_of_every_plan(footprint):
    """A U's or a courtyard's inner walls face their open ground, not away from the bounding box's
    centre (which turned 122 of 4,592 openings of 400 train buildings inward: L 81, U 35,
    courtyard 6; docs/eval/tuning/outward/train.json)."""
    from bb_usd.dataset.grammar import generate_building, sample_spec
    from bb_usd.prompt import PromptAttributes

    checked = 0
    for seed in range(6):
        rng = np.random.default_rng(seed)
        boxes = generate_building(sample_spec(rng, PromptAttributes(footprint=footprint)), rng).to_metric_layout().boxes
        layout = build_rule_layout(boxes, prompt="", seed=seed, generator=Generator(source="procedural"))
        roofs = [b for b in boxes if b.category == "roof"]
        for comp in layout.components:
            if comp.category in ("door", "window") and comp.attachment is not None:
                truth = outside_by_roofs(layout.component(comp.attachment.target), roofs)
                if truth is not None:
                    checked += 1
                    assert (1 if comp.attachment.face[0] == "+" else -1) == truth, (seed, comp.id)
    assert checked > 20
