"""The layout encoder: invariances, checkpoints, and that its FD tells data from corrupted data."""

import numpy as np
import pytest
import torch

from bb_usd.dataset.build import assign_splits, blocks_record
from bb_usd.errors import InputError
from bb_usd.layout import BoxLayout
from bb_usd.metrics.distances import frechet_distance
from bb_usd.metrics.layout_encoder import (
    SetEncoder,
    check_disjoint,
    d4_augment,
    layout_features,
    layouts_to_slots,
    load_layout_encoder,
    train_layout_encoder,
)
from bb_usd.metrics.perturb import corrupt_boxes


@pytest.fixture(scope="module")
def splits():
    records = [blocks_record(3, i) for i in range(400)]
    return assign_splits(records, 3)


@pytest.fixture(scope="module")
def encoder(splits, tmp_path_factory):
    path = tmp_path_factory.mktemp("enc") / "layout_encoder.pt"
    train_layout_encoder(splits["train"], path, steps=40, seed=0, batch_size=32, width=32, layers=1)
    return load_layout_encoder(path)


def boxes_of(record):
    return [b.to_box() for b in record.boxes]


def test_features_are_invariant_to_box_order(splits):
    torch.manual_seed(0)
    net = SetEncoder(width=32, layers=2).eval()
    slots, mask = layouts_to_slots([boxes_of(splits["test"][0])])
    perm = np.random.default_rng(0).permutation(slots.shape[1])
    with torch.no_grad():
        a = net(torch.from_numpy(slots), torch.from_numpy(mask))
        b = net(torch.from_numpy(slots[:, perm]), torch.from_numpy(mask[:, perm]))
    assert torch.allclose(a, b, atol=1e-5)


def test_padding_count_does_not_change_the_feature(splits, encoder):
    boxes = boxes_of(splits["test"][1])
    small = layout_features(encoder, [boxes])
    padded = layout_features(encoder, [boxes, boxes_of(splits["test"][2]) * 2])[0:1]  # longer batch
    assert np.allclose(small, padded, atol=1e-5)


def test_d4_augment_matches_boxlayout_augmented(splits):
    unit = BoxLayout.from_metric(boxes_of(splits["train"][0]))
    slots = torch.from_numpy(unit.to_array(64, padding="zero"))[None]
    for k in range(8):
        ours = d4_augment(slots, torch.tensor([k]))[0].numpy()
        assert np.allclose(ours, unit.augmented(k).to_array(64, padding="zero"), atol=1e-6)


def test_features_are_standardised_on_the_training_split(splits, encoder):
    feats = layout_features(encoder, [boxes_of(r) for r in splits["train"]])
    assert np.allclose(feats.mean(0), 0.0, atol=1e-3)
    assert np.allclose(feats.std(0, ddof=1), 1.0, atol=1e-2)


def test_checkpoint_is_small_and_round_trips(splits, encoder, tmp_path):
    path = encoder.info["path"]
    import os

    assert os.path.getsize(path) < 2_000_000
    again = load_layout_encoder(path)
    layouts = [boxes_of(r) for r in splits["test"][:5]]
    assert np.array_equal(layout_features(encoder, layouts), layout_features(again, layouts))
    assert layout_features(encoder, layouts).shape == (5, 128)
    assert encoder.info["records"] == len(splits["train"])
    assert encoder.info["trained_on"] == "train split"


def test_empty_and_metric_or_unit_inputs(splits, encoder):
    boxes = boxes_of(splits["test"][0])
    f_metric = layout_features(encoder, [boxes])
    f_unit = layout_features(encoder, [BoxLayout.from_metric(boxes)])
    assert np.allclose(f_metric, f_unit, atol=1e-6)
    f_empty = layout_features(encoder, [[]])
    assert np.all(np.isfinite(f_empty))


def test_bad_checkpoints_name_the_file(tmp_path, encoder):
    missing = tmp_path / "nope.pt"
    with pytest.raises(InputError, match="nope.pt"):
        load_layout_encoder(missing)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="garbage.pt"):
        load_layout_encoder(garbage)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(open(encoder.info["path"], "rb").read()[:5000])
    with pytest.raises(InputError, match="truncated.pt"):
        load_layout_encoder(truncated)
    other = tmp_path / "other.pt"
    torch.save({"state_dict": {}}, other)
    with pytest.raises(InputError, match="other.pt.*not a layout encoder"):
        load_layout_encoder(other)
    data = torch.load(encoder.info["path"], weights_only=True)
    data["state_dict"].pop(next(iter(data["state_dict"])))
    mismatched = tmp_path / "mismatched.pt"
    torch.save(data, mismatched)
    with pytest.raises(InputError, match="mismatched.pt.*does not match"):
        load_layout_encoder(mismatched)


def test_check_disjoint(splits, encoder):
    check_disjoint(encoder, splits["test"], "test split")  # never trained on test
    with pytest.raises(InputError, match="trained on"):
        check_disjoint(encoder, splits["train"][:3], "test split")


def test_fd_separates_the_test_split_from_a_corrupted_copy(splits, encoder):
    """Test vs itself: FD ~ 0. Test vs a corrupted copy: far larger than test vs a copy moved by
    a hair. (Against another real sample the 40-layout FD in 128-d is dominated by small-sample
    bias with a tiny encoder, so that comparison belongs to the full-size evaluation.)"""
    test = [boxes_of(r) for r in splits["test"]]
    rng = np.random.default_rng(0)
    hair = [corrupt_boxes(b, rng, jitter=0.002) for b in test]
    jittered = [corrupt_boxes(b, rng, jitter=0.1, size_jitter=0.3) for b in test]
    shuffled = [corrupt_boxes(b, rng, shuffle_categories=True) for b in test]
    f_test = layout_features(encoder, test)
    same = frechet_distance(f_test, f_test)
    fd_hair = frechet_distance(f_test, layout_features(encoder, hair))
    fd_jitter = frechet_distance(f_test, layout_features(encoder, jittered))
    fd_shuffle = frechet_distance(f_test, layout_features(encoder, shuffled))
    assert same < 1e-6
    assert fd_jitter > 100 * fd_hair and fd_shuffle > 100 * fd_hair
    assert fd_jitter > 1.0 and fd_shuffle > 1.0
