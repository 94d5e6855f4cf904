"""Benchmarks behind `bb-usd bench ...`: medians of repeated runs, never asserted in tests."""

from __future__ import annotations

import statistics
import tempfile
import time
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, Box, BoxLayout
from bb_usd.options import BuildOptions
from bb_usd.pipeline import generate

DEFAULT_PROMPT = "a three-storey red brick townhouse with a gable roof and two balconies"


def bench_generate(prompt: str | None = None, runs: int = 5, seed: int = 0, layout_source: str = "model") -> dict:
    """Wall time of `generate` (in-process, library already loaded after the first run). For the
    model source, the default (energy guidance, best of `defaults.CANDIDATES`, `defaults.PASSES`
    passes), the same with one pass, and the plain single unguided sample are timed in the same
    run, interleaved, and compared as ratios."""
    from bb_usd.model import defaults

    prompt = prompt or DEFAULT_PROMPT
    variants = {"default": BuildOptions()}
    if layout_source == "model":
        variants["one pass"] = BuildOptions(passes=1)
        variants["single unguided sample"] = BuildOptions(candidates=1, energy_guidance=False, passes=1)
    seconds: dict[str, list[float]] = {name: [] for name in variants}
    boxes = 0
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(runs + 1):
            for name, options in variants.items():
                out = Path(tmp) / f"run{run}-{len(seconds[name])}-{name.split()[0]}"
                start = time.perf_counter()
                root = generate(prompt, out, seed=seed, layout_source=layout_source, options=options)
                elapsed = time.perf_counter() - start
                if run:  # run 0 warms caches (asset library, pxr plugins)
                    seconds[name].append(elapsed)
                if name == "default":
                    boxes = len(list((root.parent / "geometry").iterdir()))
    result = {
        "prompt": prompt,
        "seed": seed,
        "layout_source": layout_source,
        "runs": runs,
        "boxes": boxes,
        "candidates": defaults.CANDIDATES if layout_source == "model" else None,
        "median_s": round(statistics.median(seconds["default"]), 3),
        "all_s": [round(s, 3) for s in seconds["default"]],
    }
    if layout_source == "model":
        for name, key in (("one pass", "one_pass"), ("single unguided sample", "single_unguided")):
            result[f"{key}_median_s"] = round(statistics.median(seconds[name]), 3)
            result[f"{key}_all_s"] = [round(s, 3) for s in seconds[name]]
            result[f"ratio_to_{key}"] = round(
                statistics.median(seconds["default"]) / statistics.median(seconds[name]), 3
            )
    return result


def bench_sample(batch: int = 4, steps: int = 50, repeats: int = 2, seed: int = 0, ddpm: bool = True) -> dict:
    """Sampling throughput of each model family at equal steps, in one run, as ratios to ours.

    Throughput does not depend on the weights, so each family is built from its shipped config
    with fresh weights: the numbers hold for trained checkpoints of the same configs. Text
    tokens are random (the text encoder's cost is the same for every family and excluded).
    """
    import torch

    from bb_usd.model.checkpoint import LoadedModel, build_network
    from bb_usd.model.diffusion import Condition, GaussianDiffusion
    from bb_usd.model.sample import SamplerSettings, run_sampler
    from bb_usd.model.train_config import diffusion_kwargs, load_config, model_kwargs

    configs = Path(str(resources.files("bb_usd.model"))) / "configs"
    cond = Condition(tokens=torch.randn(batch, 16, 384), mask=torch.ones(batch, 16, dtype=torch.bool))
    results: dict[str, dict] = {}
    for family in ("transformer", "diffuscene", "atiss"):
        config = load_config(configs / f"{family}.toml")
        network = build_network(family, model_kwargs(config)).eval()
        d_kwargs = diffusion_kwargs(config)
        model = LoadedModel(
            family=family,
            network=network,
            diffusion=GaussianDiffusion(**d_kwargs) if d_kwargs else None,
            step=0,
            meta={"n_slots": config.n_slots},
            path=configs,
            sha256="",
        )
        samplers = [SamplerSettings(sampler="ddim", steps=steps, energy_guidance=False)]
        if family == "transformer":  # the cost of energy guidance, at the same steps
            samplers.append(SamplerSettings(sampler="ddim", steps=steps, energy_guidance=True))
        if ddpm and model.diffusion is not None:
            samplers.append(SamplerSettings(sampler="ddpm", energy_guidance=False))
        for settings in samplers:
            if model.diffusion is None:
                label = f"{family} autoregressive"
            else:
                chain_steps = settings.steps if settings.sampler == "ddim" else model.diffusion.steps
                label = f"{family} {settings.sampler}-{chain_steps}"
                if settings.energy_guidance:
                    label += " + energy"
            times = []
            for repeat in range(repeats):
                start = time.perf_counter()
                run_sampler(model, cond, settings, torch.Generator().manual_seed(seed + repeat))
                times.append(time.perf_counter() - start)
            results[label] = {
                "layouts_per_s": round(batch / statistics.median(times), 3),
                "median_s": round(statistics.median(times), 3),
            }
    ours = results[f"transformer ddim-{steps}"]["layouts_per_s"]
    for entry in results.values():
        entry["ratio_to_ours_ddim"] = round(entry["layouts_per_s"] / ours, 3)
    return {
        "batch": batch,
        "ddim_steps": steps,
        "repeats": repeats,
        "torch_threads": torch.get_num_threads(),
        "results": results,
    }


@contextmanager
def _timing(module, name: str, totals: dict[str, float]):
    """Accumulate the wall time spent in `module.name` while the block runs."""
    original = getattr(module, name)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[name] = totals.get(name, 0.0) + time.perf_counter() - start

    setattr(module, name, timed)
    try:
        yield
    finally:
        setattr(module, name, original)


def pcg_layout(components: int, prompt: str = DEFAULT_PROMPT, max_seed: int = 200):
    """The first procedural layout of `prompt` (seeds 0, 1, ...) with exactly `components`
    components, else the one closest to it."""
    from bb_usd.layout_sources import procedural_layout

    best = None
    for seed in range(max_seed):
        layout = procedural_layout(prompt, seed, BuildOptions())
        if best is None or abs(len(layout.components) - components) < abs(len(best[1].components) - components):
            best = (seed, layout)
        if len(layout.components) == components:
            break
    return best


def _carve_ratio(walls: list, repeats: int) -> dict:
    """Each wall carved with one batch_boolean, against one subtraction per cutter (the baseline
    ARCHITECTURE §7 finds no faster), on the same solids in the same run."""
    from manifold3d import Manifold, OpType

    batch, sequential = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        for body, tools in walls:
            Manifold.batch_boolean([body, *tools], OpType.Subtract).num_tri()
        batch.append(time.perf_counter() - start)
        start = time.perf_counter()
        for body, tools in walls:
            for tool in tools:
                body = body - tool
            body.num_tri()
        sequential.append(time.perf_counter() - start)
    return {
        "walls": len(walls),
        "cutters": sum(len(t) for _, t in walls),
        "batch_median_s": round(statistics.median(batch), 4),
        "sequential_median_s": round(statistics.median(sequential), 4),
        "sequential_over_batch": round(statistics.median(sequential) / max(statistics.median(batch), 1e-9), 2),
    }


def _building_walls(inputs: dict, library) -> list:
    from bb_usd.pcg.parts import box, placed, stretched_parts

    return [
        (
            placed(stretched_parts(library.style("wall", "plain"), i.size)["body"], i),
            [box(lo, hi) for lo, hi in (*i.cutters, *i.ceded)],
        )
        for i in inputs.values()
        if i.category == "wall" and (i.cutters or i.ceded)
    ]


def _dense_facade(columns: int = 8, rows: int = 6) -> list:
    """One 24 m x 18 m facade with a grid of 1.2 m x 1.5 m windows: many holes in one wall."""
    from bb_usd.pcg.parts import box

    body = box((-12, -0.15, -9), (12, 0.15, 9))
    tools = [
        box((-12 + 3 * c + 0.9, -0.35, -9 + 3 * r + 0.75), (-12 + 3 * c + 2.1, 0.35, -9 + 3 * r + 2.25))
        for c in range(columns)
        for r in range(rows)
    ]
    return [(body, tools)]


def bench_pcg(components: int = 40, runs: int = 5, prompt: str | None = None) -> dict:
    """PCG of one building with every style variant baked: build time (median of `runs`, after
    a warm-up that loads the asset library), triangles, output size, and the share of the time
    spent in booleans (wall carving) and in tile unions."""
    import bb_usd.pcg.parts as parts_module
    from bb_usd.assets.library import load_library
    from bb_usd.pcg.build import all_inputs, build_geometry

    prompt = prompt or DEFAULT_PROMPT
    seed, layout = pcg_layout(components, prompt)
    library = load_library()
    seconds, carve_share, tile_share = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(runs + 1):
            out = Path(tmp) / f"run{run}"
            totals: dict[str, float] = {}
            with _timing(parts_module, "carve", totals), _timing(parts_module, "build_tiles", totals):
                start = time.perf_counter()
                build_geometry(out, layout, library, bake_all=True)
                elapsed = time.perf_counter() - start
            if run:
                seconds.append(elapsed)
                carve_share.append(totals.get("carve", 0.0) / elapsed)
                tile_share.append(totals.get("build_tiles", 0.0) / elapsed)
        files = list(out.rglob("*.usdc"))
        triangles = sum(_triangles(path) for path in files)
        size = sum(path.stat().st_size for path in files)
    return {
        "prompt": prompt,
        "seed": seed,
        "components": len(layout.components),
        "runs": runs,
        "payload_files": len(files),
        "triangles": triangles,
        "output_bytes": size,
        "median_s": round(statistics.median(seconds), 3),
        "all_s": [round(s, 3) for s in seconds],
        "boolean_share": round(statistics.median(carve_share), 3),
        "tile_union_share": round(statistics.median(tile_share), 3),
        "carving_this_building": _carve_ratio(_building_walls(all_inputs(layout), library), runs),
        "carving_dense_facade": _carve_ratio(_dense_facade(), runs),
    }


def _triangles(path: Path) -> int:
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.Open(str(path))
    return sum(
        len(UsdGeom.Mesh(p).GetFaceVertexCountsAttr().Get() or []) for p in stage.Traverse() if p.IsA(UsdGeom.Mesh)
    )


def bench_rebuild(runs: int = 5, prompt: str | None = None, seed: int = 0) -> dict:
    """`rebuild` after one window's size changes in edits.usda (as another tool would author
    it), every variant baked, against a full PCG of the same building in the same run."""
    from pxr import Gf, Sdf, Usd

    from bb_usd.assets.library import load_library
    from bb_usd.pcg.build import build_geometry
    from bb_usd.usd.edits import rebuild
    from bb_usd.usd.read_stage import open_building

    prompt = prompt or DEFAULT_PROMPT
    with tempfile.TemporaryDirectory() as tmp:
        folder = generate(
            prompt, Path(tmp) / "b", seed=seed, layout_source="procedural", options=BuildOptions(preview=False)
        ).parent
        building = open_building(folder)
        window = next(c for c in building.layout.components if c.category == "window" and c.parent)
        path = building.paths[window.id]
        edit_seconds, full_seconds, rebuilt = [], [], []
        for run in range(runs):
            layer = Sdf.Layer.FindOrOpen(str(folder / "edits.usda"))
            stage = Usd.Stage.Open(str(folder / "building.usda"), Usd.Stage.LoadNone)
            stage.SetEditTarget(layer)
            scale = 0.9 if run % 2 == 0 else 0.8
            stage.GetPrimAtPath(path).GetAttribute("bb:size").Set(
                Gf.Vec3f(window.size_m[0] * scale, window.size_m[1], window.size_m[2] * scale)
            )
            layer.Save()
            start = time.perf_counter()
            rebuilt = rebuild(folder)
            edit_seconds.append(time.perf_counter() - start)
            start = time.perf_counter()
            build_geometry(Path(tmp) / f"full{run}", open_building(folder).layout, load_library())
            full_seconds.append(time.perf_counter() - start)
    return {
        "prompt": prompt,
        "seed": seed,
        "layout_source": "procedural",
        "runs": runs,
        "rebuilt": rebuilt,
        "rebuild_median_s": round(statistics.median(edit_seconds), 3),
        "rebuild_all_s": [round(s, 3) for s in edit_seconds],
        "full_pcg_median_s": round(statistics.median(full_seconds), 3),
        "rebuild_over_full": round(statistics.median(edit_seconds) / statistics.median(full_seconds), 3),
    }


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
    from bb_usd.city import BuildingJob, BuildSettings, ray_session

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


def random_layout(rng: np.random.Generator, n_boxes: int = 40) -> BoxLayout:
    """A random building-sized layout (metres, then normalised): walls, slabs and small parts."""
    cats = rng.integers(0, len(CATEGORIES), size=n_boxes)
    centre = rng.uniform([0, 0, 0], [20, 14, 12], size=(n_boxes, 3))
    size = rng.uniform([0.1, 0.1, 0.1], [10, 8, 6], size=(n_boxes, 3))
    boxes = [
        Box(category=CATEGORIES[int(c)], center=tuple(p.tolist()), size=tuple(s.tolist()))
        for c, p, s in zip(cats, centre, size)
    ]
    return BoxLayout.from_metric(boxes)


def bench_render(n: int = 200, repeats: int = 5, seed: int = 0, size: int = 256, n_boxes: int = 40) -> dict:
    """Render n random ~40-box layouts `repeats` times per view; median layouts per second.

    Timings include everything `render_layout` does (reading the pydantic boxes, sorting,
    rasterising, making the PIL image), not the PNG encoding.
    """
    from bb_usd.render import render_layout

    if n < 1 or repeats < 1:
        raise InputError("bench: n and repeats must be at least 1")
    rng = np.random.default_rng(seed)
    layouts = [random_layout(rng, n_boxes) for _ in range(n)]
    result: dict = {"n": n, "repeats": repeats, "seed": seed, "size": size, "boxes": n_boxes}
    for view in ("top", "oblique"):
        rates = []
        for _ in range(repeats):
            start = time.perf_counter()
            for layout in layouts:
                render_layout(layout, view, size)
            rates.append(n / (time.perf_counter() - start))
        result[f"{view}_layouts_per_s"] = statistics.median(rates)
        result[f"{view}_all_layouts_per_s"] = rates
    return result
