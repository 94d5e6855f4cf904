"""Scores style planners against the Blocks dataset's ground-truth styles and materials.

For every building of a split and every one of its descriptions, the planner styles the
building's own ground-truth layout (through the same rules `bb-usd build` applies) from that
description alone. Reported:

- **accuracy per attribute:** `<category>.style` and `<category>.material`, the share of
  components whose choice equals the ground truth, and the same over all components;
- **wall-material coherence:** over the descriptions that name a wall material (as the prompt
  parser reads it), the share of buildings whose walls all got one material, and the share
  whose walls all got the named one.

The `library default` row is the stage without any planner: the style retrieved by size ratio
and that style's default material, the floor a planner has to beat.
"""

from __future__ import annotations

import json
import logging
import time
from collections import defaultdict
from pathlib import Path

from tqdm import tqdm

from bb_usd.assets.library import load_library
from bb_usd.dataset.build import load_split
from bb_usd.dataset.records import BuildingRecord
from bb_usd.layout import CATEGORIES, Component, Generator, RuleLayout, Style
from bb_usd.planners import get_planner
from bb_usd.prompt import parse_prompt
from bb_usd.rules import build_rule_layout

LIBRARY_DEFAULT = "library default"


def _library_default(layout: RuleLayout) -> RuleLayout:
    library = load_library()

    def style(comp) -> Style:
        chosen = library.retrieve(comp.category, None, comp.size_m, layout.host_category(comp))
        return Style(family=chosen.name, material=chosen.default_material, source="layout")

    return layout.model_copy(
        update={"components": [c.model_copy(update={"style": style(c)}) for c in layout.components]}
    )


def _layout(record: BuildingRecord, prompt: str) -> RuleLayout:
    return build_rule_layout(
        [b.to_box() for b in record.boxes],
        prompt=prompt,
        seed=0,
        generator=Generator(source="user"),
        storeys=record.spec.storeys if record.spec else None,
    )


def _style(component: Component) -> Style:
    assert component.style is not None  # a planner styles every component of the layout it returns
    return component.style


class _Tally(logging.Handler):
    """Hits per attribute, and the planner's fallback warnings (an `openai` row that fell back
    scores the embedding planner, so the report says how often)."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.hits: dict[str, int] = defaultdict(int)
        self.counts: dict[str, int] = defaultdict(int)
        self.named = self.coherent = self.as_named = self.fallbacks = 0
        self.seconds: list[float] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.fallbacks += "falling back" in record.getMessage()

    def add(self, record: BuildingRecord, prompt: str, styled: RuleLayout) -> None:
        by_index = {c.box_index: c for c in styled.components}
        for index, truth in enumerate(record.boxes):
            chosen = _style(by_index[index])
            for key, want, got in (
                ("style", truth.style, chosen.family),
                ("material", truth.material, chosen.material),
            ):
                if want is None:
                    continue
                for name in (f"{truth.category}.{key}", f"all.{key}"):
                    self.counts[name] += 1
                    self.hits[name] += int(want == got)
        stated = parse_prompt(prompt).wall_material
        if stated is not None:
            walls = {_style(c).material for c in styled.components if c.category == "wall"}
            self.named += 1
            self.coherent += int(len(walls) == 1)
            self.as_named += int(walls == {stated})

    def report(self) -> dict:
        accuracy = {name: round(self.hits[name] / n, 4) for name, n in sorted(self.counts.items()) if n}
        return {
            "accuracy": accuracy,
            "components": dict(sorted(self.counts.items())),
            "wall_material_coherence": {
                "descriptions_naming_a_wall_material": self.named,
                "one_wall_material": round(self.coherent / self.named, 4) if self.named else None,
                "the_named_wall_material": round(self.as_named / self.named, 4) if self.named else None,
            },
            "plans": len(self.seconds),
            "fallbacks": self.fallbacks,
            "median_plan_ms": round(1000 * sorted(self.seconds)[len(self.seconds) // 2], 1) if self.seconds else None,
        }


def score_planners(
    data: Path,
    planners: list[str],
    split: str = "test",
    limit: int | None = None,
    progress: bool = False,
    **planner_settings,
) -> dict:
    records = load_split(Path(data), split)[:limit]
    rows: dict[str, dict] = {}
    for name in [LIBRARY_DEFAULT, *planners]:
        planner = None if name == LIBRARY_DEFAULT else get_planner(name, **planner_settings)
        tally = _Tally()
        pairs = [(r, d.text) for r in records for d in r.descriptions]
        logging.getLogger("bb_usd").addHandler(tally)
        try:
            for record, prompt in tqdm(pairs, desc=name, disable=not progress, leave=False):
                layout = _layout(record, prompt)
                started = time.perf_counter()
                styled = _library_default(layout) if planner is None else planner.plan(prompt, layout)
                tally.seconds.append(time.perf_counter() - started)
                tally.add(record, prompt, styled)
        finally:
            logging.getLogger("bb_usd").removeHandler(tally)
        rows[name] = tally.report()
    return {
        "split": split,
        "buildings": len(records),
        "descriptions": sum(len(r.descriptions) for r in records),
        "data": str(data),
        "planners": rows,
    }


def write_planner_report(result: dict, out: Path, command: str) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    (out / "planner_eval.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    names = list(result["planners"])
    lines = [
        "# Style planners against the Blocks ground truth",
        "",
        f"`{command}`",
        "",
        f"Split `{result['split']}`: {result['buildings']} buildings, {result['descriptions']} descriptions, each "
        "planned on its own building's ground-truth layout. Accuracy is the share of components whose choice "
        "equals the ground truth.",
        "",
        "| attribute | components | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    first = result["planners"][names[0]]
    keys = [f"all.{k}" for k in ("style", "material")] + [
        f"{c}.{k}" for c in CATEGORIES for k in ("style", "material") if f"{c}.{k}" in first["accuracy"]
    ]
    for key in keys:
        cells = [f"{result['planners'][n]['accuracy'].get(key, float('nan')):.3f}" for n in names]
        lines.append(f"| {key} | {first['components'][key]} | " + " | ".join(cells) + " |")
    coherence = [result["planners"][n]["wall_material_coherence"] for n in names]
    lines += [
        "",
        f"Wall-material coherence, over the {coherence[0]['descriptions_naming_a_wall_material']} descriptions "
        "that name a wall material:",
        "",
        "| | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
        "| walls share one material | " + " | ".join(f"{c['one_wall_material']:.3f}" for c in coherence) + " |",
        "| walls all take the named material | "
        + " | ".join(f"{c['the_named_wall_material']:.3f}" for c in coherence)
        + " |",
        "| median plan time (ms) | " + " | ".join(str(result["planners"][n]["median_plan_ms"]) for n in names) + " |",
        "| plans that fell back to `embedding` | "
        + " | ".join(f"{result['planners'][n]['fallbacks']} of {result['planners'][n]['plans']}" for n in names)
        + " |",
        "",
    ]
    path = out / "planner_eval.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
