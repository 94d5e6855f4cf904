"""The Python API (bb_usd/api.py): the README's example runs as written, and the package stays
light until the API is used."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

import bb_usd
from bb_usd import api

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

README = Path(__file__).parents[2] / "README.md"


def readme_example() -> str:
    section = README.read_text(encoding="utf-8").split("### From Python", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_example_runs_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(readme_example(), "README.md", "exec"), {})
    printed = capsys.readouterr().out
    edited, rebuilt, exported = printed.strip().splitlines()
    applied, rebuilt_by_edit = (ast.literal_eval(part) for part in edited.split(" rebuilt: "))
    wall = re.search(r"set (\w+)\.material", applied[0]).group(1)
    window = re.search(r"resize (\w+) ", applied[1]).group(1)
    assert set(rebuilt_by_edit) == {wall, window}  # the window's new size, carved anew in its wall
    assert rebuilt == "rebuilt: []"  # the rebuild after undo found nothing stale
    glb = tmp_path / "out" / "townhouse" / "export" / "building.glb"
    assert glb.is_file() and str(glb.relative_to(tmp_path)) in printed


def test_every_name_of_the_api_is_on_the_package():
    for name in api.__all__:
        assert getattr(bb_usd, name) is getattr(api, name)
    assert bb_usd.generate_city.__module__ == "bb_usd.city"
    with pytest.raises(AttributeError, match="no attribute 'no_such_thing'"):
        bb_usd.no_such_thing  # noqa: B018


def test_importing_the_package_loads_neither_the_api_nor_torch(tmp_path):
    probe = "import sys, bb_usd; print('bb_usd.api' in sys.modules, 'torch' in sys.modules)"
    # from an empty folder: in the repository root, the source tree's bb_usd/ would be imported
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=tmp_path).stdout
    assert out.split() == ["False", "False"]


def test_an_edit_without_operations_is_one_line(tmp_path):
    with pytest.raises(bb_usd.InputError, match="give at least one operation"):
        bb_usd.edit(tmp_path)
