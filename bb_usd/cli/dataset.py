"""`bb-usd dataset`: build, stats and import the Blocks dataset; each parser sits beside its handler."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bb_usd.cli.flags import (
    positive_int,
)


def add_commands(sub: argparse._SubParsersAction) -> None:
    group = sub.add_parser("dataset", help="the Blocks dataset").add_subparsers(
        dest="action", required=True, metavar="ACTION"
    )
    for add in (
        _add_build,
        _add_stats,
        _add_import,
    ):
        add(group)


def _add_build(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("build", help="generate the procedural Blocks dataset")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--buildings", type=positive_int, default=2000)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_dataset_build)


def _cmd_dataset_build(args: argparse.Namespace) -> int:
    import bb_usd.api as api

    stats = api.build_dataset(args.out, buildings=args.buildings, seed=args.seed, progress=sys.stderr.isatty())
    print(json.dumps({k: stats[k] for k in ("buildings", "boxes_per_building", "splits") if k in stats}))
    return 0


def _add_stats(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("stats", help="statistics of a built dataset")
    p.add_argument("dir", type=Path)
    p.set_defaults(run=_cmd_dataset_stats)


def _cmd_dataset_stats(args: argparse.Namespace) -> int:
    import bb_usd.api as api

    print(json.dumps(api.dataset_stats(args.dir), indent=2, sort_keys=True))
    return 0


def _add_import(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("import", help="import a folder of per-building box JSON files")
    p.add_argument("src", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--skip-unknown", action="store_true", help="drop (and count) boxes with unknown labels")
    p.set_defaults(run=_cmd_dataset_import)


def _cmd_dataset_import(args: argparse.Namespace) -> int:
    import bb_usd.api as api

    report = api.import_layouts(args.src, args.out, skip_unknown=args.skip_unknown)
    print(report.summary())
    return 0
