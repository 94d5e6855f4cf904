"""bb_usd.files: a file is replaced whole or not at all."""

import pytest

from bb_usd.files import replacing, temporary_sibling, write_atomically


def test_a_finished_write_replaces_the_target_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "layer.usda"
    target.write_text("old")
    write_atomically(target, "new")
    assert target.read_text() == "new" and [p.name for p in tmp_path.iterdir()] == ["layer.usda"]


def test_a_failed_write_leaves_the_target_and_no_temporary(tmp_path):
    target = tmp_path / "layer.usda"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), replacing(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("killed mid-write")
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["layer.usda"]


def test_temporary_names_are_hidden_unique_and_keep_the_suffix(tmp_path):
    target = tmp_path / "Wall_0003" / "plain.usdc"
    first, second = temporary_sibling(target), temporary_sibling(target)
    assert first != second and first.parent == target.parent
    assert first.name.startswith(".plain.usdc.tmp-") and first.suffix == ".usdc"
