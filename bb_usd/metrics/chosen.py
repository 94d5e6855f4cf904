"""What best of K chose, read as the val sweeps under docs/eval/tuning/ report it: the share of
sampled openings the attachment step dropped (as unattachable or overlapping), wall ends that
meet another wall, roof cover, roof edges over a wall, the windows' width and glazed share, and the faithfulness checks
of what each prompt states."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bb_usd.layout import OPENINGS
from bb_usd.metrics.faithfulness import faithfulness
from bb_usd.metrics.structure import glazing, wall_roof_readings
from bb_usd.prompt import PromptAttributes

if TYPE_CHECKING:
    from bb_usd.candidates import Chosen

# Both kinds are counted whatever the verifier weighs (a sweep may change `verifier.DROPPED_KINDS`).
DROPPED_OPENING_KINDS = ("unattached", "overlapping")


def chosen_readings(stated: Sequence[PromptAttributes], chosen: Sequence[Chosen]) -> dict:
    """Readings of the settled layouts `chosen[i]` for prompts stating `stated[i]`; `checks` maps
    each faithfulness check to its share and prompt count."""
    sampled = sum(b.category in OPENINGS for c in chosen for b in c.sampled)
    dropped = sum(d.kind in DROPPED_OPENING_KINDS and d.category in OPENINGS for c in chosen for d in c.settled.dropped)
    readings = [wall_roof_readings(c.settled.boxes) for c in chosen]
    covers = [r["roof_cover"] for r in readings if r["roof_cover"] is not None]
    windows = [glazing(c.settled.boxes) for c in chosen]
    widths = [w for ws, _ in windows for w in ws]
    checks = faithfulness([(s, c.settled.boxes) for s, c in zip(stated, chosen)])["checks"]
    return {
        "dropped_openings_share": dropped / sampled if sampled else 0.0,
        "sampled_openings": sampled,
        "wall_ends_met": sum(r["wall_ends_met"] for r in readings) / max(1, sum(r["wall_ends"] for r in readings)),
        "roof_cover": float(np.mean(covers)) if covers else None,
        "roof_edges_walled": (
            sum(r["roof_edge_points_walled"] for r in readings) / max(1, sum(r["roof_edge_points"] for r in readings))
        ),
        "window_width_median_m": float(np.median(widths)) if widths else None,
        "glazed_share": float(np.mean([share for _, share in windows])),
        "checks": {k: {"share": v["share"], "prompts": v["prompts"]} for k, v in checks.items()},
    }


def sweep_row(model, pairs: Sequence[tuple[str, PromptAttributes]], defects=None) -> tuple[list[Chosen], dict]:
    """One row of a val sweep: best of 8 with two passes, as `generate` samples, for each
    (prompt, stated) pair, five prompts a batch, seed 0. Returns the chosen and the row: for each
    count `defects(settled boxes)` gives, the share of layouts where it is positive
    (`layouts_with_<name>`), then `chosen_readings` flattened."""
    from bb_usd.candidates import best_layouts
    from bb_usd.model.sample import SamplerSettings

    prompts = [prompt for prompt, _ in pairs]
    chosen = [
        c
        for i in range(0, len(prompts), 5)
        for c in best_layouts(model, prompts[i : i + 5], candidates=8, seed=0, settings=SamplerSettings())
    ]
    found = [defects(c.settled.boxes) for c in chosen] if defects else []
    readings = chosen_readings([stated for _, stated in pairs], chosen)
    return chosen, {
        **{f"layouts_with_{k}": sum(f[k] > 0 for f in found) / len(found) for k in (found[0] if found else {})},
        **{k: v for k, v in readings.items() if k != "checks"},
        **{k: v["share"] for k, v in readings["checks"].items()},
    }


def setting(module, name: str, value) -> Callable[[], None]:
    """A sweep row's setup: `module.name = value` (a rule swapped for the row's variant)."""

    def setup() -> None:
        setattr(module, name, value)

    return setup


def run_sweep(
    model,
    report: Path,
    rows: dict[str, Callable[[], None]],
    argv: Sequence[str],
    *,
    readings: Callable[[list, list], dict] | None = None,
    defects=None,
) -> None:
    """A val sweep's command line. `argv` is N (the first N val prompts, default 40), then the
    numbers of the rows to run (all when none). For each row its setup is called, then
    `sweep_row` on `model` at one thread; `readings(chosen, val records)` adds keys of the
    sweep's own in front. Each row prints as it finishes and is merged into the JSON `report`,
    in the order of `rows`."""
    import torch

    from bb_usd.dataset.build import load_split
    from bb_usd.model.evaluate import test_prompts

    torch.set_num_threads(1)
    n = int(argv[0]) if argv else 40
    only = [int(r) for r in argv[1:]]
    records = load_split(Path("data/blocks"), "val")[:n]
    pairs = test_prompts(records)
    out = json.loads(report.read_text()) if report.exists() else {}
    for number, (name, setup) in enumerate(rows.items()):
        if only and number not in only:
            continue
        setup()
        chosen, row = sweep_row(model, pairs, defects)
        out[name] = {**(readings(chosen, records) if readings else {}), **row}
        print(name, json.dumps(out[name]), flush=True)
        report.write_text(json.dumps({k: out[k] for k in rows if k in out}, indent=1) + "\n")
