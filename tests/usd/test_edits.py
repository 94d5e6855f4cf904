"""bb-usd edit: validated, atomic, undoable edits in edits.usda, and rebuilds from the composed stage."""

import json
import os
import subprocess
import time

import pytest
from pxr import Gf, Sdf, Usd

import bb_usd.files as files_module
from bb_usd.assets.templates import templates
from bb_usd.cli import main as cli_main
from bb_usd.edit_ops import Add, EditSet, Move, Remove, Resize, SetVariant
from bb_usd.errors import InputError
from bb_usd.layout import Box
from bb_usd.pcg.build import geometry_path
from bb_usd.planners.chat_schema import palette_keys
from bb_usd.rules import wall_normal_axis
from bb_usd.usd.edits import apply_edit_set, rebuild, undo_last_edit_set
from bb_usd.usd.lock import building_lock
from bb_usd.usd.read_stage import open_building

from conftest import BB_USD_SCRIPT
from edit_helpers import copy_building, file_hashes, flattened, generate_office, payload_writes
from planner_helpers import FakeServer, chat, unset_llm_environment

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    return generate_office(tmp_path_factory.mktemp("generated") / "office")


@pytest.fixture
def office(generated, tmp_path, monkeypatch):
    unset_llm_environment(monkeypatch)  # the fake server is local: no proxy, no LLM settings
    return copy_building(generated, tmp_path / "office")


def changed_files(before: dict, after: dict) -> set[str]:
    return {name for name in before.keys() | after.keys() if before.get(name) != after.get(name)}


def wall_materials(folder) -> list[str]:
    """The selected material variant of every active wall of the composed stage."""
    stage = Usd.Stage.Open(str(folder / "building.usda"), Usd.Stage.LoadNone)
    return [
        p.GetVariantSets().GetVariantSelection("material")
        for p in stage.Traverse()
        if p.GetTypeName() == "BBComponent" and p.GetAttribute("bb:category").Get() == "wall"
    ]


def test_words_switch_every_wall_to_red_brick_in_edits_usda_only_and_undo_restores_exactly(bb_usd, office):
    before_files, before_stage = file_hashes(office), flattened(office)

    done = bb_usd("edit", str(office), "switch the walls to red brick")
    assert done.returncode == 0, done.stderr
    changed = {name for name in changed_files(before_files, file_hashes(office)) if not name.startswith(".bb-usd/")}
    assert changed == {"edits.usda"}
    materials = wall_materials(office)
    assert len(materials) == 12 and set(materials) == {"brick_red"}
    assert flattened(office) != before_stage

    undone = bb_usd("edit", str(office), "--undo")
    assert undone.returncode == 0, undone.stderr
    assert flattened(office) == before_stage
    assert file_hashes(office) == before_files  # the history is gone too


def test_adding_a_window_builds_it_and_recarves_only_its_wall(bb_usd, office):
    wall_payload = office / geometry_path("Wall_0003", "curtain")
    wall_before = wall_payload.read_bytes()
    layout_before = (office / "layout.usda").read_bytes()
    written_before = payload_writes(office)
    result = apply_edit_set(
        office, EditSet(ops=[Add(category="window", on="Wall_0003", uv=(0.3, 0.5), size=(1.0, 1.4))])
    )

    (applied,) = result.applied
    new_id = applied.rsplit(": ", 1)[1]
    assert set(result.rebuilt) == {"Wall_0003", new_id}
    written_after = payload_writes(office)
    rewritten = {p.split("/")[1] for p, inode in written_before.items() if written_after[p] != inode}
    assert rewritten == {"Wall_0003"}  # no other payload file was written again, even unchanged
    building = open_building(office)
    window = building.layout.component(new_id)
    assert window.parent == "Wall_0003" and window.attachment.target == "Wall_0003"
    wall = building.layout.component("Wall_0003")
    along = 1 - wall_normal_axis(Box(category="wall", center=wall.center_m, size=wall.size_m))
    assert window.size_m[along] == pytest.approx(1.0) and window.size_m[2] == pytest.approx(1.4)
    assert window.size_m[1 - along] == pytest.approx(wall.size_m[1 - along])  # as deep as the wall
    assert (office / geometry_path(new_id, window.style.family)).is_file()
    assert wall_payload.read_bytes() != wall_before
    assert (office / "layout.usda").read_bytes() == layout_before
    assert bb_usd("validate", str(office), "--max-combinations", "4").returncode == 0

    undo_last_edit_set(office)
    assert wall_payload.read_bytes() == wall_before
    assert not (office / "geometry" / new_id).exists()


def test_remove_resize_and_move_in_one_set(office):
    building = open_building(office)
    window = building.layout.component("Window_0035")
    result = apply_edit_set(
        office,
        EditSet(
            ops=[
                Remove(target="Roof_0029"),
                Resize(target="Window_0035", size=(1.2, 0, 1.6)),
                Move(target="Window_0035", by=(0.1, 0, 0)),
            ]
        ),
    )
    after = open_building(office)
    assert "Roof_0029" not in after.paths
    assert not after.stage.GetPrimAtPath(building.paths["Roof_0029"]).IsActive()
    moved = after.layout.component("Window_0035")
    assert moved.size_m == pytest.approx((1.2, window.size_m[1], 1.6))
    assert moved.center_m == pytest.approx((window.center_m[0] + 0.1, *window.center_m[1:]))
    assert {"Window_0035", window.parent} <= set(result.rebuilt)  # the edit rebuilt them itself
    assert rebuild(office) == []  # so nothing is stale after it


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "Wall_0099.style=plain"], "set: Wall_0099 is not a component of "),
        (["--set", "Wall_0003.style=red_brick"], "set: Wall_0003.style: 'red_brick' is not a wall style (allowed: "),
        (["--set", "Wall_0003.material=gold"], "'gold' is not a wall material"),
        (
            ["--set", "Accessory_0044.style=dormer"],
            "set: Accessory_0044.style: 'dormer' does not stand on a wall (styles that do: lamp, sign)",
        ),
        (
            ["--set", "Roof_0028.style=flat", "--set", "Accessory_0046.style=dormer"],
            "edit 2 (set): Accessory_0046.style: 'dormer' does not stand on a flat roof "
            "(styles that do: antenna, rooftop_unit)",
        ),
        (["--set", "Wall_0003.colour=red"], "--set: 'colour' is not an editable attribute"),
        (["--set", "Wall_0003"], "--set: expected ID.key=value"),
        (["--set", "Window_0035.size=1,2"], "--set size: expected 3 comma-separated numbers"),
        (["--set", "Window_0035.size=-1,0,1"], "--set: size.0: Input should be greater than or equal to 0"),
        (["--move", "Window_0035=100,0,0"], "move: the window would reach outside Wall_0000 (width)"),
        (["--add", "window", "--on", "Wall_0000", "--uv", "1.5,0.5", "--size", "1,1"], "--add: uv.0:"),
        (
            ["--add", "window", "--on", "Window_0035", "--uv", "0.5,0.5", "--size", "1,1"],
            "a window cannot go on Window_0035",
        ),
        (
            ["--add", "gazebo", "--on", "Wall_0000", "--uv", "0.5,0.5", "--size", "1,1"],
            "--add: category: unknown category 'gazebo'",
        ),
        (["--add", "window", "--on", "Wall_0000"], "--add: needs --on ID, --uv u,v and --size width,height"),
        (["--remove", "Roof_0029", "--remove", "Roof_0029"], "edit 2 (remove): Roof_0029 was removed"),
        (["make it prettier"], "INSTRUCTION: nothing in 'make it prettier' maps to an edit"),
        (["--undo"], "nothing to undo"),
        (["--undo", "--remove", "Roof_0029"], "--undo: takes no other edit"),
    ],
)
def test_a_bad_edit_is_one_line_exit_2_and_nothing_is_written(office, args, message, capsys):
    """In-process through the CLI's own entry point (a process per case costs seconds each);
    the subprocess tests in this file cover the process boundary."""
    before = file_hashes(office)
    code = cli_main(["edit", str(office), *args])
    err = capsys.readouterr().err
    assert code == 2, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("bb-usd: error: ") and message in last, err
    assert "Traceback" not in err
    assert file_hashes(office) == before


def test_an_overlapping_window_is_refused(office):
    window = open_building(office).layout.component("Window_0035")
    wall = open_building(office).layout.component(window.parent)
    u, v = window.attachment.uv
    with pytest.raises(InputError, match="would overlap Window_0035"):
        apply_edit_set(office, EditSet(ops=[Add(category="window", on=wall.id, uv=(u, v), size=(0.5, 0.5))]))


def test_a_missing_folder_and_a_folder_without_a_building_are_one_line_errors(bb_usd, tmp_path):
    done = bb_usd("edit", str(tmp_path / "nowhere"), "--remove", "Roof_0001")
    assert done.returncode == 2 and "no building.usda in this folder" in done.stderr
    not_a_building = tmp_path / "notes"
    not_a_building.mkdir()
    (not_a_building / "readme.txt").write_text("not a building")
    done = bb_usd("edit", str(not_a_building), "--remove", "Roof_0001")
    assert done.returncode == 2 and "no building.usda in this folder" in done.stderr
    assert [p.name for p in not_a_building.iterdir()] == ["readme.txt"]


def test_edits_authored_by_another_tool_are_honoured_by_rebuild(office):
    window = open_building(office).layout.component("Window_0036")
    layer = Sdf.Layer.FindOrOpen(str(office / "edits.usda"))
    stage = Usd.Stage.Open(str(office / "building.usda"), Usd.Stage.LoadNone)
    stage.SetEditTarget(layer)
    prim = stage.GetPrimAtPath(open_building(office).paths["Window_0036"])
    prim.GetAttribute("bb:size").Set(Gf.Vec3f(0.8, window.size_m[1], 1.0))
    layer.Save()

    assert set(rebuild(office)) == {"Window_0036", window.parent}
    assert rebuild(office) == []


def test_a_layer_above_edits_usda_counts_too(office):
    building = office / "building.usda"
    above = Sdf.Layer.CreateNew(str(office / "shot.usda"))
    spec = Sdf.CreatePrimInLayer(above, open_building(office).paths["Window_0037"])
    spec.specifier = Sdf.SpecifierOver
    attr = Sdf.AttributeSpec(spec, "bb:size", Sdf.ValueTypeNames.Float3)
    attr.default = Gf.Vec3f(0.7, 0.15, 0.9)
    above.Save()
    root = Sdf.Layer.FindOrOpen(str(building))
    root.subLayerPaths.insert(0, "./shot.usda")
    root.Save()

    assert "Window_0037" in rebuild(office)
    assert open_building(office).layout.component("Window_0037").size_m == pytest.approx((0.7, 0.15, 0.9))


def test_undo_refuses_when_another_tool_changed_edits_usda_since(office):
    apply_edit_set(office, EditSet(ops=[SetVariant(target="Wall_0000", key="material", value="stone")]))
    with open(office / "edits.usda", "a") as f:
        f.write("\n")
    before = file_hashes(office)
    with pytest.raises(InputError, match="changed by another tool since the last edit set"):
        undo_last_edit_set(office)
    assert file_hashes(office) == before


def test_a_crash_before_the_commit_leaves_the_old_layer_and_undo_drops_the_record(office, monkeypatch):
    edits_before = (office / "edits.usda").read_bytes()
    real_replace = os.replace

    def crash_on_edits(src, dst):
        if str(dst).endswith("edits.usda"):
            raise KeyboardInterrupt
        real_replace(src, dst)

    monkeypatch.setattr(files_module.os, "replace", crash_on_edits)
    with pytest.raises(KeyboardInterrupt):
        apply_edit_set(office, EditSet(ops=[SetVariant(target="Wall_0000", key="material", value="stone")]))
    monkeypatch.setattr(files_module.os, "replace", real_replace)
    assert (office / "edits.usda").read_bytes() == edits_before
    result = undo_last_edit_set(office)
    assert "never landed" in result.applied[0]
    assert (office / "edits.usda").read_bytes() == edits_before


def test_the_history_records_the_edit_set(office):
    assert cli_main(["edit", str(office), "make the ground-floor windows arched"]) == 0
    (record,) = [json.loads(p.read_text()) for p in (office / ".bb-usd" / "edits").glob("*.json")]
    assert record["edit_set"]["instruction"] == "make the ground-floor windows arched"
    assert all(op["op"] == "set" and op["value"] == "arched" for op in record["edit_set"]["ops"])


def test_replanning_with_another_planner_rewrites_styles_usda_only(office, caplog):
    apply_edit_set(office, EditSet(ops=[SetVariant(target="Wall_0000", key="material", value="stone")]))
    before = file_hashes(office)
    assert cli_main(["plan", str(office)]) == 0
    assert changed_files(before, file_hashes(office)) == set()  # the same planner: byte-identical

    keys = palette_keys(open_building(office).layout, templates())
    answer = {
        key: {
            "family": styles[-1].name,
            "material": templates()[category].style_materials[styles[-1].name][-1],
            "rationale": "the fake model's pick",
        }
        for key, (category, styles) in keys.items()
    }
    server = FakeServer()
    server.reply = lambda request: chat(json.dumps(answer))
    try:
        code = cli_main(
            ["plan", str(office), "--planner", "openai", "--llm-base-url", server.base_url, "--llm-model", "fake"]
        )
    finally:
        server.close()
    assert code == 0 and not any("falling back" in r.getMessage() for r in caplog.records)
    assert changed_files(before, file_hashes(office)) == {"styles.usda"}
    styles = (office / "styles.usda").read_text()
    assert "the fake model's pick" in styles and '"openai"' in styles


def test_regenerating_keeps_edits_usda_and_rebuilds_what_it_changes(office):
    result = apply_edit_set(
        office, EditSet(ops=[Add(category="window", on="Wall_0003", uv=(0.3, 0.5), size=(1.0, 1.4))])
    )
    new_id = result.applied[0].rsplit(": ", 1)[1]
    edits_before = (office / "edits.usda").read_bytes()
    layout_before = (office / "layout.usda").read_bytes()
    generate_office(office)
    assert (office / "edits.usda").read_bytes() == edits_before
    assert (office / "layout.usda").read_bytes() == layout_before
    assert (office / "geometry" / new_id).is_dir()
    assert rebuild(office) == []


def test_a_window_resized_by_another_tool_rebuilds_exactly_its_and_its_walls_payloads(office, capsys):
    building = open_building(office)
    window = building.layout.component("Window_0036")
    stage = Usd.Stage.Open(str(office / "building.usda"), Usd.Stage.LoadNone)
    layer = Sdf.Layer.FindOrOpen(str(office / "edits.usda"))
    stage.SetEditTarget(layer)
    stage.GetPrimAtPath(building.paths["Window_0036"]).GetAttribute("bb:size").Set(
        Gf.Vec3f(window.size_m[0] * 0.8, window.size_m[1], window.size_m[2] * 0.8)
    )
    layer.Save()
    before = file_hashes(office)

    assert cli_main(["rebuild", str(office)]) == 0
    printed = capsys.readouterr().out.strip()
    assert printed.startswith("rebuilt: ") and set(printed[len("rebuilt: ") :].split(", ")) == {
        "Window_0036",
        window.parent,
    }
    changed = changed_files(before, file_hashes(office))
    rebuilt_folders = {f"geometry/{window.parent}", "geometry/Window_0036"}
    assert changed and {name.rsplit("/", 1)[0] for name in changed} == rebuilt_folders
    baked = {p for p in before if p.rsplit("/", 1)[0] in rebuilt_folders}
    assert changed == baked  # every baked style of both, and nothing else


def test_an_edit_waits_while_another_process_holds_the_buildings_lock(office):
    wall = next(c.id for c in open_building(office).layout.components if c.category == "wall")
    args = [str(BB_USD_SCRIPT), "edit", str(office), "--set", f"{wall}.material=stone"]
    with building_lock(office):
        waiting = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(4)
        assert waiting.poll() is None  # it waits for the holder
    out, err = waiting.communicate(timeout=180)
    assert waiting.returncode == 0, err
    assert wall_materials(office).count("stone") >= 1


def test_two_edits_at_once_both_land_one_after_the_other(office):
    walls = [c.id for c in open_building(office).layout.components if c.category == "wall"][:2]
    before = [open_building(office).layout.component(w).style.material for w in walls]
    assert not {"stone", "timber"} & set(before)
    edits_before = (office / "edits.usda").read_bytes()
    runs = [
        subprocess.Popen(
            [str(BB_USD_SCRIPT), "edit", str(office), "--set", f"{wall}.material={material}"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for wall, material in zip(walls, ["stone", "timber"])
    ]
    for run in runs:
        _, err = run.communicate(timeout=180)
        assert run.returncode == 0, err
    layout = open_building(office).layout
    assert {layout.component(w).style.material for w in walls} == {"stone", "timber"}
    assert len(list((office / ".bb-usd" / "edits").glob("*.json"))) == 2
    # Each set undoes cleanly: neither clobbered the other, so undo peels them off one at a time.
    undo_last_edit_set(office)
    still = [open_building(office).layout.component(w).style.material for w in walls]
    assert sorted(m == b for m, b in zip(still, before)) == [False, True]
    undo_last_edit_set(office)
    assert [open_building(office).layout.component(w).style.material for w in walls] == before
    assert (office / "edits.usda").read_bytes() == edits_before


@pytest.mark.parametrize("command", [["rebuild"], ["edit", "--undo"], ["plan"], ["edit", "--remove", "Roof_0029"]])
def test_a_lock_held_too_long_is_a_one_line_error_and_nothing_is_written(office, monkeypatch, capsys, command):
    """Every command that writes into a building takes its lock: an undo and a re-plan too."""
    apply_edit_set(office, EditSet(ops=[SetVariant(target="Wall_0000", key="material", value="stone")]))
    monkeypatch.setenv("BB_LOCK_TIMEOUT_S", "0.3")
    before = file_hashes(office)
    with building_lock(office):  # another descriptor: flock conflicts even in-process
        assert cli_main([command[0], str(office), *command[1:]]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "another bb-usd process is editing or rebuilding this building" in err
    assert file_hashes(office) == before


def test_in_one_process_a_failed_set_leaves_no_opinion_and_an_undo_shows_at_once(office):
    """A DCC's Python or a farm worker keeps layers cached between calls: what it opens next must
    be what the files say, after a set that failed halfway and after an undo a moment later."""
    window = open_building(office).layout.component("Window_0035")
    with pytest.raises(InputError):
        apply_edit_set(
            office, EditSet(ops=[Resize(target="Window_0035", size=(0, 0, 1.1)), Remove(target="Nope_0001")])
        )
    assert open_building(office).layout.component("Window_0035").size_m == pytest.approx(window.size_m)

    held = open_building(office)  # a caller holding the building keeps its layers alive
    apply_edit_set(office, EditSet(ops=[Resize(target="Window_0035", size=(0, 0, 1.1))]))
    assert open_building(office).layout.component("Window_0035").size_m[2] == pytest.approx(1.1)
    undone = undo_last_edit_set(office)
    assert set(undone.rebuilt) >= {"Window_0035"}  # the undo sees its own change, and rebuilds
    assert open_building(office).layout.component("Window_0035").size_m == pytest.approx(window.size_m)
    assert rebuild(office) == [] and held.folder == office
