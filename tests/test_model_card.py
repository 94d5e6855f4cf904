"""`bb-usd card`: the card states what the checkpoint says about itself, and only the metrics of
a report that scored that very file."""

import json

import bb_usd  # noqa: F401
from bb_usd.model.checkpoint import file_sha256, save_checkpoint
from bb_usd.model.transformer import LayoutDenoiser


def _checkpoint(folder):
    kwargs = {"width": 32, "depth": 1, "heads": 4}
    meta = {"n_slots": 64, "padding": "real", "steps": 3, "wall_time_s": 90.0,
            "config": {"network": kwargs, "batch": 4, "lr": 5e-4, "data": "data/blocks"}}
    return save_checkpoint(folder / "m.pt", family="transformer", network=LayoutDenoiser(**kwargs),
                           model_kwargs=kwargs, diffusion_kwargs={"steps": 1000}, step=3, meta=meta)


def _report(folder, sha256):
    (folder / "eval.json").write_text(json.dumps({"protocol": {"checkpoints": {"ours": {"sha256": sha256}}}}))
    (folder / "eval.md").write_text("## Evaluation\n\n| set | layout FD |\n|---|---|\n| ours | 12.5 |\n")


def test_card_states_training_facts_and_the_matching_report(bb_usd, tmp_path):
    path = _checkpoint(tmp_path)
    _report(tmp_path, file_sha256(path))
    notes = tmp_path / "notes.md"
    notes.write_text("Trained twice; this is the second run.\n")
    result = bb_usd("card", path, "--train-command", "bb-usd train --config x.toml", "--machine", "a laptop",
                    "--notes", notes)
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
