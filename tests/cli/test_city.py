"""bb-usd city: jobs, prompts, the city stage, and a run killed with SIGKILL that resumes."""

import hashlib
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from pxr import Usd, UsdGeom

from bb_usd.city import city_jobs, read_prompts
from bb_usd.city_stage import BUILDINGS_DIR, CITY_FILE, write_city_stage
from bb_usd.cli import main as cli_main
from bb_usd.errors import InputError

from conftest import BB_USD_SCRIPT

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

PROMPTS = ["a small stucco cottage with a clay tile roof", "an industrial warehouse with a shed roof"]


def test_jobs_use_the_prompts_in_turn_with_one_seed_each():
    jobs = city_jobs(5, PROMPTS, seed=10)
    assert [j.name for j in jobs] == ["B_0000", "B_0001", "B_0002", "B_0003", "B_0004"]
    assert [j.prompt for j in jobs] == [PROMPTS[i % 2] for i in range(5)]
    assert [j.seed for j in jobs] == [10, 11, 12, 13, 14]


def test_bad_prompt_files_are_one_line_errors(tmp_path):
    with pytest.raises(InputError, match=r"^--prompts: cannot read .*missing\.txt"):
        read_prompts(tmp_path / "missing.txt")
    (tmp_path / "empty.txt").write_text("\n  \n")
    with pytest.raises(InputError, match=r"^--prompts: .*empty\.txt holds no prompt$"):
        read_prompts(tmp_path / "empty.txt")
    (tmp_path / "long.txt").write_text("ok\n" + "x" * 3000 + "\n")
    with pytest.raises(InputError, match=r"prompt 2 is longer than 2000 characters"):
        read_prompts(tmp_path / "long.txt")


def quick_city(count: int, out: Path, prompts: Path) -> list[str]:
    """`bb-usd city` arguments for the cheapest buildings: one worker, the grammar, no baking."""
    return [
        "city",
        str(count),
        "--out",
        str(out),
        "--prompts",
        str(prompts),
        "--workers",
        "1",
        "--layout-source",
        "procedural",
        "--no-bake",
    ]


def hashes(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_a_city_killed_midway_resumes_without_redoing_or_losing_a_building(tmp_path):
    prompts = tmp_path / "prompts.txt"
    prompts.write_text("\n".join(PROMPTS) + "\n")
    out = tmp_path / "city"
    args = [str(BB_USD_SCRIPT), *quick_city(3, out, prompts)]
    run = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, cwd=tmp_path)
    first = out / BUILDINGS_DIR / "B_0000" / "building.usda"
    deadline = time.monotonic() + 240
    while not first.is_file() and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert first.is_file(), run.stderr.read().decode() if run.poll() is not None else "timed out"
    os.killpg(run.pid, signal.SIGKILL)  # the command and its worker, mid-run
    run.wait()

    buildings = out / BUILDINGS_DIR
    placed = [p for p in buildings.iterdir() if p.name.startswith("B_")]
    assert placed and all((p / "building.usda").is_file() and (p / "layout.json").is_file() for p in placed)
    kept = {p.name: hashes(p) for p in placed}
    # What a kill at another moment leaves: a building half-written into its temporary folder,
    # and one swapped out for republishing. Made here, since timing alone rarely leaves them.
    for leftover in (".B_0002.tmp-4242-0f0f", ".B_0001.old-4242"):
        (buildings / leftover / "geometry").mkdir(parents=True)
        (buildings / leftover / "layout.usda").write_text("#usda 1.0\n")

    again = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{len(placed)} already there" in again.stdout and "0 failed" in again.stdout
    assert sorted(p.name for p in buildings.iterdir()) == ["B_0000", "B_0001", "B_0002"]  # no leftovers
    for name, files in kept.items():
        assert hashes(buildings / name) == files  # not redone

    # The default city: every building a payload, typed and bounded while unloaded.
    stage = Usd.Stage.Open(str(out / CITY_FILE), Usd.Stage.LoadNone)
    children = stage.GetDefaultPrim().GetAllChildren()  # GetChildren() skips unloaded prims
    assert [p.GetName() for p in children] == ["B_0000", "B_0001", "B_0002"]
    assert all(
        p.GetTypeName() == "BBBuilding"
        and p.HasAuthoredPayloads()
        and not p.IsLoaded()
        and not p.GetAllChildren()
        and Usd.ModelAPI(p).GetKind() == "assembly"
        for p in children
    )
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0 and UsdGeom.GetStageUpAxis(stage) == "Z"
    origins = [UsdGeom.Xformable(p).ComputeLocalToWorldTransform(0).ExtractTranslation() for p in children]
    assert len({(round(o[0]), round(o[1])) for o in origins}) == 3  # one plot each
    for purposes in (["default", "render"], ["default", "proxy"]):  # a final-render and a viewport bound
        bounds = UsdGeom.BBoxCache(0, purposes, useExtentsHint=True).ComputeWorldBound(children[1])
        assert not bounds.ComputeAlignedRange().IsEmpty() and bounds.ComputeAlignedRange().GetSize()[2] > 2
    placed_at = UsdGeom.Xformable(children[1]).ComputeLocalToWorldTransform(0)
    stage.Load("/City/B_0001")
    loaded = stage.GetPrimAtPath("/City/B_0001")
    assert loaded.GetTypeName() == "BBBuilding" and loaded.GetChild("Looks")
    assert [p.GetName() for p in stage.GetPrimAtPath("/City").GetChildren()] == ["B_0001"]  # only it loaded
    assert UsdGeom.Xformable(loaded).ComputeLocalToWorldTransform(0) == placed_at

    assert cli_main(["preview", str(out), "--size", "96"]) == 0  # a city folder previews
    with Image.open(out / "preview.png") as picture:
        assert picture.size == (96, 96) and len(picture.getcolors(maxcolors=96 * 96)) > 2

    # The same buildings referenced: the whole city composes on open.
    del stage, children, loaded  # let go of the city.usda layer
    write_city_stage(out, ["B_0000", "B_0001", "B_0002"], arc="reference")
    eager = Usd.Stage.Open(str(out / CITY_FILE), Usd.Stage.LoadNone)
    referenced = eager.GetDefaultPrim().GetChildren()
    assert [p.GetName() for p in referenced] == ["B_0000", "B_0001", "B_0002"]
    assert all(
        p.GetTypeName() == "BBBuilding" and p.GetChild("Looks") and not p.HasAuthoredPayloads() for p in referenced
    )
    assert UsdGeom.Xformable(referenced[1]).ComputeLocalToWorldTransform(0) == placed_at


def test_a_ten_thousand_building_city_is_written_and_opens_unloaded(small_house_lean, tmp_path):
    """The default city at district scale, scaled by symlinking one building 10,000 times
    (unloaded, no building layer is read, so the copies need no files of their own)."""
    buildings = tmp_path / BUILDINGS_DIR
    buildings.mkdir()
    names = [f"B_{i:05d}" for i in range(10_000)]
    for name in names:
        os.symlink(small_house_lean, buildings / name)
    root = write_city_stage(tmp_path, names)

    stage = Usd.Stage.Open(str(root), Usd.Stage.LoadNone)
    city = stage.GetDefaultPrim()
    children = city.GetAllChildren()
    assert len(children) == 10_000 and not any(p.IsLoaded() for p in children)
    last = children[-1]
    assert last.GetTypeName() == "BBBuilding" and last.HasAuthoredPayloads() and not last.GetChildren()
    assert stage.GetRootLayer().pseudoRoot.GetInfo("fallbackPrimTypes")["BBBuilding"] == ["Xform"]
    cache = UsdGeom.BBoxCache(0, ["default", "proxy"], useExtentsHint=True)
    first, final = (cache.ComputeWorldBound(p).ComputeAlignedRange() for p in (children[0], last))
    assert not final.IsEmpty() and (final.GetMin() - first.GetMin()).GetLength() > 100  # far down the grid
    stage.Load(last.GetPath())
    assert stage.GetPrimAtPath(last.GetPath()).GetChild("Looks")  # the building composes


def test_a_building_that_fails_is_named_with_its_one_line_reason_and_the_run_exits_1(tmp_path, capsys):
    prompts = tmp_path / "prompts.txt"
    prompts.write_text("a small stucco cottage with a clay tile roof\nan open pavilion without a porch\n")
    out = tmp_path / "city"
    code = cli_main(quick_city(2, out, prompts))
    printed = capsys.readouterr().out.strip().splitlines()
    assert code == 1
    assert "1 built now" in printed[0] and "1 failed" in printed[0]
    assert printed[1:] == ["failed B_0001: has_porch: a pavilion is a roof on a colonnade, so it always has a porch"]
    assert sorted(p.name for p in (out / BUILDINGS_DIR).iterdir()) == ["B_0000"]
    city = Usd.Stage.Open(str(out / CITY_FILE), Usd.Stage.LoadNone)
    assert [p.GetName() for p in city.GetDefaultPrim().GetAllChildren()] == ["B_0000"]


def footprint(layout: dict) -> tuple[np.ndarray, np.ndarray]:
    components = layout["components"]
    lo = np.min([np.subtract(c["center_m"], np.divide(c["size_m"], 2)) for c in components], axis=0)
    hi = np.max([np.add(c["center_m"], np.divide(c["size_m"], 2)) for c in components], axis=0)
    return lo, hi


def test_plots_are_the_widest_footprint_plus_a_12_m_street(small_house_lean, tmp_path):
    (tmp_path / BUILDINGS_DIR).mkdir()
    names = [f"B_{i:04d}" for i in range(4)]
    for name in names:
        os.symlink(small_house_lean, tmp_path / BUILDINGS_DIR / name)
    layout = json.loads((small_house_lean / "layout.json").read_text())
    lo, hi = footprint(layout)
    # The third building is 10 m wider than the others: every plot takes its width.
    wide = tmp_path / BUILDINGS_DIR / names[2]
    wide.unlink()
    wide.mkdir()
    for entry in small_house_lean.iterdir():
        if entry.name != "layout.json":
            os.symlink(entry, wide / entry.name)
    layout["components"][0]["size_m"][0] += 10.0
    (wide / "layout.json").write_text(json.dumps(layout))
    wide_lo, wide_hi = footprint(layout)
    plot = max(wide_hi[:2] - wide_lo[:2]) + 12.0
    assert plot > max(hi[:2] - lo[:2]) + 12.0
    stage = Usd.Stage.Open(str(write_city_stage(tmp_path, names)), Usd.Stage.LoadNone)
    at = [
        UsdGeom.Xformable(p).ComputeLocalToWorldTransform(0).ExtractTranslation()
        for p in stage.GetDefaultPrim().GetAllChildren()
    ]
    # Four buildings on a 2 x 2 grid, each centred on its plot.
    assert at[1][0] - at[0][0] == pytest.approx(plot) and at[2][1] - at[0][1] == pytest.approx(plot)
    assert at[3][0] - at[2][0] == pytest.approx(plot) and at[1][1] == pytest.approx(at[0][1])
    assert at[0][0] == pytest.approx(-(lo[0] + hi[0]) / 2) and at[0][1] == pytest.approx(-(lo[1] + hi[1]) / 2)
