"""Shared fixtures.

`bb_usd` runs the installed console script, as a user does, from an empty folder: run from the
repository root, `python -m bb_usd.cli` would import the source tree's bb_usd/ instead of the
installed package (which alone has model/, schemas_usd/ and asset_prims/ inside it).
"""

import subprocess
import sys
from pathlib import Path

import pytest

BB_USD_SCRIPT = Path(sys.executable).parent / "bb-usd"


@pytest.fixture(scope="session")
def bb_usd(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("cwd")

    def run(*args, check: bool = False) -> subprocess.CompletedProcess:
        return subprocess.run(
            [str(BB_USD_SCRIPT), *map(str, args)], capture_output=True, text=True, cwd=cwd, check=check
        )

    return run


@pytest.fixture(scope="session")
def real_llm():
    """(base_url, model) of a real OpenAI-compatible server (see tests/llm_server.py): the one
    BB_LLM_TEST_BASE_URL names, else xllamacpp's serving Gemma 3 270M, started once for the session."""
    import llm_server

    yield from llm_server.session_server()


SMALL_HOUSE = Path(__file__).parent / "data" / "small_house_boxes.json"


def _build_small_house(tmp_path_factory, name: str, bake_all: bool) -> Path:
    from bb_usd.options import BuildOptions
    from bb_usd.pipeline import build

    out = tmp_path_factory.mktemp(name) / "house"
    build(SMALL_HOUSE, out, options=BuildOptions(bake_all=bake_all, preview=False))
    return out


@pytest.fixture(scope="session")
def small_house(tmp_path_factory) -> Path:
    """tests/data/small_house_boxes.json built once per session, every style baked, no preview.
    Shared by several modules: copy it before changing anything in it."""
    return _build_small_house(tmp_path_factory, "small_house", bake_all=True)


@pytest.fixture(scope="session")
def small_house_lean(tmp_path_factory) -> Path:
    """The same house with only the selected and default styles baked (--no-bake): the cheapest
    building. Shared: copy it before changing anything in it."""
    return _build_small_house(tmp_path_factory, "small_house_lean", bake_all=False)


HOUSE_PROMPT = "a small two-storey house with a gable roof"


@pytest.fixture(scope="session")
def generated_house(bb_usd, tmp_path_factory) -> Path:
    """HOUSE_PROMPT through the installed CLI (`generate --seed 0 --layout-source procedural`),
    once per session, for the interop tests. Shared: copy it before changing anything in it."""
    out = tmp_path_factory.mktemp("generated_house") / "house"
    done = bb_usd("generate", HOUSE_PROMPT, "--out", out, "--seed", "0", "--layout-source", "procedural")
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture
def lean_house(small_house_lean, tmp_path) -> Path:
    """A fresh copy of small_house_lean, for a test that changes its building."""
    from edit_helpers import copy_building

    return copy_building(small_house_lean, tmp_path / "house")
