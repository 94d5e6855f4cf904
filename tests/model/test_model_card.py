"""`bb-usd card`: the card states what the checkpoint says about itself, and only the metrics of
a report that scored that very file."""

import json

import pytest
from PIL import Image

import bb_usd  # noqa: F401
from bb_usd.model.checkpoint import file_sha256, save_checkpoint
from bb_usd.model.transformer import LayoutDenoiser

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README


def _checkpoint(folder):
    kwargs = {"width": 32, "depth": 1, "heads": 4}
    meta = {
        "n_slots": 64,
        "padding": "real",
        "steps": 3,
        "wall_time_s": 90.0,
        "config": {"network": kwargs, "batch": 4, "lr": 5e-4, "data": "data/blocks"},
    }
    return save_checkpoint(
        folder / "m.pt",
        family="transformer",
        network=LayoutDenoiser(**kwargs),
        model_kwargs=kwargs,
        diffusion_kwargs={"steps": 1000},
        step=3,
        meta=meta,
    )


def _report(folder, sha256):
    (folder / "eval.json").write_text(json.dumps({"protocol": {"checkpoints": {"ours": {"sha256": sha256}}}}))
    (folder / "eval.md").write_text("## Evaluation\n\n| set | layout FD |\n|---|---|\n| ours | 12.5 |\n")


def test_card_states_training_facts_and_the_matching_report(bb_usd, tmp_path):
    path = _checkpoint(tmp_path)
    _report(tmp_path, file_sha256(path))
    notes = tmp_path / "notes.md"
    notes.write_text("Trained twice; this is the second run.\n")
    result = bb_usd(
        "card", path, "--train-command", "bb-usd train --config x.toml", "--machine", "a laptop", "--notes", notes
    )
    assert result.returncode == 0, result.stderr
    card = (tmp_path / "MODEL_CARD.md").read_text()
    assert file_sha256(path)[:16] in card
    assert "`bb-usd train --config x.toml`" in card and "1.5 min on a laptop" in card
    assert "| ours | 12.5 |" in card and "### Evaluation" in card
    assert "Trained twice" in card


def test_a_report_of_other_weights_is_not_put_on_the_card(bb_usd, tmp_path):
    path = _checkpoint(tmp_path)
    _report(tmp_path, "0" * 64)
    result = bb_usd("card", path, "--train-command", "c", "--machine", "m")
    assert result.returncode == 0, result.stderr
    card = (tmp_path / "MODEL_CARD.md").read_text()
    assert "12.5" not in card and "No eval report beside this checkpoint has scored it yet." in card


def test_a_missing_notes_file_is_a_one_line_error(bb_usd, tmp_path):
    path = _checkpoint(tmp_path)
    result = bb_usd("card", path, "--train-command", "c", "--machine", "m", "--notes", tmp_path / "nope.md")
    assert result.returncode != 0
    assert "nope.md: cannot read the notes file" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "MODEL_CARD.md").exists()


def test_the_card_shows_the_runs_training_curves(bb_usd, tmp_path):
    checkpoint = _checkpoint(tmp_path)
    log = tmp_path / "train.jsonl"
    entries = [{"step": 0, "val_structure": {"floating_openings": 0.6, "wall_ends_meeting": 0.2}}]
    entries += [{"step": s, "total": 1 / s, "box": 0.5 / s, "class": 0.5 / s} for s in range(25, 201, 25)]
    entries += [{"step": 200, "total": 0.005, "box": 0.002, "class": 0.003, "val_total": 0.006}]
    log.write_text("\n".join(json.dumps(e) for e in entries) + "\n")
    out = tmp_path / "card" / "MODEL_CARD.md"
    out.parent.mkdir()
    result = bb_usd("card", checkpoint, "--train-command", "x", "--machine", "y", "--out", out, "--curves", log)
    assert result.returncode == 0, result.stderr
    assert "![training and val losses" in out.read_text() and "(training_curves.png)" in out.read_text()
    with Image.open(out.parent / "training_curves.png") as picture:
        assert picture.size == (1600, 450)
        assert len(picture.getcolors(1 << 16) or []) > 10  # lines drawn, not a blank canvas
    log.write_text("not json\n")
    result = bb_usd("card", checkpoint, "--train-command", "x", "--machine", "y", "--out", out, "--curves", log)
    assert result.returncode == 2 and "train.jsonl: not a train.jsonl log" in result.stderr
