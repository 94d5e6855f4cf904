"""Val (run from the repository root): the verifier's `bare_walls` part (`verifier.BARE_WALLS_WEIGHT`:
how far a candidate's glazed share of its walls falls short of `verifier.LEAST_GLAZED`) at the
weights below. Best of 8 with two passes as `generate` samples, on the first N val prompts, seed 0,
every other rule as shipped. Arguments: N, then the rows to run (all when none), merged into
val.json beside this file."""

import sys
from pathlib import Path

import bb_usd.verifier as verifier
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep


def weight(value):
    def setup():
        verifier.BARE_WALLS_WEIGHT = value

    return setup


run_sweep(
    shipped_model(),
    Path(__file__).with_name("val.json"),
    {f"bare_walls weight {w}": weight(w) for w in (0.0, 0.5, 1.0, 3.0)},
    sys.argv[1:],
)
