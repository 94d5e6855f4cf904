"""The evaluation report: every metric for named sets against a reference, and its table."""

import json

import numpy as np
import pytest

from bb_usd.dataset.build import assign_splits, blocks_record
from bb_usd.errors import InputError
from bb_usd.metrics.layout_encoder import load_layout_encoder, train_layout_encoder
from bb_usd.metrics.perturb import corrupt_boxes
from bb_usd.metrics.report import evaluate, markdown_table


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    splits = assign_splits([blocks_record(5, i) for i in range(300)], 5)
    path = tmp_path_factory.mktemp("enc") / "enc.pt"
    train_layout_encoder(splits["train"], path, steps=20, seed=0, batch_size=32, width=16, layers=1)
    return splits, load_layout_encoder(path)


def pairs_of(records):
    return [(r.descriptions[0].stated, [b.to_box() for b in r.boxes]) for r in records]


PROTOCOL = {
    "reference": "test split (30 layouts)",
    "samples": 30,
    "seed": 0,
    "image_size": 224,
    "feature_extractor": "efficientnet-lite0",
}


def test_report_ranks_a_corrupted_set_below_real_data(data):
    splits, encoder = data
    reference = [[b.to_box() for b in r.boxes] for r in splits["test"]]
    rng = np.random.default_rng(0)
    real = pairs_of(splits["test"])
    broken = [(a, corrupt_boxes(b, rng, jitter=0.15, size_jitter=0.3, shuffle_categories=True)) for a, b in real]
    report = evaluate(
        {"test split": real, "corrupted": broken}, reference, encoder, PROTOCOL, image=False, kid_subsets=10
    )
    assert report["protocol"] == PROTOCOL
    ours, bad = report["sets"]["test split"], report["sets"]["corrupted"]
    assert ours["layout_fd"] < 1e-6
    assert bad["layout_fd"] > 1.0
    assert bad["layout_kid"]["mean"] > ours["layout_kid"]["mean"]
    assert ours["histograms"]["category_tv"] == 0.0
    assert ours["structure"]["floating_openings"] == 0.0
    assert bad["structure"]["floating_openings"] > 0.1
    assert bad["structure"]["support"] < ours["structure"]["support"]
    assert ours["faithfulness"]["checks"]["storeys"]["share"] == 1.0
    assert bad["faithfulness"]["overall"] < ours["faithfulness"]["overall"]
    assert "function_by_encoder" in ours["faithfulness"]["checks"]
    assert report["method"]["layout_features"]["trained_on"] == "train split"
    json.dumps(report)  # JSON-ready

    table = markdown_table(report)
    assert "| test split | 30 |" in table and "| corrupted | 30 |" in table
    assert "reference (structure only)" in table
    assert "seed: 0" in table and "image_size: 224" in table
    assert "storeys" in table


def test_report_with_image_features_labels_the_extractor(data):
    splits, encoder = data
    reference = [[b.to_box() for b in r.boxes] for r in splits["test"][:4]]
    report = evaluate(
        {"same": pairs_of(splits["test"][:4])},
        reference,
        None,
        {"seed": 1, "image_size": 224},
        kid_subsets=3,
        image_threads=1,
    )
    entry = report["sets"]["same"]
    assert "layout_fd" not in entry
    assert entry["image_fd"]["efficientnet-lite0"] == pytest.approx(0.0, abs=1e-6)
    assert "NOT comparable with Inception" in report["method"]["image_features"]["efficientnet-lite0"]
    assert "image FD [efficientnet-lite0]" in markdown_table(report)


def test_bad_arguments(data):
    splits, encoder = data
    reference = [[b.to_box() for b in r.boxes] for r in splits["test"][:3]]
    with pytest.raises(InputError, match="reference: need at least 2"):
        evaluate({}, reference[:1], encoder, {})
    with pytest.raises(InputError, match=r"x\[0\]: prompt attributes"):
        evaluate({"x": [("storeys three", reference[0])]}, reference, encoder, {}, image=False)


def test_a_set_too_small_for_distances_still_reports_valid_json(data):
    splits, encoder = data
    reference = [[b.to_box() for b in r.boxes] for r in splits["test"][:5]]
    report = evaluate(
        {"one": pairs_of(splits["test"][:1]), "empty layout": [(None, [])] * 3},
        reference,
        encoder,
        {"seed": 0},
        image=False,
        kid_subsets=2,
    )
    assert report["sets"]["one"]["layout_fd"] is None
    assert report["sets"]["empty layout"]["structure"]["empty_layouts"] == 3
    json.dumps(report, allow_nan=False)
    assert "| one | 1 |" in markdown_table(report)
