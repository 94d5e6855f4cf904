"""The `bb-usd` command line. Each subcommand is a thin shell over a Python API function.

Exit codes: 0 success; 1 failure (e.g. validation errors found); 2 bad input or usage; 70 an
internal error (a bug: set BB_DEBUG=1 to see its traceback); 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from bb_usd.errors import BBError, InputError
from bb_usd.model import defaults


def _cmd_generate(args: argparse.Namespace) -> int:
    from bb_usd.pipeline import generate

    root = generate(args.prompt, args.out, seed=args.seed, layout_source=args.layout_source, options=_options(args))
    _print_attachment_report(root)
    print(root)
    return 0


def _print_attachment_report(root: Path) -> None:
    """One line per box the attachment step left out or added, from the layout.json just written."""
    from bb_usd.layout import RuleLayout

    layout = RuleLayout.model_validate_json((root.parent / "layout.json").read_text(encoding="utf-8"))
    for dropped in layout.dropped:
        print(f"dropped {dropped.id}: {dropped.reason}", file=sys.stderr)
    for added in layout.added:
        print(f"added {added.id}: {added.reason}", file=sys.stderr)


def _cmd_build(args: argparse.Namespace) -> int:
    from bb_usd.pipeline import build

    root = build(args.layout, args.out, options=_options(args), complete=args.complete)
    if args.complete:
        _print_attachment_report(root)
    print(root)
    return 0


def _options(args: argparse.Namespace):
    from bb_usd.pipeline import BuildOptions

    sampling = {
        k: getattr(args, k)
        for k in ("sampler", "steps", "guidance", "checkpoint", "candidates", "passes")
        if hasattr(args, k)
    }
    if hasattr(args, "no_energy_guidance"):
        sampling["energy_guidance"] = not args.no_energy_guidance
    return BuildOptions(
        planner=args.planner,
        llm_base_url=args.llm_base_url,
        llm_model=args.llm_model,
        bake_all=not args.no_bake,
        storeys=args.storeys,
        height_m=args.height,
        slots=args.slots,
        progress=sys.stderr.isatty(),
        **sampling,
    )


def _regeneration_options(args: argparse.Namespace):
    from bb_usd.pipeline import BuildOptions

    return BuildOptions(
        candidates=args.candidates,
        sampler=args.sampler,
        steps=args.steps,
        guidance=args.guidance,
        energy_guidance=not args.no_energy_guidance,
    )


def _edit_ops(args: argparse.Namespace) -> list:
    from bb_usd.edit_ops import Remove, parse_add, parse_move, parse_set

    ops = [parse_set(text) for text in args.set]
    if args.add is not None:
        ops.append(parse_add(args.add, args.on, args.uv, args.size))
    elif args.on or args.uv or args.size:
        raise InputError("--on, --uv and --size go with --add")
    ops += [Remove(target=target) for target in args.remove]
    ops += [parse_move(text) for text in args.move]
    return ops


def _cmd_edit(args: argparse.Namespace) -> int:
    from bb_usd.edit_ops import EditSet
    from bb_usd.usd.edits import apply_edit_set, undo_last_edit_set

    ops = _edit_ops(args)
    if args.regenerate:
        from bb_usd.pipeline import regeneration_ops

        if args.undo:
            raise InputError("--undo: takes no other edit")
        ops += regeneration_ops(args.dir, args.regenerate, seed=args.seed, options=_regeneration_options(args))
    if args.undo:
        if ops or args.instruction:
            raise InputError("--undo: takes no other edit")
        result = undo_last_edit_set(args.dir, bake_all=not args.no_bake)
    else:
        if args.instruction is not None:
            from bb_usd.planners import get_planner
            from bb_usd.usd.read_stage import open_building

            if not args.instruction.strip():
                raise InputError("INSTRUCTION: must not be empty")
            planner = get_planner(args.planner, llm_base_url=args.llm_base_url, llm_model=args.llm_model)
            reading = planner.instruct(args.instruction, open_building(args.dir).layout)
            for line in reading.unmapped:
                print(f"bb-usd: could not map {line}", file=sys.stderr)
            if reading.regenerate:
                from bb_usd.pipeline import regeneration_ops

                ops += regeneration_ops(
                    args.dir, ",".join(reading.regenerate), seed=args.seed, options=_regeneration_options(args)
                )
            if not reading.ops and not reading.regenerate:
                raise InputError(f"INSTRUCTION: nothing in {args.instruction!r} maps to an edit; nothing was written")
            ops += reading.ops
        if not ops:
            raise InputError("edit: give an INSTRUCTION, --set, --add, --remove, --move or --undo")
        result = apply_edit_set(
            args.dir, EditSet(ops=ops, instruction=args.instruction or ""), bake_all=not args.no_bake
        )
    for line in result.applied:
        print(line)
    print(f"rebuilt: {', '.join(result.rebuilt) or 'nothing'}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from bb_usd.pipeline import BuildOptions, replan

    print(
        replan(args.dir, BuildOptions(planner=args.planner, llm_base_url=args.llm_base_url, llm_model=args.llm_model))
    )
    return 0


def _cmd_rebuild(args: argparse.Namespace) -> int:
    from bb_usd.usd.edits import rebuild

    rebuilt = rebuild(args.dir, bake_all=not args.no_bake)
    print(f"rebuilt: {', '.join(rebuilt) or 'nothing'}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from bb_usd.usd.validate import validate_building

    report = validate_building(args.dir, max_combinations=args.max_combinations)
    for issue in report.issues:
        print(issue.line())
    print(report.summary())
    return 0 if report.error_count == 0 else 1


def _cmd_preview(args: argparse.Namespace) -> int:
    from bb_usd.city import CITY_FILE
    from bb_usd.usd.preview import write_preview
    from bb_usd.usd.stage import ROOT_FILE

    root = next((Path(args.dir) / name for name in (ROOT_FILE, CITY_FILE) if (Path(args.dir) / name).is_file()), None)
    if root is None:
        raise InputError(f"{args.dir}: no {ROOT_FILE} or {CITY_FILE} in this folder")
    print(write_preview(root, args.out or Path(args.dir) / "preview.png", size=args.size))
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from bb_usd.usd.export import export_building

    print(export_building(args.dir, args.format, args.out))
    return 0


def _cmd_schema(args: argparse.Namespace) -> int:
    from bb_usd.layout import MetricLayout, RuleLayout

    model = RuleLayout if args.kind == "rule" else MetricLayout
    print(json.dumps(model.model_json_schema(), indent=2))
    return 0


def _cmd_dataset_build(args: argparse.Namespace) -> int:
    from bb_usd.dataset.build import build_dataset

    stats = build_dataset(args.out, buildings=args.buildings, seed=args.seed, progress=sys.stderr.isatty())
    print(json.dumps({k: stats[k] for k in ("buildings", "boxes_per_building", "splits") if k in stats}))
    return 0


def _cmd_dataset_stats(args: argparse.Namespace) -> int:
    from bb_usd.dataset.build import dataset_stats

    print(json.dumps(dataset_stats(args.dir), indent=2, sort_keys=True))
    return 0


def _cmd_dataset_import(args: argparse.Namespace) -> int:
    from bb_usd.dataset.importer import import_layouts

    report = import_layouts(args.src, args.out, skip_unknown=args.skip_unknown)
    print(report.summary())
    return 0


def _cmd_bench_render(args: argparse.Namespace) -> int:
    from bb_usd.bench import bench_render

    print(json.dumps(bench_render(n=args.n, repeats=args.repeats, seed=args.seed), indent=2))
    return 0


def _cmd_bench_generate(args: argparse.Namespace) -> int:
    from bb_usd.bench import bench_generate

    print(
        json.dumps(
            bench_generate(args.prompt, runs=args.repeats, seed=args.seed, layout_source=args.layout_source), indent=2
        )
    )
    return 0


def _cmd_bench_pcg(args: argparse.Namespace) -> int:
    from bb_usd.bench import bench_pcg

    print(json.dumps(bench_pcg(components=args.components, runs=args.repeats, prompt=args.prompt), indent=2))
    return 0


def _cmd_bench_rebuild(args: argparse.Namespace) -> int:
    from bb_usd.bench import bench_rebuild

    print(json.dumps(bench_rebuild(runs=args.repeats, prompt=args.prompt, seed=args.seed), indent=2))
    return 0


def _cmd_bench_city_open(args: argparse.Namespace) -> int:
    from bb_usd.bench import bench_city_open

    if not (Path(args.source) / "city.usda").is_file():
        raise InputError(f"--from: {args.source} holds no city.usda (write one with `bb-usd city`)")
    print(
        json.dumps(bench_city_open(args.source, buildings=args.buildings, runs=args.repeats, arcs=args.arcs), indent=2)
    )
    return 0


def _cmd_bench_ray_tasks(args: argparse.Namespace) -> int:
    from bb_usd.bench import bench_ray_tasks
    from bb_usd.city import require_ray

    require_ray()
    print(json.dumps(bench_ray_tasks(calls=args.calls, runs=args.repeats), indent=2))
    return 0


def _cmd_city(args: argparse.Namespace) -> int:
    from bb_usd.city import DEFAULT_MIX, generate_city, read_prompts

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


def _cmd_train(args: argparse.Namespace) -> int:
    from bb_usd.model.train import load_config, train

    config = load_config(args.config, data=args.data, out=args.out, steps=args.steps, threads=args.threads)
    print(train(config, progress=sys.stderr.isatty()))
    return 0


def _cmd_sample(args: argparse.Namespace) -> int:
    from bb_usd.model.sampling_io import write_samples

    prompts = [args.prompt] if args.prompt else None
    count = write_samples(
        args.out,
        prompts=prompts,
        prompts_file=args.prompts,
        n=args.n,
        seed=args.seed,
        checkpoint=args.checkpoint,
        sampler=args.sampler,
        steps=args.steps,
        guidance=args.guidance,
        storeys=args.storeys,
        height_m=args.height,
        energy_guidance=not args.no_energy_guidance,
        candidates=args.candidates,
    )
    print(f"wrote {count} layouts to {args.out}")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    if args.planner:
        return _eval_planners(args)
    if args.built is not None:
        from bb_usd.built_eval import run_built_eval

        if args.model:
            raise InputError("--built: builds with the shipped model; leave out --model")
        run_built_eval(args.data, args.built, args.out, progress=sys.stderr.isatty())
        print((args.out / "eval.md").read_text(), end="")
        return 0
    from bb_usd.model.checkpoint import shipped_checkpoint
    from bb_usd.model.evaluate import EvalSettings, parse_checkpoints, run_eval

    checkpoints = parse_checkpoints(args.model) if args.model else {"ours": shipped_checkpoint()}
    run_eval(
        EvalSettings(
            data=args.data,
            checkpoints=checkpoints,
            out=args.out,
            seeds=tuple(args.seeds),
            quick=args.quick,
            steps=args.steps,
            guidance=args.guidance,
            inception_weights=args.inception_weights,
            split=args.split,
            speed=not args.no_speed,
            ddpm_set=True if args.ddpm_set else None,
            paraphrased=not args.no_paraphrased,
            energy_guidance=not args.no_energy_guidance,
            chain=args.chain,
            candidates=args.candidates,
        )
    )
    print((args.out / "eval.md").read_text(), end="")
    return 0


def _eval_planners(args: argparse.Namespace) -> int:
    from bb_usd.metrics.planner_score import score_planners, write_planner_report

    if args.model:
        raise InputError("--planner: scores planners; leave out --model")
    result = score_planners(
        args.data,
        args.planner,
        split=args.split,
        limit=args.limit,
        progress=sys.stderr.isatty(),
        llm_base_url=args.llm_base_url,
        llm_model=args.llm_model,
    )
    command = (
        "bb-usd eval "
        + " ".join(f"--planner {p}" for p in args.planner)
        + f" --split {args.split}"
        + (f" --limit {args.limit}" if args.limit else "")
        + f" --data {args.data} --out {args.out}"
    )
    print(write_planner_report(result, args.out, command).read_text(), end="")
    return 0


def _cmd_card(args: argparse.Namespace) -> int:
    from bb_usd.model.card import write_card
    from bb_usd.model.checkpoint import load_checkpoint

    notes = ""
    if args.notes is not None:
        try:
            notes = args.notes.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputError(f"{args.notes}: cannot read the notes file ({exc.strerror})") from None
    out = args.out or args.checkpoint.parent / "MODEL_CARD.md"
    print(
        write_card(
            load_checkpoint(args.checkpoint),
            out,
            command=args.train_command,
            machine=args.machine,
            notes=notes,
            report=args.report,
            curves=args.curves,
        )
    )
    return 0


def _cmd_bench_sample(args: argparse.Namespace) -> int:
    from bb_usd.bench import bench_sample

    print(
        json.dumps(
            bench_sample(batch=args.batch, steps=args.steps, repeats=args.repeats, ddpm=not args.no_ddpm), indent=2
        )
    )
    return 0


def _seed_list(text: str) -> list[int]:
    try:
        seeds = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated integers, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"must be one or more distinct integers, got {text!r}")
    return seeds


def _arc_list(text: str) -> tuple[str, ...]:
    from bb_usd.city import ARCS

    arcs = tuple(part.strip() for part in text.split(",") if part.strip())
    unknown = [arc for arc in arcs if arc not in ARCS]
    if not arcs or unknown or len(set(arcs)) != len(arcs):
        raise argparse.ArgumentTypeError(f"must be distinct names among {', '.join(ARCS)}, got {text!r}")
    return arcs


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def _add_build_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="output folder (created; replaced if it holds a building)")
    _add_planner_flags(p)
    p.add_argument("--storeys", type=int, help="override the storey count used for the metric scale")
    p.add_argument("--height", type=float, help="override the building height in metres")
    p.add_argument("--slots", type=int, default=64, help="box slots N (default 64, at most 128)")
    p.add_argument("--no-bake", action="store_true", help="build only the selected and default style variants")


def _add_planner_flags(p: argparse.ArgumentParser) -> None:
    from bb_usd.planners import DEFAULT_PLANNER, PLANNERS

    p.add_argument(
        "--planner", default=DEFAULT_PLANNER, help=f"style planner: {', '.join(PLANNERS)} (default: {DEFAULT_PLANNER})"
    )
    p.add_argument(
        "--llm-base-url",
        help="openai planner: an OpenAI-compatible server, e.g. http://127.0.0.1:8080/v1 "
        "(default: $BB_LLM_BASE_URL; the key comes only from $BB_LLM_API_KEY)",
    )
    p.add_argument("--llm-model", help="openai planner: the model name (default: $BB_LLM_MODEL)")


def _add_sampler_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sampler", choices=("ddim", "ddpm"), default=defaults.SAMPLER)
    p.add_argument("--steps", type=int, default=defaults.STEPS, help="DDIM steps (DDPM always takes 1000)")
    p.add_argument("--guidance", type=float, default=defaults.GUIDANCE, help="classifier-free guidance scale")
    p.add_argument(
        "--no-energy-guidance", action="store_true", help="sample without the attachment, support and overlap energies"
    )


class OneLineParser(argparse.ArgumentParser):
    """argparse with a usage error on one line, like every other bb-usd error (the usage block
    is what --help is for). Subparsers inherit the class."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def make_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="bb-usd", description="Text to structured, editable OpenUSD buildings.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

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
    _add_sampler_flags(p)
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
    _add_build_flags(p)
    p.set_defaults(run=_cmd_generate)

    p = sub.add_parser("build", help="box layout or RuleLayout JSON -> layered USD building")
    p.add_argument("layout", type=Path)
    p.add_argument(
        "--complete",
        action="store_true",
        help="hold the layout's boxes fixed and let the model fill in the rest (its prompt conditions it)",
    )
    p.add_argument("--checkpoint", type=Path, help="--complete: a layout model other than the shipped one")
    _add_sampler_flags(p)
    p.add_argument(
        "--candidates",
        type=int,
        default=defaults.CANDIDATES,
        help=f"--complete: completions sampled; the verifier keeps the best (default {defaults.CANDIDATES})",
    )
    _add_build_flags(p)
    p.set_defaults(run=_cmd_build)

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
    _add_sampler_flags(p)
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
    _add_planner_flags(p)
    p.set_defaults(run=_cmd_edit)

    p = sub.add_parser("plan", help="re-plan styles: rewrites styles.usda only")
    p.add_argument("dir", type=Path, help="a bb-usd output folder")
    _add_planner_flags(p)
    p.set_defaults(run=_cmd_plan)

    p = sub.add_parser("rebuild", help="rebuild the payloads the composed stage no longer matches")
    p.add_argument("dir", type=Path, help="a bb-usd output folder")
    p.add_argument("--no-bake", action="store_true", help="rebuild only the selected style variants")
    p.set_defaults(run=_cmd_rebuild)

    p = sub.add_parser("validate", help="run Pixar's and bb-usd's validators on a building folder")
    p.add_argument("dir", type=Path)
    p.add_argument(
        "--max-combinations",
        type=_positive_int,
        default=32,
        help="cap on the variant combinations checked (default 32)",
    )
    p.set_defaults(run=_cmd_validate)

    p = sub.add_parser("preview", help="render preview.png from a building (or city) folder's composed stage")
    p.add_argument("dir", type=Path)
    p.add_argument("--out", type=Path)
    p.add_argument("--size", type=_positive_int, default=768)
    p.set_defaults(run=_cmd_preview)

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

    p = sub.add_parser("city", help="many buildings on a street grid in one city.usda (resumable)")
    p.add_argument("n", type=_positive_int, metavar="N", help="number of buildings")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--prompts", type=Path, help="a text file, one prompt per line, used in turn")
    p.add_argument("--mix", choices=("default",), help="the built-in mix of ten building types (the default)")
    p.add_argument("--seed", type=int, default=0, help="building i gets seed S + i")
    p.add_argument(
        "--workers",
        type=_positive_int,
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
    p = sub.add_parser("schema", help="print the JSON Schema of RuleLayout (or of the box layout)")
    p.add_argument("--kind", choices=("rule", "boxes"), default="rule")
    p.set_defaults(run=_cmd_schema)

    p = sub.add_parser("train", help="train a layout model (resumes from its run folder)")
    p.add_argument("--config", type=Path, required=True, help="TOML config, e.g. model/configs/transformer.toml")
    p.add_argument("--data", type=Path, help="override the config's dataset folder")
    p.add_argument("--out", type=Path, help="override the config's run folder")
    p.add_argument("--steps", type=_positive_int, help="override the config's step count")
    p.add_argument(
        "--threads",
        type=_positive_int,
        help="override the config's torch thread count (a machine detail: it does not change the run)",
    )
    p.set_defaults(run=_cmd_train)

    p = sub.add_parser("sample", help="sample box layouts (metres) from a trained model into JSONL")
    p.add_argument("prompt", nargs="?")
    p.add_argument("--prompts", type=Path, help="a file with one prompt per line")
    p.add_argument("--n", type=_positive_int, default=1, help="layouts per prompt")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--checkpoint", type=Path, help="default: the shipped model")
    _add_sampler_flags(p)
    p.add_argument(
        "--candidates",
        type=int,
        help="write the verifier's best of K settled candidates per layout (default: raw samples)",
    )
    p.add_argument("--storeys", type=int)
    p.add_argument("--height", type=float)
    p.set_defaults(run=_cmd_sample)

    p = sub.add_parser("card", help="write a model card from a checkpoint, the eval.json beside it and notes")
    p.add_argument("checkpoint", type=Path)
    p.add_argument("--train-command", required=True, help="the exact training command, as it was run")
    p.add_argument("--machine", required=True, help="the machine it was trained on, in words")
    p.add_argument("--notes", type=Path, help="Markdown for the card's Notes section")
    p.add_argument("--out", type=Path, help="default: MODEL_CARD.md beside the checkpoint")
    p.add_argument("--report", type=Path, help="the eval folder (eval.json, eval.md); default: beside the checkpoint")
    p.add_argument(
        "--curves",
        type=Path,
        metavar="TRAIN_JSONL",
        help="the run's train.jsonl: draws training_curves.png beside the card and shows it",
    )
    p.set_defaults(run=_cmd_card)

    p = sub.add_parser("eval", help="score layout models on the test prompts (eval.json, eval.md)")
    p.add_argument("--data", type=Path, default=Path("data/blocks"), help="a built Blocks dataset")
    p.add_argument(
        "--model",
        action="append",
        metavar="NAME=CHECKPOINT",
        help="a model to score (repeatable); default: ours = the shipped model",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("docs/eval/test"),
        help="folder for eval.json and eval.md (default docs/eval/test: reports live outside the package)",
    )
    p.add_argument("--quick", action="store_true", help="100 test prompts, no full DDPM-1000 set")
    p.add_argument(
        "--built",
        type=_positive_int,
        metavar="N",
        help="instead: the first N test prompts through generate and validate (bb_usd/built_eval.py)",
    )
    p.add_argument(
        "--seeds",
        type=_seed_list,
        default=[0, 1, 2],
        help="sampling seeds, comma-separated (default 0,1,2): one row each, and their mean and spread",
    )
    p.add_argument("--no-paraphrased", action="store_true", help="skip the hand-written paraphrased prompts")
    p.add_argument("--steps", type=_positive_int, default=defaults.STEPS)
    p.add_argument("--guidance", type=float, default=defaults.GUIDANCE)
    p.add_argument(
        "--inception-weights",
        type=Path,
        default=None,
        help="a TorchScript Inception (pt_inception-2015-12-05) file: adds Inception FID/KID",
    )
    p.add_argument(
        "--split",
        choices=("test", "val"),
        default="test",
        help="reference split; tune settings on val (its floor is then the train split)",
    )
    p.add_argument("--no-speed", action="store_true", help="skip the layouts-per-second timings")
    p.add_argument("--no-energy-guidance", action="store_true", help="sample without the layout energies")
    p.add_argument(
        "--chain",
        action="store_true",
        help="one row per sampling stage: raw, + energy, + attachment, + best of K, + second pass",
    )
    p.add_argument(
        "--candidates",
        type=_positive_int,
        default=defaults.CANDIDATES,
        help=f"K of the chain's best-of-K row (default {defaults.CANDIDATES})",
    )
    p.add_argument(
        "--ddpm-set",
        action="store_true",
        help="also score a DDPM (full chain) sample of the set; a full run always does",
    )
    p.add_argument(
        "--planner",
        action="append",
        metavar="NAME",
        help="score style planners (repeatable) against the ground-truth styles instead of models",
    )
    p.add_argument("--limit", type=_positive_int, help="--planner: only the first N buildings of the split")
    p.add_argument("--llm-base-url", help="--planner openai: the server (default: $BB_LLM_BASE_URL)")
    p.add_argument("--llm-model", help="--planner openai: the model (default: $BB_LLM_MODEL)")
    p.set_defaults(run=_cmd_eval)

    dataset = sub.add_parser("dataset", help="the Blocks dataset").add_subparsers(
        dest="action", required=True, metavar="ACTION"
    )
    p = dataset.add_parser("build", help="generate the procedural Blocks dataset")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--buildings", type=_positive_int, default=2000)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_dataset_build)
    p = dataset.add_parser("stats", help="statistics of a built dataset")
    p.add_argument("dir", type=Path)
    p.set_defaults(run=_cmd_dataset_stats)
    p = dataset.add_parser("import", help="import a folder of per-building box JSON files")
    p.add_argument("src", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--skip-unknown", action="store_true", help="drop (and count) boxes with unknown labels")
    p.set_defaults(run=_cmd_dataset_import)

    bench = sub.add_parser("bench", help="benchmarks").add_subparsers(dest="target", required=True, metavar="TARGET")
    p = bench.add_parser("render", help="layout renderer throughput (layouts/s, median of repeats)")
    p.add_argument("--n", type=_positive_int, default=200)
    p.add_argument("--repeats", type=_positive_int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_bench_render)
    p = bench.add_parser("generate", help="end-to-end generate time (median of repeats, after one warm-up)")
    p.add_argument("--prompt", help="prompt to generate (default: the README's townhouse)")
    p.add_argument("--layout-source", default="model", choices=("model", "procedural"))
    p.add_argument("--repeats", type=_positive_int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_bench_generate)
    p = bench.add_parser("pcg", help="PCG of one building with every variant baked (median of repeats)")
    p.add_argument("--components", type=_positive_int, default=40, help="pick a procedural layout this size")
    p.add_argument("--prompt", help="prompt of the procedural layout (default: the README's townhouse)")
    p.add_argument("--repeats", type=_positive_int, default=5)
    p.set_defaults(run=_cmd_bench_pcg)
    p = bench.add_parser("rebuild", help="rebuild after a one-window edit, against a full PCG (median of repeats)")
    p.add_argument("--prompt", help="prompt of the procedural building (default: the README's townhouse)")
    p.add_argument("--repeats", type=_positive_int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_bench_rebuild)
    p = bench.add_parser("city-open", help="open time and peak RSS of a big city.usda, unloaded and one street loaded")
    p.add_argument("--from", dest="source", type=Path, required=True, help="a folder `bb-usd city` wrote")
    p.add_argument("--buildings", type=_positive_int, default=1000)
    p.add_argument("--repeats", type=_positive_int, default=3)
    p.add_argument(
        "--arcs",
        type=_arc_list,
        default=("reference", "payload"),
        help="comma-separated: which city.usda arcs to time (default: reference,payload)",
    )
    p.set_defaults(run=_cmd_bench_city_open)
    p = bench.add_parser("ray-tasks", help="Ray's own cost per building call on a local cluster (start, round trip)")
    p.add_argument("--calls", type=_positive_int, default=200)
    p.add_argument("--repeats", type=_positive_int, default=3)
    p.set_defaults(run=_cmd_bench_ray_tasks)
    p = bench.add_parser("sample", help="sampling throughput per model family and sampler, in one run")
    # The defaults finish in about 5 min on 2 cores (each DDPM-1000 run is 72 s at batch 4);
    # batch 16 with 3 repeats took about 25 min.
    p.add_argument("--batch", type=_positive_int, default=4)
    p.add_argument("--steps", type=_positive_int, default=50)
    p.add_argument("--repeats", type=_positive_int, default=2)
    p.add_argument("--no-ddpm", action="store_true", help="skip DDPM-1000 (slow)")
    p.set_defaults(run=_cmd_bench_sample)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return args.run(args)
    except BBError as exc:
        print(f"bb-usd: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("bb-usd: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `bb-usd ... | head`: the reader left, nothing to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except Exception as exc:  # a bug, not bad input: one line, the traceback only on request
        if os.environ.get("BB_DEBUG"):
            raise
        print(
            f"bb-usd: internal error: {type(exc).__name__}: {exc} (set BB_DEBUG=1 for the traceback)", file=sys.stderr
        )
        return 70


if __name__ == "__main__":
    sys.exit(main())
