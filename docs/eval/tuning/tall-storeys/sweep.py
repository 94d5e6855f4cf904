"""Val (run from the repository root): the storey rule
(`bb_usd.attachment.windows.repeat_window_rows`) without and with its cut of tall storeys (a
storey at least `bb_usd.attachment.tolerances.TALL_STOREY_SHARE` times the walls' height over
the storeys the prompt states is cut into that many). Best of 8 with two passes as `generate`
samples, on the first N val prompts, seed 0, every other rule as shipped. Each row also reads,
over the prompts stating storeys, the storeys of windowed walls cut that way that have no
opening, the layouts whose window rows read more storeys than stated (plus one), and the windows
per layout. Arguments: N, then the rows to run (all when none), merged into val.json (or the
file named by BB_SWEEP_REPORT)."""

import os
import sys
from pathlib import Path

import numpy as np

import bb_usd.attachment as attachment
import bb_usd.attachment.windows as windows
from bb_usd.attachment.tolerances import TALL_STOREY_SHARE
from bb_usd.layout_sources import shipped_model
from bb_usd.metrics.chosen import run_sweep
from bb_usd.model.evaluate import test_prompts
from bb_usd.rules import infer_storeys

# windows is the one module that reads TALL_STOREY_SHARE (its own imported binding): a row sets it there.
SHIPPED = TALL_STOREY_SHARE


def tall_storey_readings(chosen, records):
    windows.TALL_STOREY_SHARE = SHIPPED  # the same cut reads every row
    stated = [(c.settled.boxes, s.storeys) for c, (_, s) in zip(chosen, test_prompts(records)) if s.storeys]
    counts = [attachment.bare_storeys(boxes, n) for boxes, n in stated]
    return {
        "bare_cut_storeys_share": sum(b for _, b in counts) / max(1, sum(t for t, _ in counts)),
        "layouts_with_bare_cut_storey": sum(b > 0 for _, b in counts) / max(1, len(counts)),
        "layouts_reading_too_many_storeys": sum((infer_storeys(boxes) or 0) > n + 1 for boxes, n in stated)
        / max(1, len(stated)),
        "windows_per_layout": float(np.mean([sum(b.category == "window" for b in c.settled.boxes) for c in chosen])),
    }


def share(value):
    def setup():
        windows.TALL_STOREY_SHARE = value

    return setup


run_sweep(
    shipped_model(),
    Path(os.environ.get("BB_SWEEP_REPORT", "docs/eval/tuning/tall-storeys/val.json")),
    {
        "without the cut of tall storeys": share(float("inf")),
        f"cut at {SHIPPED} x height over storeys (shipped)": share(SHIPPED),
    },
    sys.argv[1:],
    readings=tall_storey_readings,
)
