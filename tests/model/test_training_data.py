"""Training batches: every draw shuffles the slots but keeps each building's boxes, and carries
the attributes the prompt parser reads from the drawn description."""

import numpy as np
import pytest
import torch

import bb_usd  # noqa: F401
from bb_usd.dataset.build import build_dataset, load_split
from bb_usd.layout import EMPTY_INDEX
from bb_usd.model.attributes import NAMES, NOT_STATED, attribute_indices
from bb_usd.model.data import LayoutBatches, prepare
from bb_usd.prompt import parse_prompt


@pytest.fixture(scope="module")
def buildings(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blocks") / "data"
    build_dataset(folder, buildings=12, seed=11, progress=False)
    return prepare(load_split(folder, "train"), 64)


def _batches(buildings, padding="real", **kw) -> LayoutBatches:
    tokens = {t: torch.zeros(3, 384) for b in buildings for t in b.texts}
    return LayoutBatches(buildings, tokens, n_slots=64, padding=padding, seed=0, **kw)


def _rows(array: np.ndarray) -> list[tuple]:
    return sorted(tuple(np.round(r, 6)) for r in array)


@pytest.mark.parametrize("padding", ["real", "zero"])
def test_shuffled_slots_keep_each_buildings_boxes(buildings, padding):
    batches = _batches(buildings, padding)
    building = buildings[0]
    orders = set()
    for _ in range(5):
        slots = batches.slots(building, 3)
        classes = slots[:, 6:].argmax(-1)
        real = slots[classes != EMPTY_INDEX]
        assert _rows(real) == _rows(building.slots[3])  # the same boxes, nothing lost or made up
        padded = slots[classes == EMPTY_INDEX]
        assert len(padded) == 64 - len(building.slots[3])
        if padding == "zero":
            assert np.all(padded[:, :6] == 0)
        else:  # PadReal: l and s copied from real boxes
            donors = {tuple(np.round(r[:6], 6)) for r in building.slots[3]}
            assert all(tuple(np.round(r[:6], 6)) in donors for r in padded)
        orders.add(tuple(classes))
    assert len(orders) == 5  # and the order is redrawn every time


def test_the_first_slots_are_no_longer_the_walls(buildings):
    """The grammar writes walls first; after shuffling, slot 0 is a wall only as often as walls
    are among the slots."""
    batches = _batches(buildings)
    x0, _ = batches.next(400)
    wall = 11
    first_is_wall = (x0[:, 0, 6:].argmax(-1) == wall).float().mean()
    wall_share = (x0[..., 6:].argmax(-1) == wall).float().mean()
    assert abs(float(first_is_wall) - float(wall_share)) < 0.08


def test_batch_attributes_follow_the_parser(buildings):
    batches = _batches(buildings)
    for building in buildings:
        for text in building.texts:
            assert np.array_equal(batches.attributes[text], attribute_indices(parse_prompt(text)))
    _, cond = batches.next(8)
    assert cond.attributes.shape == (8, len(NAMES)) and cond.attributes.dtype == torch.long


def test_attributes_are_dropped_on_their_own_and_together(buildings):
    stated = np.arange(1, len(NAMES) + 1)
    alone = _batches(buildings, attribute_drop=0.5)
    drawn = np.stack([alone.dropped(stated) for _ in range(2000)])
    assert np.all((drawn == stated) | (drawn == NOT_STATED))
    assert abs((drawn == NOT_STATED).mean() - 0.5) < 0.03
    together = _batches(buildings, attributes_drop=0.3)
    rows = np.stack([together.dropped(stated) for _ in range(2000)])
    all_dropped = (rows == NOT_STATED).all(axis=1)
    assert abs(all_dropped.mean() - 0.3) < 0.04
    assert np.all((rows == stated).all(axis=1) | all_dropped)
