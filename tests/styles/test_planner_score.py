"""bb-usd eval --planner: accuracy against the ground-truth styles, and wall-material coherence."""

import socket

import pytest

from bb_usd.dataset.build import build_dataset, load_split
from bb_usd.layout import Style
from bb_usd.metrics.planner_score import LIBRARY_DEFAULT, _layout, _Tally, score_planners, write_planner_report


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blocks") / "data"
    build_dataset(folder, buildings=30, seed=3, progress=False)
    return folder


def test_the_ground_truth_itself_scores_one(dataset):
    record = load_split(dataset, "test")[0]
    prompt = record.descriptions[0].text
    layout = _layout(record, prompt)
    truth = layout.model_copy(
        update={
            "components": [
                c.model_copy(
                    update={
                        "style": Style(
                            family=record.boxes[c.box_index].style, material=record.boxes[c.box_index].material
                        )
                    }
                )
                for c in layout.components
            ]
        }
    )
    tally = _Tally()
    tally.add(record, prompt, truth)
    report = tally.report()
    assert report["accuracy"]["all.style"] == report["accuracy"]["all.material"] == 1.0
    assert report["components"]["all.style"] == len(record.boxes)


def test_scores_for_the_library_default_and_the_embedding_planner(dataset, tmp_path):
    result = score_planners(dataset, ["embedding"], split="test")
    records = load_split(dataset, "test")
    assert result["buildings"] == len(records)
    assert result["descriptions"] == sum(len(r.descriptions) for r in records)
    labelled = sum(len(r.boxes) * len(r.descriptions) for r in records)
    for row in (result["planners"][LIBRARY_DEFAULT], result["planners"]["embedding"]):
        assert row["components"]["all.style"] == labelled
        assert all(0.0 <= v <= 1.0 for v in row["accuracy"].values())
    coherence = result["planners"]["embedding"]["wall_material_coherence"]
    if coherence["descriptions_naming_a_wall_material"]:
        assert coherence["one_wall_material"] == 1.0  # one palette per building
    assert (
        result["planners"]["embedding"]["accuracy"]["wall.material"]
        > result["planners"][LIBRARY_DEFAULT]["accuracy"]["wall.material"]
    )

    assert result["planners"]["embedding"]["fallbacks"] == 0
    assert result["planners"]["embedding"]["plans"] == result["descriptions"]

    report = write_planner_report(result, tmp_path, "bb-usd eval --planner embedding").read_text()
    assert "| wall.material |" in report and "walls share one material" in report
    assert (tmp_path / "planner_eval.json").is_file()


def test_an_llm_row_that_fell_back_says_so(dataset, monkeypatch):
    from planner_helpers import unset_llm_environment

    unset_llm_environment(monkeypatch)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        url = f"http://127.0.0.1:{s.getsockname()[1]}/v1"
    result = score_planners(dataset, ["openai"], split="test", limit=1, llm_base_url=url, llm_model="m")
    row = result["planners"]["openai"]
    assert row["plans"] == result["descriptions"] > 0
    assert row["fallbacks"] == row["plans"]
