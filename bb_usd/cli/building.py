"""The building commands (generate, build, edit, plan, rebuild, validate, preview, export, city,
schema); each parser sits beside its handler."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from bb_usd.cli.flags import (
    add_build_flags,
    add_planner_flags,
    add_sampler_flags,
    build_options,
    positive_int,
    regeneration_options,
)
from bb_usd.errors import InputError
from bb_usd.model import defaults


def add_commands(sub: argparse._SubParsersAction) -> None:
    for add in (
        _add_generate,
        _add_build,
        _add_edit,
        _add_plan,
        _add_rebuild,
        _add_validate,
        _add_preview,
        _add_export,
        _add_city,
        _add_schema,
    ):
        add(sub)


def _add_generate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("generate", help="prompt -> layered USD building")
    p.add_argument("prompt")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--layout-source",
        default="model",
        choices=("model", "procedural"),
        help="the shipped diffusion model (default) or the procedural grammar",
    )
    p.add_argument("--checkpoint", type=Path, help="a layout model other than the shipped one")
    add_sampler_flags(p)
    p.add_argument(
        "--candidates",
        type=int,
        default=defaults.CANDIDATES,
        help=f"layouts sampled in one batch; the verifier keeps the best (default {defaults.CANDIDATES})",
    )
    p.add_argument(
        "--passes",
        type=int,
        default=defaults.PASSES,
        help="2: hold the winner's settled walls, floors and roofs and resample the rest, best of K "
        f"again; 1: one pass (default {defaults.PASSES})",
    )
    add_build_flags(p)
    p.set_defaults(run=_cmd_generate)


def _cmd_generate(args: argparse.Namespace) -> int:
    from bb_usd.api import generate

    root = generate(
        args.prompt, args.out, seed=args.seed, layout_source=args.layout_source, options=build_options(args)
    )
    _print_attachment_report(root)
    print(root)
    return 0


def _add_build(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build", help="box layout or RuleLayout JSON -> layered USD building")
    p.add_argument("layout", type=Path)
    p.add_argument(
        "--complete",
        action="store_true",
        help="hold the layout's boxes fixed and let the model fill in the rest (its prompt conditions it)",
    )
    p.add_argument("--checkpoint", type=Path, help="--complete: a layout model other than the shipped one")
    add_sampler_flags(p)
    p.add_argument(
        "--candidates",
        type=int,
        default=defaults.CANDIDATES,
        help=f"--complete: completions sampled; the verifier keeps the best (default {defaults.CANDIDATES})",
    )
    add_build_flags(p)
    p.set_defaults(run=_cmd_build)


def _cmd_build(args: argparse.Namespace) -> int:
    from bb_usd.api import build

    root = build(args.layout, args.out, options=build_options(args), complete=args.complete)
    if args.complete:
        _print_attachment_report(root)
    print(root)
    return 0


def _add_edit(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("edit", help="edit a building non-destructively: operations land in edits.usda")
    p.add_argument("dir", type=Path, help="a bb-usd output folder")
    p.add_argument(
        "--regenerate",
        metavar="CATEGORY[,CATEGORY...]",
        help="resample these categories (door, window, balcony, awning, pipe) with the rest held fixed",
    )
    p.add_argument("--seed", type=int, default=0, help="--regenerate: the sampling seed")
    p.add_argument(
        "--candidates",
        type=int,
        default=defaults.CANDIDATES,
        help=f"--regenerate: completions sampled; the verifier keeps the best (default {defaults.CANDIDATES})",
    )
    add_sampler_flags(p)
    p.add_argument("instruction", nargs="?", help='in words, e.g. "switch the walls to red brick"')
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="ID.KEY=VALUE",
        help="a variant (style, material) or size: Wall_0003.material=stone, Window_0012.size=1.2,0,1.6",
    )
    p.add_argument("--add", metavar="CATEGORY", help="add a component (with --on, --uv, --size)")
    p.add_argument("--on", metavar="ID", help="--add: the wall it goes on")
    p.add_argument("--uv", metavar="U,V", help="--add: its centre on the wall face, as fractions")
    p.add_argument("--size", metavar="W,H", help="--add: width along the face and height, metres")
    p.add_argument("--remove", action="append", default=[], metavar="ID", help="remove (deactivate) a component")
    p.add_argument("--move", action="append", default=[], metavar="ID=DX,DY,DZ", help="move by an offset in metres")
    p.add_argument("--undo", action="store_true", help="undo the last edit set")
    p.add_argument("--no-bake", action="store_true", help="rebuild only the selected style variants")
    add_planner_flags(p)
    p.set_defaults(run=_cmd_edit)


def _cmd_edit(args: argparse.Namespace) -> int:
    from bb_usd import api

    ops = _edit_ops(args)
    if args.undo:
        if ops or args.instruction or args.regenerate:
            raise InputError("--undo: takes no other edit")
        result = api.undo(args.dir, bake_all=not args.no_bake)
    else:
        if args.regenerate:
            ops += api.regeneration_ops(args.dir, args.regenerate, seed=args.seed, options=regeneration_options(args))
        if args.instruction is not None:
            reading = api.read_instruction(
                args.dir,
                args.instruction,
                planner=args.planner,
                llm_base_url=args.llm_base_url,
                llm_model=args.llm_model,
            )
            for line in reading.unmapped:
                print(f"bb-usd: could not map {line}", file=sys.stderr)
            if reading.regenerate:
                ops += api.regeneration_ops(
                    args.dir, ",".join(reading.regenerate), seed=args.seed, options=regeneration_options(args)
                )
            ops += reading.ops
        if not ops:
            raise InputError("edit: give an INSTRUCTION, --set, --add, --remove, --move or --undo")
        result = api.edit(args.dir, *ops, instruction=args.instruction or "", bake_all=not args.no_bake)
    for line in result.applied:
        print(line)
    print(f"rebuilt: {', '.join(result.rebuilt) or 'nothing'}")
    return 0


def _add_plan(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="re-plan styles: rewrites styles.usda only")
    p.add_argument("dir", type=Path, help="a bb-usd output folder")
    add_planner_flags(p)
    p.set_defaults(run=_cmd_plan)


def _cmd_plan(args: argparse.Namespace) -> int:
    from bb_usd.api import BuildOptions, replan

    print(
        replan(args.dir, BuildOptions(planner=args.planner, llm_base_url=args.llm_base_url, llm_model=args.llm_model))
    )
    return 0


def _add_rebuild(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("rebuild", help="rebuild the payloads the composed stage no longer matches")
    p.add_argument("dir", type=Path, help="a bb-usd output folder")
    p.add_argument("--no-bake", action="store_true", help="rebuild only the selected style variants")
    p.set_defaults(run=_cmd_rebuild)


def _cmd_rebuild(args: argparse.Namespace) -> int:
    from bb_usd.api import rebuild

    rebuilt = rebuild(args.dir, bake_all=not args.no_bake)
    print(f"rebuilt: {', '.join(rebuilt) or 'nothing'}")
    return 0


def _add_validate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("validate", help="run Pixar's and bb-usd's validators on a building folder")
    p.add_argument("dir", type=Path)
    p.add_argument(
        "--max-combinations",
        type=positive_int,
        default=32,
        help="cap on the variant combinations checked (default 32)",
    )
    p.set_defaults(run=_cmd_validate)


def _cmd_validate(args: argparse.Namespace) -> int:
    from bb_usd.api import validate

    report = validate(args.dir, max_combinations=args.max_combinations)
    for issue in report.issues:
        print(issue.line())
    print(report.summary())
    return 0 if report.error_count == 0 else 1


def _add_preview(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("preview", help="render preview.png from a building (or city) folder's composed stage")
    p.add_argument("dir", type=Path)
    p.add_argument("--out", type=Path)
    p.add_argument("--size", type=positive_int, default=768)
    p.set_defaults(run=_cmd_preview)


def _cmd_preview(args: argparse.Namespace) -> int:
    from bb_usd.api import preview

    print(preview(args.dir, args.out, size=args.size))
    return 0


def _add_export(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="export a building folder's composed stage as glTF (.glb), OBJ or USDZ")
    p.add_argument("dir", type=Path)
    p.add_argument(
        "--format",
        required=True,
        metavar="FORMAT",
        help="gltf (binary .glb, Y-up), obj (with its .mtl, Y-up) or usdz (Z-up, as the stage)",
    )
    p.add_argument("--out", type=Path, help="the file to write (default: DIR/export/building.glb, .obj or .usdz)")
    p.set_defaults(run=_cmd_export)


def _cmd_export(args: argparse.Namespace) -> int:
    from bb_usd.api import export

    print(export(args.dir, args.format, args.out))
    return 0


def _add_city(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("city", help="many buildings on a street grid in one city.usda (resumable)")
    p.add_argument("n", type=positive_int, metavar="N", help="number of buildings")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--prompts", type=Path, help="a text file, one prompt per line, used in turn")
    p.add_argument("--mix", choices=("default",), help="the built-in mix of ten building types (the default)")
    p.add_argument("--seed", type=int, default=0, help="building i gets seed S + i")
    p.add_argument(
        "--workers",
        type=positive_int,
        help="worker processes, or Ray actors (default: one per CPU, of the cluster with ray)",
    )
    p.add_argument("--layout-source", default="model", choices=("model", "procedural"))
    p.add_argument("--no-bake", action="store_true", help="bake only the selected style variants")
    p.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help="local: a process pool here (default); ray: Ray actors on the cluster at --ray-address, "
        "else on a throwaway one started on 127.0.0.1 whose files go in a new folder under "
        "$RAY_TMPDIR (else $TMPDIR, else /tmp), removed after (pip install 'bb-usd[ray]')",
    )
    p.add_argument(
        "--arcs",
        choices=("reference", "payload"),
        default="payload",
        help="how city.usda brings in each building: payload (default: opens in milliseconds with "
        "payloads unloaded, each building typed and bounded; load buildings as needed), or "
        "reference (the whole city composes on open)",
    )
    p.add_argument(
        "--ray-address",
        metavar="ADDR",
        help="host:port of a running Ray cluster (default: $RAY_ADDRESS); its workers must import "
        "this bb-usd (same machine, same Python)",
    )
    p.set_defaults(run=_cmd_city)


def _cmd_city(args: argparse.Namespace) -> int:
    from bb_usd.api import DEFAULT_MIX, generate_city, read_prompts

    if args.prompts is not None and args.mix is not None:
        raise InputError("--prompts and --mix: give one of them")
    if args.ray_address is not None and args.executor != "ray":
        raise InputError("--ray-address goes with --executor ray")
    prompts = read_prompts(args.prompts) if args.prompts is not None else DEFAULT_MIX
    ray_address = args.ray_address or os.environ.get("RAY_ADDRESS") or None
    summary = generate_city(
        args.n,
        args.out,
        prompts=prompts,
        seed=args.seed,
        workers=args.workers,
        layout_source=args.layout_source,
        bake_all=not args.no_bake,
        executor=args.executor,
        ray_address=ray_address,
        arc=args.arcs,
        progress=sys.stderr.isatty(),
    )
    for line in summary.lines():
        print(line)
    return 0 if not summary.failed else 1


def _add_schema(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("schema", help="print the JSON Schema of RuleLayout (or of the box layout)")
    p.add_argument("--kind", choices=("rule", "boxes"), default="rule")
    p.set_defaults(run=_cmd_schema)


def _cmd_schema(args: argparse.Namespace) -> int:
    from bb_usd.layout import MetricLayout, RuleLayout

    model = RuleLayout if args.kind == "rule" else MetricLayout
    print(json.dumps(model.model_json_schema(), indent=2))
    return 0


def _print_attachment_report(root: Path) -> None:
    """One line per box the attachment step left out or added, from the layout.json just written."""
    from bb_usd.layout import RuleLayout

    layout = RuleLayout.model_validate_json((root.parent / "layout.json").read_text(encoding="utf-8"))
    for dropped in layout.dropped:
        print(f"dropped {dropped.id}: {dropped.reason}", file=sys.stderr)
    for added in layout.added:
        print(f"added {added.id}: {added.reason}", file=sys.stderr)


def _edit_ops(args: argparse.Namespace) -> list:
    from bb_usd.edit_ops import EditOp, Remove, parse_add, parse_move, parse_set

    ops: list[EditOp] = [parse_set(text) for text in args.set]
    if args.add is not None:
        ops.append(parse_add(args.add, args.on, args.uv, args.size))
    elif args.on or args.uv or args.size:
        raise InputError("--on, --uv and --size go with --add")
    ops += [Remove(target=target) for target in args.remove]
    ops += [parse_move(text) for text in args.move]
    return ops
