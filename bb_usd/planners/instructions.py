"""Natural-language edit instructions -> edit operations, offline (the embedding planner's).

The instruction is split into clauses ("make the ground-floor windows arched", "remove the
chimney"); each clause is read for what it does and what it is about:

- **which components:** the categories it names (or walls, when it names only a storey or a
  side), limited to the storey ("ground-floor", "upper floors") and side ("front", "north")
  it names;
- **remove** ("remove", "delete", "get rid of", ...): every such component;
- **add** ("add", "put", "insert"): one component of that category on the widest matching
  wall, at the first free spot along it, sized like its style's natural size;
- **regenerate** ("regenerate", "resample", "redo", or "new" without an adding verb: "give it
  new windows"): the categories it names are resampled by the layout model with the rest held
  (`Instruction.regenerate`; the caller runs it, as `edit --regenerate` does);
- **set** (anything else): the style and/or material the clause names for that category
  ("red brick" names brick_red); if it names none, the value nearest to what it says about the
  look ("dark metal"), by MiniLM similarity, when that is close enough (SIMILARITY_FLOOR).
  A clause about a whole category ("make all the windows arched": no storey, no side) is one
  Restyle of the category's class; one limited to a storey or a side sets each component.

What cannot be mapped (no category, no value, nothing matching) is returned with the reason,
so the caller can say so; nothing is guessed silently.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from bb_usd.assets.library import load_library
from bb_usd.assets.templates import Template, Value, templates
from bb_usd.edit_ops import REGENERABLE, Add, EditOp, Remove, Restyle, SetVariant, VariantKey
from bb_usd.layout import OPENINGS, Box, Component, RuleLayout
from bb_usd.planners.phrases import (
    FILLER,
    SIDE_WORDS,
    category_words,
    component_side,
    footprint_centre,
    named_value,
    read_phrase,
    storey_height,
    storey_zone,
)
from bb_usd.rules import overlap_volume, wall_normal_axis
from bb_usd.vectors import vec3

CLAUSES = re.compile(r"[,;.]|\b(?:and|then|also)\b", re.IGNORECASE)
REMOVE = re.compile(r"\b(?:remove|delete|drop|demolish|take (?:away|off|out)|get rid of)\b", re.IGNORECASE)
ADD = re.compile(r"\b(?:add|put|place|insert|give it)\b", re.IGNORECASE)
REGENERATE = re.compile(r"\b(?:regenerate|resample|re-sample|redo|re-do|reroll|re-roll|new|fresh)\b", re.IGNORECASE)
ADD_VERB = re.compile(r"\b(?:add|put|place|insert)\b", re.IGNORECASE)
INSTRUCTION_WORDS = frozenset(
    "make switch change turn set use give paint clad cover replace all every them it be should please to into "
    "in with on for as ground floor floors storey storeys story stories upper top above level levels".split()
)
SIMILARITY_FLOOR = 0.5
FREE_SPOTS = (0.5, 0.3, 0.7, 0.15, 0.85)

# (query, values) -> (best value, similarity)
Nearest = Callable[[str, tuple[Value, ...]], tuple[str, float]]


@dataclass
class Instruction:
    ops: list[EditOp] = field(default_factory=list)
    unmapped: list[str] = field(default_factory=list)  # "'clause': why"
    regenerate: list[str] = field(default_factory=list)  # categories to resample with the layout model


def _matching(layout: RuleLayout, clause: str) -> tuple[list[str], list[Component]]:
    phrase = read_phrase(clause)
    categories = sorted(phrase.categories) or (["wall"] if phrase.zone or phrase.side else [])
    storey_m, centre = storey_height(layout), footprint_centre(layout)
    chosen = [
        c
        for c in layout.components
        if c.category in categories
        and (phrase.zone is None or storey_zone(c, storey_m) == phrase.zone)
        and (phrase.side is None or component_side(c, centre) == phrase.side)
    ]
    return categories, chosen


def _set_ops(
    clause: str, category: str, components: list[Component], whole: bool, template: Template, nearest: Nearest | None
) -> list[EditOp]:
    """The clause's style and material for `components`; for a whole category (no storey or
    side named), one Restyle of its class instead of one set per component."""
    family = named_value(template.style_names, clause)
    material = named_value(template.material_names, clause)
    wanted = _value_words(clause)
    if family is None and material is None and nearest is not None and wanted:
        style_guess, style_score = nearest(wanted, template.styles)
        material_guess, material_score = nearest(wanted, template.materials)
        if max(style_score, material_score) >= SIMILARITY_FLOOR:
            if style_score >= material_score:
                family = style_guess
            else:
                material = material_guess
    named: tuple[tuple[VariantKey, str | None], ...] = (("style", family), ("material", material))
    chosen = [(key, value) for key, value in named if value is not None]
    if whole:
        return [Restyle(category=category, key=key, value=value) for key, value in chosen]
    return [SetVariant(target=comp.id, key=key, value=value) for comp in components for key, value in chosen]


def _value_words(clause: str) -> str:
    """What the clause says about the look, with the verbs and the words naming which
    components left out: "switch the upper windows to dark metal" -> "dark metal"."""
    named = {w for w, _ in category_words(clause)}
    words = [
        w
        for w in re.findall(r"[a-z]+", clause.lower())
        if w not in FILLER and w not in INSTRUCTION_WORDS and w not in named and w not in SIDE_WORDS
    ]
    return " ".join(words)


def _walls_on_side(layout: RuleLayout, clause: str) -> list[Component]:
    side, centre = read_phrase(clause).side, footprint_centre(layout)
    return [
        c for c in layout.components if c.category == "wall" and (side is None or component_side(c, centre) == side)
    ]


def _free_spot(
    wall: Component, size: tuple[float, float], category: str, layout: RuleLayout, v: float
) -> tuple[float, float] | None:
    along = 1 - wall_normal_axis(Box(category="wall", center=wall.center_m, size=wall.size_m))
    lo = wall.center_m[along] - wall.size_m[along] / 2
    for u in FREE_SPOTS:
        centre = list(wall.center_m)
        centre[along] = lo + u * wall.size_m[along]
        centre[2] = wall.center_m[2] - wall.size_m[2] / 2 + v * wall.size_m[2]
        extent = list(wall.size_m)
        extent[along], extent[2] = size
        box = Box(category=category, center=vec3(centre), size=vec3(extent))
        siblings = [c for c in layout.children(wall.id) if c.category in OPENINGS]
        if all(overlap_volume(box, Box(category=c.category, center=c.center_m, size=c.size_m)) == 0 for c in siblings):
            return u, v
    return None


def _add_op(clause: str, category: str, walls: list[Component], layout: RuleLayout) -> EditOp | str:
    if not walls:
        return "no wall matches it"
    template = templates()[category]
    same = [c.style.family for c in layout.components if c.category == category and c.style]
    family = named_value(template.style_names, clause) or (
        max(sorted(set(same)), key=same.count) if same else template.style_names[0]
    )
    width, _, height = load_library().style(category, family).size_ratio
    wall = max(walls, key=lambda w: (max(w.size_m[:2]), w.id))
    storey_m = storey_height(layout)
    bottom = wall.center_m[2] - wall.size_m[2] / 2
    # Doors stand on the ground; windows sit mid-storey, on the storey the clause names (else the ground one).
    zone = read_phrase(clause).zone
    base = storey_m if zone == "upper" else 0.0
    sill = base if category == "door" else base + max(0.0, (storey_m - height) / 2)
    v = float(np.clip((sill + height / 2 - bottom) / wall.size_m[2], 0.0, 1.0))
    spot = _free_spot(wall, (width, height), category, layout, v)
    if spot is None:
        return f"no free spot for a {category} on {wall.id}"
    return Add(category=category, on=wall.id, uv=spot, size=(width, height))


def parse_instruction(text: str, layout: RuleLayout, nearest: Nearest | None = None) -> Instruction:
    result = Instruction()
    # "regenerate the doors and windows", "remove the chimney and the pipes": a bare clause (no
    # verb, no look) carries the previous clause's regenerate or remove on.
    carried: str | None = None
    for clause in (c.strip() for c in CLAUSES.split(text)):
        if not clause:
            continue
        categories, components = _matching(layout, clause)
        if not categories:
            result.unmapped.append(f"'{clause}': names no component category, storey or side")
            continue
        bare = not (REMOVE.search(clause) or ADD.search(clause) or REGENERATE.search(clause) or _value_words(clause))
        if REGENERATE.search(clause) and not ADD_VERB.search(clause):
            carried = "regenerate"
        elif REMOVE.search(clause):
            carried = "remove"
        elif not bare:
            carried = None
        if carried == "regenerate":
            named = [c for c in categories if c in REGENERABLE]
            if not named:
                result.unmapped.append(f"'{clause}': only {', '.join(REGENERABLE)} can be regenerated")
            result.regenerate.extend(c for c in named if c not in result.regenerate)
            continue
        if ADD.search(clause):
            category = next((c for c in categories if c != "wall"), "wall")
            if category in OPENINGS:
                made = _add_op(clause, category, _walls_on_side(layout, clause), layout)
            else:
                made = f"adding a {category} in words is not supported; use --add"
            if isinstance(made, str):
                result.unmapped.append(f"'{clause}': {made}")
            else:
                result.ops.append(made)
            continue
        if not components:
            result.unmapped.append(f"'{clause}': no {' or '.join(categories)} matches it in this building")
            continue
        if carried == "remove":
            result.ops.extend(Remove(target=c.id) for c in components)
            continue
        before = len(result.ops)
        phrase = read_phrase(clause)
        whole = phrase.zone is None and phrase.side is None
        for category in categories:
            members = [c for c in components if c.category == category]
            if members:
                result.ops.extend(_set_ops(clause, category, members, whole, templates()[category], nearest))
        if len(result.ops) == before:
            result.unmapped.append(f"'{clause}': names no {' or '.join(categories)} style or material")
    return result
