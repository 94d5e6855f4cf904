"""`bb-usd eval --built N`: the first N test prompts through `generate` and `validate`, as a user
runs them, and what the built stages show.

Per run (pooled over buildings):
- floating openings: doors and windows the rules mark floating in layout.json, and the
  validator's `bb:openingAttached` findings;
- dropped boxes per building, split into unattached (nothing to attach to near enough),
  overlapping openings and duplicates, and the openings dropped as unattached or overlapping
  as a share of the openings sampled;
- watertight carved walls: wall payloads with no `bb:geom:watertight` finding, over the wall
  payloads the validator checked;
- validation errors and warnings, and the buildings with no error;
- wall ends meeting another wall and roof cover, read from the built layout's boxes, with the
  grammar's own roof cover over the same prompts' reference buildings beside it;
- faithfulness of the built layout to what its prompt states: the box checks of
  `bb_usd.metrics.faithfulness` (storeys, balconies, chimneys, ...), and the roof kind as the
  built stage shows it, the style family of its roofs (`roof_kind_built`: every roof component
  takes the stated kind). The layout's boxes cannot show a roof's kind; the planner's choice does.

The prompts are the eval's (`model.evaluate.test_prompts`); tuning never looks at this run.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bb_usd.layout import OPENINGS, Box, RuleLayout
from bb_usd.metrics.faithfulness import faithfulness
from bb_usd.metrics.structure import wall_roof_readings
from bb_usd.model import defaults
from bb_usd.prompt import PromptAttributes, parse_prompt
from bb_usd.verifier import DROPPED_KINDS


def _boxes(layout: RuleLayout) -> list[Box]:
    return [Box(category=c.category, center=c.center_m, size=c.size_m) for c in layout.components]


def _roof_cover(layouts: list[list[Box]]) -> float:
    covers = [r["roof_cover"] for r in map(wall_roof_readings, layouts) if r["roof_cover"] is not None]
    return float(np.mean(covers)) if covers else 0.0


def built_faithfulness(pairs: list[tuple[PromptAttributes, RuleLayout]]) -> dict:
    """The box checks' shares over (stated, built layout) pairs, with `roof_kind_built` added:
    over the prompts stating a roof kind, the share whose roofs all carry that style family."""
    checks = faithfulness([(stated, _boxes(layout)) for stated, layout in pairs])["checks"]
    roofs = [
        (stated.roof, [c.style.family if c.style else None for c in layout.components if c.category == "roof"])
        for stated, layout in pairs
        if stated.roof is not None
    ]
    if roofs:
        checks["roof_kind_built"] = {
            "share": sum(bool(fams) and all(f == kind for f in fams) for kind, fams in roofs) / len(roofs),
            "prompts": len(roofs),
        }
    return checks


def run_built_eval(
    data: Path, count: int, out: Path, *, seed: int = 0, max_combinations: int = 8, progress: bool = False
) -> dict:
    from bb_usd.dataset.build import load_split
    from bb_usd.files import write_atomically
    from bb_usd.model.evaluate import portable, test_prompts
    from bb_usd.options import BuildOptions
    from bb_usd.pipeline import generate
    from bb_usd.usd.validation import validate_building

    reference = load_split(data, "test")[:count]
    prompts = [p for p, _ in test_prompts(reference)]
    totals = {
        "buildings": 0,
        "openings_sampled": 0,
        "floating_openings": 0,
        "opening_warnings": 0,
        "dropped_unattached": 0,
        "dropped_overlapping": 0,
        "dropped_duplicate": 0,
        "dropped_openings": 0,
        "wall_payloads": 0,
        "leaky_wall_payloads": 0,
        "errors": 0,
        "warnings": 0,
        "buildings_without_error": 0,
        "wall_ends": 0,
        "wall_ends_met": 0,
        "roof_edge_points": 0,
        "roof_edge_points_walled": 0,
    }
    built: list[list[Box]] = []
    stated_and_built: list[tuple[PromptAttributes, RuleLayout]] = []
    seconds = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, prompt in enumerate(prompts):
            folder = Path(tmp) / f"b{i:03d}"
            started = time.perf_counter()
            generate(prompt, folder, seed=seed, options=BuildOptions())
            seconds.append(time.perf_counter() - started)
            layout = RuleLayout.model_validate_json((folder / "layout.json").read_text(encoding="utf-8"))
            report = validate_building(folder, max_combinations)
            boxes = _boxes(layout)
            built.append(boxes)
            stated_and_built.append((parse_prompt(prompt), layout))
            readings = wall_roof_readings(boxes)
            openings = sum(c.category in OPENINGS for c in layout.components)
            dropped_openings = sum(d.category in OPENINGS for d in layout.dropped)
            wall_ids = {c.id for c in layout.components if c.category == "wall"}
            leaky = {
                issue.path.split("/")[1]
                for issue in report.issues
                if issue.rule == "bb:geom:watertight" and issue.path.split("/")[1] in wall_ids
            }
            totals["buildings"] += 1
            totals["openings_sampled"] += openings + dropped_openings
            totals["floating_openings"] += sum(c.floating and c.category in OPENINGS for c in layout.components)
            totals["opening_warnings"] += sum(i.rule == "bb:openingAttached" for i in report.issues)
            totals["dropped_unattached"] += sum(d.kind == "unattached" for d in layout.dropped)
            totals["dropped_overlapping"] += sum(d.kind == "overlapping" for d in layout.dropped)
            totals["dropped_duplicate"] += sum(d.kind == "duplicate" for d in layout.dropped)
            totals["dropped_openings"] += sum(
                d.category in OPENINGS and d.kind in DROPPED_KINDS for d in layout.dropped
            )
            totals["wall_payloads"] += sum(1 for p in (folder / "geometry").glob("Wall_*/*.usdc"))
            totals["leaky_wall_payloads"] += len(leaky)
            totals["errors"] += report.error_count
            totals["warnings"] += report.warning_count
            totals["buildings_without_error"] += int(report.error_count == 0)
            totals["wall_ends"] += readings["wall_ends"]
            totals["wall_ends_met"] += readings["wall_ends_met"]
            totals["roof_edge_points"] += readings["roof_edge_points"]
            totals["roof_edge_points_walled"] += readings["roof_edge_points_walled"]
            if progress:
                print(f"{i + 1}/{len(prompts)}: {report.error_count} errors, {len(layout.dropped)} dropped", flush=True)
    grammar_cover = _roof_cover([[b.to_box() for b in r.boxes] for r in reference])
    summary: dict[str, Any] = {
        "protocol": {
            "prompts": f"the first {len(prompts)} test prompts of {portable(data)} (the eval's rule)",
            "seed": seed,
            "generate": f"defaults (energy guidance, best of {defaults.CANDIDATES}, {defaults.PASSES} passes, "
            "attachment step)",
            "validate_max_combinations": max_combinations,
        },
        "totals": totals,
        "floating_openings": totals["floating_openings"],
        "dropped_per_building": totals["dropped_unattached"] / max(totals["buildings"], 1),
        "overlapping_dropped_per_building": totals["dropped_overlapping"] / max(totals["buildings"], 1),
        "duplicates_merged_per_building": totals["dropped_duplicate"] / max(totals["buildings"], 1),
        "dropped_openings_share": totals["dropped_openings"] / max(totals["openings_sampled"], 1),
        "watertight_wall_payloads": 1 - totals["leaky_wall_payloads"] / max(totals["wall_payloads"], 1),
        "wall_ends_meeting": totals["wall_ends_met"] / max(totals["wall_ends"], 1),
        "roof_cover": _roof_cover(built),
        "grammar_roof_cover": grammar_cover,
        "roof_edges_walled": totals["roof_edge_points_walled"] / max(totals["roof_edge_points"], 1),
        "generate_median_s": float(np.median(seconds)) if seconds else None,
        "faithfulness": built_faithfulness(stated_and_built),
    }
    summary["roof_cover_of_grammar"] = summary["roof_cover"] / grammar_cover if grammar_cover else None
    out.mkdir(parents=True, exist_ok=True)
    write_atomically(out / "eval.json", json.dumps(summary, indent=2, sort_keys=True) + "\n")
    write_atomically(out / "eval.md", built_markdown(summary))
    return summary


def built_markdown(summary: dict) -> str:
    t = summary["totals"]
    rows = [
        ("buildings generated and validated", f"{t['buildings']}"),
        ("validation errors (all buildings)", f"{t['errors']} ({t['buildings_without_error']} buildings without one)"),
        ("validation warnings (all buildings)", f"{t['warnings']}"),
        ("floating openings in layout.json", f"{summary['floating_openings']}"),
        ("bb:openingAttached findings", f"{t['opening_warnings']}"),
        ("unattachable boxes dropped per building", f"{summary['dropped_per_building']:.2f}"),
        ("overlapping openings dropped per building", f"{summary['overlapping_dropped_per_building']:.2f}"),
        ("duplicates merged or dropped per building", f"{summary['duplicates_merged_per_building']:.2f}"),
        ("openings dropped (unattached or overlapping) / sampled openings", f"{summary['dropped_openings_share']:.1%}"),
        ("watertight wall payloads", f"{summary['watertight_wall_payloads']:.1%} of {t['wall_payloads']}"),
        ("wall ends meeting another wall", f"{summary['wall_ends_meeting']:.1%}"),
        (
            "roof cover (grammar's on the same prompts)",
            f"{summary['roof_cover']:.1%} ({summary['grammar_roof_cover']:.1%}; "
            f"ratio {summary['roof_cover_of_grammar']:.2f})",
        ),
        ("roof edges over a wall (no open front under a roof)", f"{summary['roof_edges_walled']:.1%}"),
        ("generate, median seconds", f"{summary['generate_median_s']:.1f}"),
    ]
    lines = [
        "## Built stages",
        "",
        f"{summary['protocol']['prompts']}, seed {summary['protocol']['seed']}, "
        f"generate with its {summary['protocol']['generate']}, validate with --max-combinations "
        f"{summary['protocol']['validate_max_combinations']}.",
        "",
        "| reading | value |",
        "|---|---|",
    ]
    lines += [f"| {name} | {value} |" for name, value in rows]
    lines += [
        "",
        "**Faithfulness of the built stages** (share of the prompts stating the attribute that the "
        "built building satisfies; n = prompts stating it)",
        "",
        "| check | share |",
        "|---|---|",
    ]
    lines += [f"| {name} | {c['share']:.1%} (n={c['prompts']}) |" for name, c in summary["faithfulness"].items()]
    return "\n".join(lines) + "\n"
