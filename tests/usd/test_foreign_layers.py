"""Layers written by other tools: unknown prims, attributes of the wrong type, unknown variant
selections, broken or missing sublayers, sublayer cycles and missing payload files.

What survives composition is kept and worked with; what would make bb-usd act on a stage missing
opinions is one error line naming the layer, a non-zero exit and no file touched. `validate`
reports each case instead of failing on it.
"""

import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bb_usd.cli import main as cli_main
from bb_usd.errors import InputError
from bb_usd.usd.edits import rebuild
from bb_usd.usd.read_stage import open_building
from bb_usd.usd.stage import geometry_path

from edit_helpers import copy_building, file_hashes

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

WALL = "Wall_0000"
COMMANDS = (
    ("edit", "{dir}", "--set", f"{WALL}.material=stone"),
    ("rebuild", "{dir}"),
    ("export", "{dir}", "--format", "obj"),
)


def append_to_edits(folder: Path, text: str) -> None:
    with open(folder / "edits.usda", "a", encoding="utf-8") as edits:
        edits.write(text)


def over_wall(body: str, metadata: str = "") -> str:
    return f'\nover "Building"\n{{\n    over "{WALL}"{metadata}\n    {{\n        {body}\n    }}\n}}\n'


def add_sublayer(folder: Path, layer: str, sublayer: str) -> None:
    path = folder / layer
    text = path.read_text(encoding="utf-8")
    path.write_text(
        text.replace('upAxis = "Z"', f'upAxis = "Z"\n    subLayers = [@./{sublayer}@]', 1), encoding="utf-8"
    )


def run(capfd, *args) -> tuple[int, str, str]:
    """The CLI in this process (a subprocess per call would cost a second of imports each);
    capfd captures file descriptors, so USD's own diagnostics are counted too."""
    capfd.readouterr()
    code = cli_main([str(a) for a in args])
    out, err = capfd.readouterr()
    return code, out, err


def selected_style(folder: Path, component: str) -> str:
    return open_building(folder).layout.component(component).style.family


BREAKAGES = {
    # case: (how another tool broke the folder, the file the error must name, what it must say)
    "wrong-type size": (
        lambda d: append_to_edits(d, over_wall('string bb:size = "big"')),
        "edits.usda",
        "bb:size is authored as string",
    ),
    "wrong-type category": (
        lambda d: append_to_edits(d, over_wall("int bb:category = 3")),
        "edits.usda",
        "bb:category is authored as int",
    ),
    "unknown variant": (
        lambda d: append_to_edits(
            d, over_wall("", ' (\n        variants = {\n            string style = "nonexistent"\n        }\n    )')
        ),
        "edits.usda",
        "style variant 'nonexistent'",
    ),
    "unparseable edits": (lambda d: append_to_edits(d, "this is not usda {{{\n"), "edits.usda", "cannot be read"),
    "emptied edits": (lambda d: (d / "edits.usda").write_text(""), "edits.usda", "not a valid usda layer"),
    "binary garbage layout": (
        lambda d: (d / "layout.usda").write_bytes(bytes(range(256)) * 8),
        "layout.usda",
        "cannot be read",
    ),
    "missing sublayer": (lambda d: (d / "styles.usda").unlink(), "styles.usda", "missing"),
    "sublayer cycle": (lambda d: add_sublayer(d, "edits.usda", "building.usda"), "edits.usda", "cycle"),
}


@pytest.mark.parametrize("case", list(BREAKAGES))
def test_a_broken_layer_is_one_line_naming_it_and_nothing_is_written(capfd, lean_house, case):
    breakage, culprit, says = BREAKAGES[case]
    breakage(lean_house)
    before = file_hashes(lean_house)
    for command in COMMANDS:
        code, _, err = run(capfd, *(arg.format(dir=lean_house) for arg in command))
        assert code == 2, (command, err)
        assert err.count("\n") == 1 and err.startswith("bb-usd: error: "), err
        assert culprit in err and says in err, err
        assert file_hashes(lean_house) == before, command


@pytest.mark.parametrize("case", list(BREAKAGES))
def test_validate_reports_a_broken_layer_rather_than_failing(capfd, lean_house, case):
    BREAKAGES[case][0](lean_house)
    code, out, err = run(capfd, "validate", lean_house)
    assert code == 1, out + err
    assert "error " in out and "internal error" not in err


def test_another_tools_prims_and_attributes_survive_an_edit(capfd, lean_house):
    append_to_edits(
        lean_house,
        '\ndef "Building"\n{\n    def HoudiniCrowd "Crowd"\n    {\n        custom int crowd:agents = 12\n'
        f'    }}\n    over "{WALL}"\n    {{\n        def SomeUnknownType "Extra"\n        {{\n        }}\n'
        '        custom string studio:note = "keep me"\n    }\n}\n',
    )
    assert run(capfd, "validate", lean_house)[0] == 0
    code, _, err = run(capfd, "edit", lean_house, "--set", f"{WALL}.material=stone")
    assert code == 0, err
    building = open_building(lean_house)
    assert building.layout.component(WALL).style.material == "stone"
    crowd = building.stage.GetPrimAtPath("/Building/Crowd")
    assert crowd.GetTypeName() == "HoudiniCrowd" and crowd.GetAttribute("crowd:agents").Get() == 12
    wall = building.prim(WALL)
    assert wall.GetChild("Extra").GetTypeName() == "SomeUnknownType"
    assert wall.GetAttribute("studio:note").Get() == "keep me"


def test_a_missing_payload_file_fails_the_export_and_a_rebuild_restores_it(capfd, lean_house):
    payload = lean_house / geometry_path(WALL, selected_style(lean_house, WALL))
    payload.unlink()
    code, _, err = run(capfd, "export", lean_house, "--format", "obj")
    assert code == 2 and err.count("\n") == 1, err
    assert payload.name in err and "bb-usd rebuild" in err
    assert not (lean_house / "export").exists()
    assert WALL in rebuild(lean_house, bake_all=False)
    assert payload.is_file()
    assert run(capfd, "export", lean_house, "--format", "obj")[0] == 0


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.floats(0, 1), junk=st.text(max_size=40))
def test_an_edits_layer_cut_short_or_spliced_opens_or_is_refused_in_one_line(
    small_house_lean, tmp_path_factory, cut, junk
):
    """Another tool that crashed mid-write leaves a truncated or spliced edits.usda."""
    folder = copy_building(small_house_lean, tmp_path_factory.mktemp("cut") / "house")
    edits = folder / "edits.usda"
    text = edits.read_text(encoding="utf-8") + over_wall('custom string studio:note = "x"')
    at = int(cut * len(text))
    edits.write_text(text[:at] + junk + text[at:], encoding="utf-8")
    try:
        open_building(folder)
    except InputError as exc:
        assert "\n" not in str(exc) and "edits.usda" in str(exc)
    finally:
        shutil.rmtree(folder)
