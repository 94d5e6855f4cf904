"""Text faithfulness measured from boxes."""

import pytest

from bb_usd.dataset.measure import measured_storeys
from bb_usd.layout import Box
from bb_usd.metrics.faithfulness import check_layout, faithfulness
from bb_usd.prompt import PromptAttributes


def building(storeys, chimneys=0, balconies=0, roof=True, pillars=0, stair=False):
    """A 10 m wide block with one window row per storey (storeys 3 m apart)."""
    h = 3.0 * storeys
    boxes = [Box(category="wall", center=(0, -4, h / 2), size=(10, 0.3, h))]
    for s in range(storeys):
        for x in (-3.0, 0.0, 3.0):
            boxes.append(Box(category="window", center=(x, -4, 3.0 * s + 0.9 + 0.7), size=(1.2, 0.3, 1.4)))
    if roof:
        boxes.append(Box(category="roof", center=(0, 0, h + 0.2), size=(10, 8, 0.4)))
    for i in range(chimneys):
        boxes.append(Box(category="chimney", center=(-3 + 2 * i, 0, h + 1.0), size=(0.6, 0.6, 1.5)))
    for i in range(balconies):
        boxes.append(Box(category="balcony", center=(-3 + 3 * i, -5, 3.0), size=(2.5, 1.5, 0.2)))
    for i in range(pillars):
        boxes.append(Box(category="pillar", center=(-1 + 2 * i, -6, 1.5), size=(0.4, 0.4, 3.0)))
    if stair:
        boxes.append(Box(category="stair", center=(0, -5, 0.3), size=(2, 1.2, 0.6)))
    return boxes


def test_storeys_read_from_window_rows():
    assert measured_storeys(building(1)) == 1
    assert measured_storeys(building(5)) == 5


def test_right_and_wrong_storey_counts():
    assert check_layout(PromptAttributes(storeys=5), building(5)) == {"storeys": True, "storeys_exact": True}
    assert check_layout(PromptAttributes(storeys=5), building(4)) == {"storeys": True, "storeys_exact": False}
    assert check_layout(PromptAttributes(storeys=5), building(2)) == {"storeys": False, "storeys_exact": False}


def test_balconies_chimneys_roof_porch_stair():
    stated = PromptAttributes(balconies=2, chimneys=1, roof="gable", has_porch=True, has_stair=False)
    good = check_layout(stated, building(2, chimneys=1, balconies=2, pillars=2))
    assert good == {
        "roof_present": True,
        "balcony_presence": True,
        "balconies_exact": True,
        "chimney_count": True,
        "has_porch": True,
        "has_stair": True,
    }
    bad = check_layout(stated, building(2, chimneys=2, balconies=0, roof=False, stair=True))
    assert bad == {
        "roof_present": False,
        "balcony_presence": False,
        "balconies_exact": False,
        "chimney_count": False,
        "has_porch": False,
        "has_stair": False,
    }
    # "no balconies" is satisfied by a layout without balcony boxes
    assert check_layout(PromptAttributes(balconies=0), building(2))["balcony_presence"] is True


def test_unstated_attributes_are_not_checked():
    assert check_layout(PromptAttributes(), building(3)) == {}
    assert check_layout(PromptAttributes(function="office", wall_material="glass"), building(3)) == {}


def test_set_shares():
    pairs = [
        (PromptAttributes(storeys=3, chimneys=1), building(3, chimneys=1)),  # both right
        (PromptAttributes(storeys=3, chimneys=1), building(6, chimneys=0)),  # both wrong
        (PromptAttributes(storeys=2), building(3)),  # within +-1
        (PromptAttributes(), building(3)),  # nothing to check
    ]
    report = faithfulness(pairs)
    assert report["checks"]["storeys"] == {"share": pytest.approx(2 / 3), "prompts": 3}
    assert report["checks"]["storeys_exact"] == {"share": pytest.approx(1 / 3), "prompts": 3}
    assert report["checks"]["chimney_count"] == {"share": 0.5, "prompts": 2}
    assert report["overall"] == pytest.approx(3 / 5)
    assert report["all_satisfied"] == pytest.approx(2 / 3)
    assert report["prompts"] == 4 and report["prompts_with_checks"] == 3


def test_dataset_layouts_satisfy_their_own_descriptions(tmp_path):
    """The grammar's own buildings satisfy (nearly) every box-measurable claim of their texts."""
    from bb_usd.dataset.build import blocks_record

    pairs = []
    for i in range(40):
        record = blocks_record(7, i)
        boxes = [b.to_box() for b in record.boxes]
        pairs += [(d.stated, boxes) for d in record.descriptions]
    report = faithfulness(pairs)
    assert report["checks"]["storeys"]["share"] == 1.0
    assert report["overall"] > 0.97
