"""The `bb-usd` command line, one module per family of verbs (`building`, `model`, `dataset`,
`bench`), each parser beside its handler; `flags` holds what they share. Each subcommand is a
thin shell over a Python API function.

Exit codes: 0 success; 1 failure (e.g. validation errors found); 2 bad input or usage; 70 an
internal error (a bug: set BB_DEBUG=1 to see its traceback); 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys

from bb_usd.cli import bench, building, dataset, model
from bb_usd.cli.flags import OneLineParser
from bb_usd.errors import BBError


def make_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="bb-usd", description="Text to structured, editable OpenUSD buildings.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for family in (building, model, dataset, bench):
        family.add_commands(sub)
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
