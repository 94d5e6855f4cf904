"""Class-based restyling: every component inherits its category's class (then its own generated
choices), so one opinion on `/_class_window` restyles every window that has none of its own."""

import os
import shutil

import pytest
from pxr import Sdf, Usd

from bb_usd.city_stage import BUILDINGS_DIR, CITY_FILE, write_city_stage
from bb_usd.cli import main as cli_main
from bb_usd.edit_ops import EditSet, Restyle, SetVariant, parse_set
from bb_usd.planners.instructions import parse_instruction
from bb_usd.usd.classes import choices_path, class_path
from bb_usd.usd.edits import apply_edit_set, rebuild, stale_components, undo_last_edit_set
from bb_usd.usd.read_stage import open_building
from bb_usd.usd.stage import EDITS_FILE, STYLES_FILE

from edit_helpers import file_hashes


@pytest.fixture
def house(small_house_lean, tmp_path):
    """Lean: only the selected styles baked, so a restyle has geometry to build."""
    return shutil.copytree(small_house_lean, tmp_path / "house")


def styles_of(folder, category: str) -> dict[str, str]:
    building = open_building(folder)
    return {c.id: c.style.family for c in building.layout.components if c.category == category}


def test_every_component_inherits_its_category_class_before_its_own_choices(small_house_lean):
    stage = Usd.Stage.Open(str(small_house_lean / "building.usda"), Usd.Stage.LoadNone)
    building = open_building(small_house_lean)
    for comp in building.layout.components:
        prim = stage.GetPrimAtPath(building.paths[comp.id])
        query = Usd.PrimCompositionQuery.GetDirectInherits(prim)
        arcs = [arc.GetTargetNode().path for arc in query.GetCompositionArcs()]
        assert arcs == [class_path(comp.category), choices_path(comp.id)], comp.id
        assert stage.GetPrimAtPath(class_path(comp.category)).IsAbstract()
    # The planner's choices sit on the choices classes: styles.usda has no opinion on a component itself.
    styles = Sdf.Layer.FindOrOpen(str(small_house_lean / STYLES_FILE))
    chosen = [spec for spec in styles.GetPrimAtPath(choices_path("x").GetParentPath()).nameChildren]
    assert len(chosen) == len(building.layout.components)
    assert all(spec.variantSelections.get("style") for spec in chosen)
    assert not [p for p in styles.GetPrimAtPath("/Building").nameChildren if dict(p.variantSelections)]


def test_one_class_opinion_restyles_every_window_and_rebuild_builds_what_it_needs(house, capsys):
    before = styles_of(house, "window")
    assert len(before) >= 3 and "round" not in before.values()
    assert cli_main(["edit", str(house), "--set", "window.style=round"]) == 0
    assert set(styles_of(house, "window").values()) == {"round"}
    edits = Sdf.Layer.FindOrOpen(str(house / EDITS_FILE))
    with_selections = []
    edits.Traverse(
        Sdf.Path.absoluteRootPath,
        lambda path: (
            with_selections.append(path)
            if path.IsPrimPath() and dict(edits.GetPrimAtPath(path).variantSelections)
            else None
        ),
    )
    assert with_selections == [class_path("window")]  # one opinion, on the class
    assert stale_components(house, open_building(house).layout) == [] and rebuild(house) == []
    for window in before:
        assert (house / "geometry" / window / "round.usdc").is_file()


def test_undo_of_a_class_edit_restores_every_file(house):
    before = {k: v for k, v in file_hashes(house).items() if not k.startswith(".bb-usd")}
    apply_edit_set(house, EditSet(ops=[Restyle(category="window", key="style", value="round")]))
    assert file_hashes(house) != before
    undo_last_edit_set(house)
    after = {k: v for k, v in file_hashes(house).items() if not k.startswith(".bb-usd")}
    assert after == before


def test_a_components_own_opinion_beats_its_class_whichever_came_first(house):
    windows = sorted(styles_of(house, "window"))
    keep, later = windows[0], windows[1]
    apply_edit_set(house, EditSet(ops=[SetVariant(target=keep, key="style", value="sliding")]))
    apply_edit_set(house, EditSet(ops=[Restyle(category="window", key="style", value="round")]))
    apply_edit_set(house, EditSet(ops=[SetVariant(target=later, key="style", value="casement")]))
    styles = styles_of(house, "window")
    assert styles[keep] == "sliding" and styles[later] == "casement"
    assert {styles[w] for w in windows[2:]} == {"round"}
    # And the class beats the planner's choice, stronger sublayer though styles.usda is.
    planner = Sdf.Layer.FindOrOpen(str(house / STYLES_FILE))
    assert planner.GetPrimAtPath(choices_path(windows[2])).variantSelections["style"] != "round"


def test_a_material_on_the_class_rebinds_every_wall(house):
    apply_edit_set(house, EditSet(ops=[Restyle(category="wall", key="material", value="stone")]))
    building = open_building(house)
    walls = [c for c in building.layout.components if c.category == "wall"]
    assert walls and {c.style.material for c in walls} == {"stone"}
    assert {c.style.source for c in walls} == {"user"}  # the class carries the edit's BBStyleAPI record


def test_words_about_a_whole_category_map_to_its_class(small_house_lean):
    layout = open_building(small_house_lean).layout
    assert parse_instruction("make all the windows arched", layout).ops == [
        Restyle(category="window", key="style", value="arched")
    ]
    ground = parse_instruction("make the ground-floor windows arched", layout).ops
    assert ground and all(isinstance(op, SetVariant) for op in ground)  # a storey: each window its own


def test_a_class_opinion_over_a_city_restyles_the_windows_of_every_building(small_house_lean, tmp_path):
    buildings = tmp_path / BUILDINGS_DIR
    buildings.mkdir()
    for name in ("B_0000", "B_0001"):
        os.symlink(small_house_lean, buildings / name)
    write_city_stage(tmp_path, ["B_0000", "B_0001"])
    over = Sdf.Layer.CreateNew(str(tmp_path / "district.usda"))
    over.subLayerPaths = [f"./{CITY_FILE}"]
    stage = Usd.Stage.Open(over)
    stage.OverridePrim(class_path("window")).GetVariantSets().SetSelection("style", "round")
    windows = [p for p in stage.Traverse() if p.GetTypeName() == "BBComponent" and p.GetName().startswith("Window")]
    assert len(windows) >= 6
    assert {p.GetVariantSets().GetVariantSelection("style") for p in windows} == {"round"}


@pytest.mark.parametrize(
    "value, message",
    [
        ("window.style=gothic", "window.style"),
        ("awning.style=striped", "this building has no awning"),
        ("window.size=1,1,1", "'size' is not an editable attribute of window"),
    ],
)
def test_a_bad_class_edit_is_one_line_exit_2_and_nothing_is_written(house, capsys, value, message):
    before = (house / EDITS_FILE).read_bytes()
    assert cli_main(["edit", str(house), "--set", value]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert (house / EDITS_FILE).read_bytes() == before


def test_a_building_without_category_classes_refuses_a_class_edit_instead_of_ignoring_it(house, capsys):
    """A building written before the classes: its windows inherit nothing, so an opinion on the
    class would change nothing. Simulated by removing the inherits in the layout layer."""
    layout = Sdf.Layer.FindOrOpen(str(house / "layout.usda"))
    window = next(c for c in open_building(house).layout.components if c.category == "window")
    spec = layout.GetPrimAtPath(open_building(house).paths[window.id])
    spec.inheritPathList.ClearEdits()
    layout.Save()
    before = (house / EDITS_FILE).read_bytes()
    assert cli_main(["edit", str(house), "--set", "window.style=round"]) == 2
    err = capsys.readouterr().err.strip()
    assert f"{window.id} does not inherit /_class_window" in err and len(err.splitlines()) == 1
    assert (house / EDITS_FILE).read_bytes() == before


def test_a_category_name_parses_as_a_restyle_and_an_id_as_a_set():
    assert parse_set("window.style=arched") == Restyle(category="window", key="style", value="arched")
    assert parse_set("Window_0003.style=arched") == SetVariant(target="Window_0003", key="style", value="arched")
