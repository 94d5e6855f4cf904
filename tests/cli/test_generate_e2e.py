"""The foundation's "done when", as a user runs it: `bb-usd generate` (procedural layout source),
then `bb-usd validate`, then a plain usd-core (without our plugin) opening the result."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

PROMPT = "a three-storey red brick townhouse with a gable roof and two balconies"


@pytest.fixture(scope="module")
def townhouse(tmp_path_factory, bb_usd) -> Path:
    out = tmp_path_factory.mktemp("e2e") / "out"
    result = bb_usd("generate", PROMPT, "--out", out, "--seed", "0", "--layout-source", "procedural")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == str(out / "building.usda")
    return out


def test_generate_writes_the_file_set(townhouse):
    for name in (
        "building.usda",
        "layout.usda",
        "styles.usda",
        "edits.usda",
        "layout.json",
        "preview.png",
        "layout.png",
    ):
        assert (townhouse / name).is_file(), name
    payloads = list((townhouse / "geometry").glob("*/*.usdc"))
    layout = json.loads((townhouse / "layout.json").read_text())
    assert {p.parent.name for p in payloads} == {c["id"] for c in layout["components"]}


def test_validate_reports_zero_errors(townhouse, bb_usd):
    result = bb_usd("validate", townhouse, "--max-combinations", "80")
    assert result.returncode == 0, result.stdout + result.stderr
    assert ": 0 errors, 0 warnings" in result.stdout.splitlines()[-1]


def test_the_prompt_is_honoured(townhouse):
    layout = json.loads((townhouse / "layout.json").read_text())
    assert layout["storeys"] == 3
    assert layout["generator"] == {"source": "procedural", "model": "blocks-grammar", "checkpoint": None}
    by_category = {}
    for comp in layout["components"]:
        by_category.setdefault(comp["category"], []).append(comp)
    assert len(by_category["balcony"]) == 2
    assert {c["style"]["family"] for c in by_category["roof"]} == {"gable"}
    assert {c["style"]["material"] for c in by_category["wall"]} == {"brick_red"}
    assert 8 <= len(layout["components"]) <= 64


def test_same_seed_same_files(townhouse, tmp_path, bb_usd):
    again = tmp_path / "out"  # same folder name: it is the asset name in assetInfo
    bb_usd("generate", PROMPT, "--out", again, "--seed", "0", "--layout-source", "procedural", check=True)
    for name in ("layout.json", "layout.usda", "styles.usda", "building.usda", "geometry/Wall_0000/plain.usdc"):
        assert (again / name).read_bytes() == (townhouse / name).read_bytes(), name


PLAIN_USD_CHECK = textwrap.dedent("""
    import json, sys
    from pxr import Plug, Usd, UsdGeom
    assert not any(p.name == "bbSchemas" for p in Plug.Registry().GetAllPlugins())
    stage = Usd.Stage.Open(sys.argv[1])
    kinds = {}
    result = {"windows": 0, "bad": []}
    for prim in stage.Traverse():
        kind = Usd.ModelAPI(prim).GetKind()
        if prim.GetTypeName() == "BBComponent":
            parent_kind = Usd.ModelAPI(prim.GetParent()).GetKind()
            geom_kind = Usd.ModelAPI(prim.GetChild("Geom")).GetKind()
            if kind != "group" or parent_kind not in ("group", "assembly") or geom_kind != "component":
                result["bad"].append(f"kinds at {prim.GetPath()}: {parent_kind}/{kind}/{geom_kind}")
            if not prim.IsA(UsdGeom.Xformable):
                result["bad"].append(f"not Xformable without plugin: {prim.GetPath()}")
            if prim.GetAttribute("bb:category").Get() == "window":
                result["windows"] += 1
                parent = prim.GetParent()
                targets = prim.GetRelationship("bb:attachment:target").GetTargets()
                if parent.GetAttribute("bb:category").Get() != "wall" or targets != [parent.GetPath()]:
                    result["bad"].append(f"window not under its wall: {prim.GetPath()} -> {targets}")
    building = stage.GetPrimAtPath("/Building")
    result["root_kind"] = Usd.ModelAPI(building).GetKind()
    result["root_xformable"] = building.IsA(UsdGeom.Xformable)
    print(json.dumps(result))
""")


def test_plain_usd_core_sees_the_hierarchy_and_attachments(townhouse):
    result = subprocess.run(
        [sys.executable, "-c", PLAIN_USD_CHECK, str(townhouse / "building.usda")],
        capture_output=True,
        text=True,
        cwd=townhouse,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["bad"] == []
    assert report["windows"] >= 3
    assert report["root_kind"] == "assembly" and report["root_xformable"]
