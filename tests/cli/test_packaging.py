"""The house: one import root, resources found through the package, a `bb-usd` that runs anywhere."""

import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _pyproject() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())


def test_every_package_folder_is_listed_for_install():
    config = _pyproject()["tool"]["setuptools"]
    mapping = config["package-dir"]
    listed = set(config["packages"])
    found = set()
    for name, folder in mapping.items():
        for init in (REPO / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(REPO / folder)
            found.add(".".join([name, *rel.parts]) if rel.parts else name)
    assert found == listed


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(REPO)],
        check=True,
        capture_output=True,
    )
    return zipfile.ZipFile(next(out.glob("*.whl")))


def test_the_wheel_has_one_import_root_and_its_resources(wheel):
    names = wheel.namelist()
    roots = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert roots == {"bb_usd"}
    for needed in (
        "bb_usd/schemas_usd/plugInfo.json",
        "bb_usd/schemas_usd/generatedSchema.usda",
        "bb_usd/asset_prims/materials.usda",
        "bb_usd/asset_prims/window/casement.usda",
        "bb_usd/model/__init__.py",
        "bb_usd/model/layout_model.pt",
        "bb_usd/model/MODEL_CARD.md",
        "bb_usd/metrics/paraphrased_prompts.jsonl",
        "bb_usd/model/baselines/diffuscene.pt",
        "bb_usd/model/baselines/atiss.pt",
        "bb_usd/py.typed",
    ):
        assert needed in names, needed


def test_the_model_package_ships_code_configs_checkpoints_and_the_card_only(wheel):
    shipped = [n.removeprefix("bb_usd/model/") for n in wheel.namelist() if n.startswith("bb_usd/model/")]
    others = [
        n
        for n in shipped
        if not (
            n.endswith((".py", ".pt")) or n == "MODEL_CARD.md" or (n.startswith("configs/") and n.endswith(".toml"))
        )
    ]
    assert len(shipped) > 20 and not others  # results (evals, tuning runs, curves) live in docs/eval


def test_the_command_runs_from_any_folder(tmp_path):
    result = subprocess.run([str(BIN / "bb-usd"), "schema"], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert '"components"' in result.stdout
