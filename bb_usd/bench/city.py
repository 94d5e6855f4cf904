"""The city benchmarks: opening a generated city.usda of N buildings (payloads against
references, each in a fresh process for honest memory), and Ray's per-task overhead on a local
cluster."""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from bb_usd.bench import DEFAULT_PROMPT
from bb_usd.errors import InputError

_OPEN_PROBE = """
import json, sys, time
from pxr import Sdf, Usd
import bb_usd
start = time.perf_counter()
stage = Usd.Stage.Open(sys.argv[1], Usd.Stage.LoadNone)
opened = time.perf_counter() - start
street = [Sdf.Path(p) for p in json.loads(sys.argv[2])]
start = time.perf_counter()
if street:
    stage.LoadAndUnload(set(street), set())
    meshes = sum(1 for p in stage.Traverse() if p.GetTypeName() == "Mesh")
else:
    meshes = 0
loaded = time.perf_counter() - start
# VmHWM, not getrusage's ru_maxrss: Linux carries ru_maxrss across exec, so a child started by
# a big parent reports the parent's peak.
hwm_kb = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(json.dumps({"open_s": opened, "load_s": loaded, "meshes": meshes, "max_rss_mb": hwm_kb / 1024}))
"""


_DRAW_PROBE = """
import json, sys, time
import numpy as np
from pxr import Usd, UsdGeom
import bb_usd
purpose = sys.argv[2]
start = time.perf_counter()
stage = Usd.Stage.Open(sys.argv[1], Usd.Stage.LoadNone)
buildings = {p.GetPath() for p in stage.GetDefaultPrim().GetAllChildren()}
# A proxy viewport needs each building's layout.usda only: the Geom payloads stay unloaded.
policy = Usd.LoadWithoutDescendants if purpose == "proxy" else Usd.LoadWithDescendants
stage.LoadAndUnload(buildings, set(), policy)
opened = time.perf_counter() - start
start = time.perf_counter()
xforms, meshes, triangles, points = UsdGeom.XformCache(), 0, 0, 0
prims = iter(Usd.PrimRange(stage.GetPseudoRoot()))
for prim in prims:
    authored = UsdGeom.Imageable(prim).GetPurposeAttr().Get() if prim.IsA(UsdGeom.Imageable) else None
    if authored not in (None, UsdGeom.Tokens.default_, purpose):
        prims.PruneChildren()  # a subtree of another purpose: not drawn, as Hydra skips it
        continue
    if not prim.IsA(UsdGeom.Mesh):
        continue
    mesh = UsdGeom.Mesh(prim)
    local = np.array(mesh.GetPointsAttr().Get() or [], dtype=np.float64).reshape(-1, 3)
    world = np.array(xforms.GetLocalToWorldTransform(prim))
    drawn = local @ world[:3, :3] + world[3, :3]  # what a viewport uploads: world-space points
    counts = np.array(mesh.GetFaceVertexCountsAttr().Get() or [], dtype=np.int64)
    meshes, triangles, points = meshes + 1, triangles + int(np.sum(counts - 2)), points + len(drawn)
drawn_s = time.perf_counter() - start
hwm_kb = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(json.dumps({"open_load_s": opened, "draw_s": drawn_s, "meshes": meshes, "triangles": triangles,
                  "points": points, "max_rss_mb": hwm_kb / 1024}))
"""


def _probe(script: str, *args: str) -> dict:
    import json
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", script, *args],
        capture_output=True,
        text=True,
        check=True,
        cwd=tempfile.gettempdir(),
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _assemble_city(source: Path, buildings: int, city: Path) -> tuple[list[str], int]:
    """`buildings` distinct building folders under `city`, copied round-robin from the city
    `bb-usd city` wrote at `source`, so every building's layers are distinct files as in a real
    city. Only the first row's geometry is copied; the others' geometry folders are symlinks
    (distinct layer paths all the same). Returns the names and the grid's row length."""
    import math
    import os
    import shutil

    from bb_usd.city_stage import BUILDINGS_DIR

    names = sorted(p.name for p in (source / BUILDINGS_DIR).iterdir() if p.name.startswith("B_"))
    if not names:
        raise ValueError(f"{source}: no buildings in {BUILDINGS_DIR}/")
    columns = max(1, math.ceil(math.sqrt(buildings)))
    made = []
    for i in range(buildings):
        original = source / BUILDINGS_DIR / names[i % len(names)]
        copy = city / BUILDINGS_DIR / f"B_{i:04d}"
        copy.mkdir(parents=True)
        for item in original.iterdir():
            if item.is_file():
                shutil.copy2(item, copy / item.name)
        if i < columns:
            shutil.copytree(original / "geometry", copy / "geometry")
        else:
            os.symlink(original / "geometry", copy / "geometry")
        made.append(copy.name)
    return made, columns


def bench_city_open(
    source: Path, buildings: int = 1000, runs: int = 3, arcs: tuple[str, ...] = ("reference", "payload")
) -> dict:
    """Open time and peak RSS of a `buildings`-building city.usda in a fresh process, with
    payloads unloaded, and with one street (the first row of the grid) loaded; for the city
    written with each of `arcs` to its buildings (payloads are the default), in one run.

    The city is assembled from the building folders of a city `bb-usd city` wrote at `source`
    (`_assemble_city`); the symlinked geometry folders are never opened while unloaded."""
    import json

    from bb_usd.city_stage import ARCS, CITY_PRIM, write_city_stage

    for arc in arcs:
        if arc not in ARCS:
            raise InputError(f"--arcs: {arc!r} is not one of {', '.join(ARCS)}")
    unloaded: dict[str, list] = {arc: [] for arc in arcs}
    street: dict[str, list] = {arc: [] for arc in arcs}
    with tempfile.TemporaryDirectory() as tmp:
        city = Path(tmp) / "city"
        made, columns = _assemble_city(Path(source), buildings, city)
        row = [f"/{CITY_PRIM}/{name}" for name in made[:columns]]
        for _ in range(runs):
            for arc in arcs:  # interleaved, so both see the same machine
                root = write_city_stage(city, made, arc)
                unloaded[arc].append(_probe(_OPEN_PROBE, str(root), "[]"))
                street[arc].append(_probe(_OPEN_PROBE, str(root), json.dumps(row)))
    median = lambda rows, key: round(statistics.median(r[key] for r in rows), 3)  # noqa: E731
    report: dict[str, Any] = {"source": str(source), "buildings": buildings, "runs": runs, "street_buildings": columns}
    for arc in arcs:
        report[arc] = {
            "unloaded_open_median_s": median(unloaded[arc], "open_s"),
            "unloaded_max_rss_mb": median(unloaded[arc], "max_rss_mb"),
            "street_open_median_s": median(street[arc], "open_s"),
            "street_load_median_s": median(street[arc], "load_s"),
            "street_meshes": street[arc][0]["meshes"],
            "street_max_rss_mb": median(street[arc], "max_rss_mb"),
        }
    if set(ARCS) <= set(arcs):
        report["payload_over_reference_open"] = round(
            report["payload"]["unloaded_open_median_s"] / report["reference"]["unloaded_open_median_s"], 4
        )
    return report


def bench_city_purposes(source: Path, buildings: int = 1000, runs: int = 3) -> dict:
    """What a viewport pays to draw a `buildings`-building city (payload arcs, the default) by
    proxy purpose against render purpose, each in a fresh process, interleaved, medians of
    `runs`: open and load (for proxies only the buildings' layout layers, the Geom payloads left
    unloaded; for render everything), then gather every drawn mesh's world-space points, with
    the triangle and mesh counts. The city is assembled as `bench_city_open`'s is."""
    from bb_usd.city_stage import write_city_stage

    purposes = ("proxy", "render")
    rows: dict[str, list] = {purpose: [] for purpose in purposes}
    with tempfile.TemporaryDirectory() as tmp:
        city = Path(tmp) / "city"
        made, _ = _assemble_city(Path(source), buildings, city)
        root = write_city_stage(city, made)
        for _ in range(runs):
            for purpose in purposes:
                rows[purpose].append(_probe(_DRAW_PROBE, str(root), purpose))
    median = lambda purpose, key: round(statistics.median(r[key] for r in rows[purpose]), 3)  # noqa: E731
    report: dict[str, Any] = {"source": str(source), "buildings": buildings, "runs": runs}
    for purpose in purposes:
        report[purpose] = {
            "open_load_median_s": median(purpose, "open_load_s"),
            "draw_median_s": median(purpose, "draw_s"),
            "meshes": rows[purpose][0]["meshes"],
            "triangles": rows[purpose][0]["triangles"],
            "max_rss_mb": median(purpose, "max_rss_mb"),
        }
    total = {p: report[p]["open_load_median_s"] + report[p]["draw_median_s"] for p in purposes}
    report["render_over_proxy_triangles"] = round(report["render"]["triangles"] / report["proxy"]["triangles"], 2)
    report["render_over_proxy_open_and_draw"] = round(total["render"] / total["proxy"], 2)
    return report


class _Echo:
    """A Ray actor that returns what a building call returns, doing no work: its round trip is
    Ray's own per-task cost."""

    def build(self, job, settings) -> tuple[str, float, None]:
        return job.name, 0.0, None


def bench_ray_tasks(calls: int = 200, runs: int = 3) -> dict:
    """Ray's overhead per building call, on a throwaway local cluster like `city --executor ray`
    starts: the cluster's start, an actor's start, and the round trip of a call that carries a
    building job and its settings and returns a result, timed one at a time (latency) and all
    submitted at once (throughput), medians of `runs`."""
    from bb_usd.city import BuildingJob, BuildSettings, ray_session, require_ray

    require_ray()
    job = BuildingJob(index=0, prompt=DEFAULT_PROMPT, seed=0)
    settings = BuildSettings(Path(tempfile.gettempdir()).absolute(), "model", True)
    start = time.perf_counter()
    with ray_session(None) as ray:
        cluster_s = time.perf_counter() - start
        start = time.perf_counter()
        actor = ray.remote(num_cpus=1)(_Echo).remote()
        ray.get(actor.build.remote(job, settings))
        actor_s = time.perf_counter() - start
        latency, pipelined = [], []
        for _ in range(runs):
            start = time.perf_counter()
            for _ in range(calls):
                ray.get(actor.build.remote(job, settings))
            latency.append((time.perf_counter() - start) / calls)
            start = time.perf_counter()
            ray.get([actor.build.remote(job, settings) for _ in range(calls)])
            pipelined.append((time.perf_counter() - start) / calls)
    return {
        "calls": calls,
        "runs": runs,
        "cluster_start_s": round(cluster_s, 2),
        "actor_start_s": round(actor_s, 3),
        "round_trip_median_ms": round(1000 * statistics.median(latency), 3),
        "pipelined_per_call_median_ms": round(1000 * statistics.median(pipelined), 3),
    }
