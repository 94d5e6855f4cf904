"""`bb-usd bench`: the benchmarks of bench.py; each parser sits beside its handler."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from bb_usd.cli.flags import (
    arc_list,
    positive_int,
)
from bb_usd.errors import InputError


def add_commands(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("bench", help="benchmarks").add_subparsers(dest="target", required=True, metavar="TARGET")
    for add in (
        _add_render,
        _add_generate,
        _add_pcg,
        _add_rebuild,
        _add_city_open,
        _add_city_purposes,
        _add_ray_tasks,
        _add_sample,
    ):
        add(group)


def _add_render(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("render", help="layout renderer throughput (layouts/s, median of repeats)")
    p.add_argument("--n", type=positive_int, default=200)
    p.add_argument("--repeats", type=positive_int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_bench_render)


def _cmd_bench_render(args: argparse.Namespace) -> int:
    from bb_usd.bench.render import bench_render

    print(json.dumps(bench_render(n=args.n, repeats=args.repeats, seed=args.seed), indent=2))
    return 0


def _add_generate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("generate", help="end-to-end generate time (median of repeats, after one warm-up)")
    p.add_argument("--prompt", help="prompt to generate (default: the README's townhouse)")
    p.add_argument("--layout-source", default="model", choices=("model", "procedural"))
    p.add_argument("--repeats", type=positive_int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_bench_generate)


def _cmd_bench_generate(args: argparse.Namespace) -> int:
    from bb_usd.bench.model import bench_generate

    print(
        json.dumps(
            bench_generate(args.prompt, runs=args.repeats, seed=args.seed, layout_source=args.layout_source), indent=2
        )
    )
    return 0


def _add_pcg(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("pcg", help="PCG of one building with every variant baked (median of repeats)")
    p.add_argument("--components", type=positive_int, default=40, help="pick a procedural layout this size")
    p.add_argument("--prompt", help="prompt of the procedural layout (default: the README's townhouse)")
    p.add_argument("--repeats", type=positive_int, default=5)
    p.set_defaults(run=_cmd_bench_pcg)


def _cmd_bench_pcg(args: argparse.Namespace) -> int:
    from bb_usd.bench.geometry import bench_pcg

    print(json.dumps(bench_pcg(components=args.components, runs=args.repeats, prompt=args.prompt), indent=2))
    return 0


def _add_rebuild(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("rebuild", help="rebuild after a one-window edit, against a full PCG (median of repeats)")
    p.add_argument("--prompt", help="prompt of the procedural building (default: the README's townhouse)")
    p.add_argument("--repeats", type=positive_int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_bench_rebuild)


def _cmd_bench_rebuild(args: argparse.Namespace) -> int:
    from bb_usd.bench.geometry import bench_rebuild

    print(json.dumps(bench_rebuild(runs=args.repeats, prompt=args.prompt, seed=args.seed), indent=2))
    return 0


def _add_city_open(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("city-open", help="open time and peak RSS of a big city.usda, unloaded and one street loaded")
    p.add_argument("--from", dest="source", type=Path, required=True, help="a folder `bb-usd city` wrote")
    p.add_argument("--buildings", type=positive_int, default=1000)
    p.add_argument("--repeats", type=positive_int, default=3)
    p.add_argument(
        "--arcs",
        type=arc_list,
        default=("reference", "payload"),
        help="comma-separated: which city.usda arcs to time (default: reference,payload)",
    )
    p.set_defaults(run=_cmd_bench_city_open)


def _cmd_bench_city_open(args: argparse.Namespace) -> int:
    from bb_usd.bench.city import bench_city_open

    _require_city(args.source)
    print(
        json.dumps(bench_city_open(args.source, buildings=args.buildings, runs=args.repeats, arcs=args.arcs), indent=2)
    )
    return 0


def _add_city_purposes(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "city-purposes", help="triangles and open-and-draw time of a big city by proxy purpose against render"
    )
    p.add_argument("--from", dest="source", type=Path, required=True, help="a folder `bb-usd city` wrote")
    p.add_argument("--buildings", type=positive_int, default=1000)
    p.add_argument("--repeats", type=positive_int, default=3)
    p.set_defaults(run=_cmd_bench_city_purposes)


def _cmd_bench_city_purposes(args: argparse.Namespace) -> int:
    from bb_usd.bench.city import bench_city_purposes

    _require_city(args.source)
    print(json.dumps(bench_city_purposes(args.source, buildings=args.buildings, runs=args.repeats), indent=2))
    return 0


def _require_city(source: Path) -> None:
    if not (Path(source) / "city.usda").is_file():
        raise InputError(f"--from: {source} holds no city.usda (write one with `bb-usd city`)")


def _add_ray_tasks(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("ray-tasks", help="Ray's own cost per building call on a local cluster (start, round trip)")
    p.add_argument("--calls", type=positive_int, default=200)
    p.add_argument("--repeats", type=positive_int, default=3)
    p.set_defaults(run=_cmd_bench_ray_tasks)


def _cmd_bench_ray_tasks(args: argparse.Namespace) -> int:
    from bb_usd.bench.city import bench_ray_tasks

    print(json.dumps(bench_ray_tasks(calls=args.calls, runs=args.repeats), indent=2))
    return 0


def _add_sample(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sample", help="sampling throughput per model family and sampler, in one run")
    # The defaults finish in about 5 min on 2 cores (each DDPM-1000 run is 72 s at batch 4);
    # batch 16 with 3 repeats took about 25 min.
    p.add_argument("--batch", type=positive_int, default=4)
    p.add_argument("--steps", type=positive_int, default=50)
    p.add_argument("--repeats", type=positive_int, default=2)
    p.add_argument("--no-ddpm", action="store_true", help="skip DDPM-1000 (slow)")
    p.set_defaults(run=_cmd_bench_sample)


def _cmd_bench_sample(args: argparse.Namespace) -> int:
    from bb_usd.bench.model import bench_sample

    print(
        json.dumps(
            bench_sample(batch=args.batch, steps=args.steps, repeats=args.repeats, ddpm=not args.no_ddpm), indent=2
        )
    )
    return 0
