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


def _probe(city: Path, street: list[str]) -> dict:
    import json
    import subprocess
    import sys

    out = subprocess.run(
        [sys.executable, "-c", _OPEN_PROBE, str(city), json.dumps(street)],
        capture_output=True,
        text=True,
        check=True,
        cwd=tempfile.gettempdir(),
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_city_open(
    source: Path, buildings: int = 1000, runs: int = 3, arcs: tuple[str, ...] = ("reference", "payload")
) -> dict:
    """Open time and peak RSS of a `buildings`-building city.usda in a fresh process, with
    payloads unloaded, and with one street (the first row of the grid) loaded; for the city
    written with each of `arcs` to its buildings (payloads are the default), in one run.

    The city is assembled from the building folders of a city `bb-usd city` wrote at `source`,
    copied round-robin into distinct folders (so every building's layers are distinct files,
    as in a real city). Only the first row's geometry is copied; the others' geometry folders
    are symlinks, never opened while unloaded."""
    import math
    import os
    import shutil

    from bb_usd.city_stage import ARCS, BUILDINGS_DIR, CITY_PRIM, write_city_stage

    names = sorted(p.name for p in (Path(source) / BUILDINGS_DIR).iterdir() if p.name.startswith("B_"))
    if not names:
        raise ValueError(f"{source}: no buildings in {BUILDINGS_DIR}/")
    columns = max(1, math.ceil(math.sqrt(buildings)))
    for arc in arcs:
        if arc not in ARCS:
            raise InputError(f"--arcs: {arc!r} is not one of {', '.join(ARCS)}")
    unloaded: dict[str, list] = {arc: [] for arc in arcs}
    street: dict[str, list] = {arc: [] for arc in arcs}
    with tempfile.TemporaryDirectory() as tmp:
        city = Path(tmp) / "city"
        made = []
        for i in range(buildings):
            original = Path(source) / BUILDINGS_DIR / names[i % len(names)]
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
        row = [f"/{CITY_PRIM}/{name}" for name in made[:columns]]
        for _ in range(runs):
            for arc in arcs:  # interleaved, so both see the same machine
                root = write_city_stage(city, made, arc)
                unloaded[arc].append(_probe(root, []))
                street[arc].append(_probe(root, row))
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
