"""The layout-model commands: train, sample, card, eval; each parser sits beside its handler."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bb_usd.cli.flags import (
    add_sampler_flags,
    positive_int,
    seed_list,
)
from bb_usd.errors import InputError
from bb_usd.model import defaults


def add_commands(sub: argparse._SubParsersAction) -> None:
    for add in (
        _add_train,
        _add_sample,
        _add_card,
        _add_eval,
    ):
        add(sub)


def _add_train(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train a layout model (resumes from its run folder)")
    p.add_argument("--config", type=Path, required=True, help="TOML config, e.g. model/configs/transformer.toml")
    p.add_argument("--data", type=Path, help="override the config's dataset folder")
    p.add_argument("--out", type=Path, help="override the config's run folder")
    p.add_argument("--steps", type=positive_int, help="override the config's step count")
    p.add_argument(
        "--threads",
        type=positive_int,
        help="override the config's torch thread count (a machine detail: it does not change the run)",
    )
    p.set_defaults(run=_cmd_train)


def _cmd_train(args: argparse.Namespace) -> int:
    import bb_usd.api as api

    config = api.load_train_config(args.config, data=args.data, out=args.out, steps=args.steps, threads=args.threads)
    print(api.train(config, progress=sys.stderr.isatty()))
    return 0


def _add_sample(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sample", help="sample box layouts (metres) from a trained model into JSONL")
    p.add_argument("prompt", nargs="?")
    p.add_argument("--prompts", type=Path, help="a file with one prompt per line")
    p.add_argument("--n", type=positive_int, default=1, help="layouts per prompt")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--checkpoint", type=Path, help="default: the shipped model")
    add_sampler_flags(p)
    p.add_argument(
        "--candidates",
        type=int,
        help="write the verifier's best of K settled candidates per layout (default: raw samples)",
    )
    p.add_argument("--storeys", type=int)
    p.add_argument("--height", type=float)
    p.set_defaults(run=_cmd_sample)


def _cmd_sample(args: argparse.Namespace) -> int:
    import bb_usd.api as api

    prompts = [args.prompt] if args.prompt else None
    count = api.sample_layouts(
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


def _add_card(sub: argparse._SubParsersAction) -> None:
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


def _cmd_card(args: argparse.Namespace) -> int:
    import bb_usd.api as api

    notes = ""
    if args.notes is not None:
        try:
            notes = args.notes.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputError(f"{args.notes}: cannot read the notes file ({exc.strerror})") from None
    out = args.out or args.checkpoint.parent / "MODEL_CARD.md"
    print(
        api.write_model_card(
            api.load_checkpoint(args.checkpoint),
            out,
            command=args.train_command,
            machine=args.machine,
            notes=notes,
            report=args.report,
            curves=args.curves,
        )
    )
    return 0


def _add_eval(sub: argparse._SubParsersAction) -> None:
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
        type=positive_int,
        metavar="N",
        help="instead: the first N test prompts through generate and validate (bb_usd/built_eval.py)",
    )
    p.add_argument(
        "--seeds",
        type=seed_list,
        default=[0, 1, 2],
        help="sampling seeds, comma-separated (default 0,1,2): one row each, and their mean and spread",
    )
    p.add_argument("--no-paraphrased", action="store_true", help="skip the hand-written paraphrased prompts")
    p.add_argument("--steps", type=positive_int, default=defaults.STEPS)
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
        type=positive_int,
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
    p.add_argument("--limit", type=positive_int, help="--planner: only the first N buildings of the split")
    p.add_argument("--llm-base-url", help="--planner openai: the server (default: $BB_LLM_BASE_URL)")
    p.add_argument("--llm-model", help="--planner openai: the model (default: $BB_LLM_MODEL)")
    p.set_defaults(run=_cmd_eval)


def _cmd_eval(args: argparse.Namespace) -> int:
    if args.planner:
        return _eval_planners(args)
    import bb_usd.api as api

    if args.built is not None:
        if args.model:
            raise InputError("--built: builds with the shipped model; leave out --model")
        api.evaluate_built(args.data, args.built, args.out, progress=sys.stderr.isatty())
        print((args.out / "eval.md").read_text(), end="")
        return 0
    checkpoints = api.parse_checkpoints(args.model) if args.model else {"ours": api.shipped_checkpoint()}
    api.evaluate(
        api.EvalSettings(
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
    import bb_usd.api as api

    if args.model:
        raise InputError("--planner: scores planners; leave out --model")
    result = api.score_planners(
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
    print(api.write_planner_report(result, args.out, command).read_text(), end="")
    return 0
