"""What several `bb-usd` commands share: argument types, flag groups, the options they make,
and the one-line usage errors."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bb_usd.model import defaults


class OneLineParser(argparse.ArgumentParser):
    """argparse with a usage error on one line, like every other bb-usd error (the usage block
    is what --help is for). Subparsers inherit the class."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def seed_list(text: str) -> list[int]:
    try:
        seeds = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be comma-separated integers, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"must be one or more distinct integers, got {text!r}")
    return seeds


def arc_list(text: str) -> tuple[str, ...]:
    from bb_usd.city_stage import ARCS

    arcs = tuple(part.strip() for part in text.split(",") if part.strip())
    unknown = [arc for arc in arcs if arc not in ARCS]
    if not arcs or unknown or len(set(arcs)) != len(arcs):
        raise argparse.ArgumentTypeError(f"must be distinct names among {', '.join(ARCS)}, got {text!r}")
    return arcs


def add_build_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, help="output folder (created; replaced if it holds a building)")
    add_planner_flags(p)
    p.add_argument("--storeys", type=int, help="override the storey count used for the metric scale")
    p.add_argument("--height", type=float, help="override the building height in metres")
    p.add_argument("--slots", type=int, default=64, help="box slots N (default 64, at most 128)")
    p.add_argument("--no-bake", action="store_true", help="build only the selected and default style variants")


def add_planner_flags(p: argparse.ArgumentParser) -> None:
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


def add_sampler_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sampler", choices=("ddim", "ddpm"), default=defaults.SAMPLER)
    p.add_argument("--steps", type=int, default=defaults.STEPS, help="DDIM steps (DDPM always takes 1000)")
    p.add_argument("--guidance", type=float, default=defaults.GUIDANCE, help="classifier-free guidance scale")
    p.add_argument(
        "--no-energy-guidance", action="store_true", help="sample without the attachment, support and overlap energies"
    )


def build_options(args: argparse.Namespace):
    from bb_usd.options import BuildOptions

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


def regeneration_options(args: argparse.Namespace):
    from bb_usd.options import BuildOptions

    return BuildOptions(
        candidates=args.candidates,
        sampler=args.sampler,
        steps=args.steps,
        guidance=args.guidance,
        energy_guidance=not args.no_energy_guidance,
    )
