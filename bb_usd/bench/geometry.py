"""The geometry benchmarks: PCG of a building's components (the carve against a dense facade's
openings) and a rebuild after one edit, against a full build in the same run."""

from __future__ import annotations

import statistics
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from bb_usd.bench import DEFAULT_PROMPT
from bb_usd.options import BuildOptions
from bb_usd.pipeline import generate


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
