"""The `embedding` planner, the offline default: MiniLM zero-shot over the templates' descriptions.

For every component it picks the phrase of the prompt that speaks most specifically about it
(bb_usd.planners.phrases: a phrase naming its category beats one naming only its storey, which
beats the building-wide phrases), embeds it with MiniLM-L6 and takes the allowed style and
material whose descriptions lie nearest (cosine similarity). Around that zero-shot core:

- What the prompt states outright is taken as said: a value named in the phrase ("a slate hip
  roof", "arched windows"), or a roof kind or wall material the prompt parser (bb_usd.prompt)
  reads ("hip-roofed", "clad in buff brick").
- One palette per building: the choice is made once per (category, storey zone, phrase), so all
  upper-storey windows match unless the prompt separates them ("glass ground floor, brick
  above" gives the ground-storey walls glass and the upper ones brick).
- Materials lean to the chosen style's own default (MATERIAL_DEFAULT_BONUS) and, for the other
  categories, to the walls' material (PALETTE_BONUS) when no phrase says otherwise.

It is deterministic: no sampling, ties broken by library order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bb_usd.assets.templates import Template, Value, templates
from bb_usd.layout import Component, RuleLayout, Style
from bb_usd.planners.instructions import Instruction, parse_instruction
from bb_usd.planners.phrases import (
    Phrase,
    Side,
    Zone,
    component_side,
    footprint_centre,
    has_content,
    named_value,
    split_phrases,
    storey_height,
    storey_zone,
)
from bb_usd.prompt import parse_prompt

# A material the text does not name or clearly describe is the chosen style's own default: the
# bonus was tuned on val (`bb-usd eval --planner embedding --split val --limit 100`; material
# accuracy 0.472, 0.506, 0.515, 0.521, 0.525 at 0.08, 0.15, 0.25, 0.35, 0.5). The palette bonus
# (other categories lean to the walls' material) moved val accuracy by < 0.001 either way; it
# stays for what a user sees: brick walls get a brick chimney.
MATERIAL_DEFAULT_BONUS = 0.5
PALETTE_BONUS = 0.05
# A building-wide phrase still counts, at this weight, when a more specific one chose.
GLOBAL_WEIGHT = 0.5
ROOF_LEVEL = frozenset({"roof", "chimney"})
FACADE = frozenset({"wall", "window", "door"})


# Sentence vectors by text, for the whole process: the encoder is one per process and
# deterministic, and re-encoding the library's descriptions for every building cost a second.
_VECTORS: dict[str, np.ndarray] = {}


@dataclass(frozen=True)
class _Query:
    phrase: Phrase | None  # None: the building-wide text
    text: str


def _attachment_depth(layout: RuleLayout, comp: Component) -> int:
    """How many attachments lead from `comp` to a box attached to nothing (the layout has no cycles)."""
    depth = 0
    while comp.attachment is not None:
        comp, depth = layout.component(comp.attachment.target), depth + 1
    return depth


class EmbeddingPlanner:
    name = "embedding"

    def __init__(self, vocabulary: dict[str, Template] | None = None):
        from bb_usd.model.text import text_encoder

        self.encoder = text_encoder()
        self.templates = vocabulary or templates()

    def _embed(self, texts: list[str]) -> np.ndarray:
        missing = [t for t in dict.fromkeys(texts) if t not in _VECTORS]
        if missing:
            _VECTORS.update(zip(missing, self.encoder.sentence_embeddings(missing)))
        return np.stack([_VECTORS[t] for t in texts])

    def _similarities(self, query: str, candidates: list[str]) -> np.ndarray:
        vectors = self._embed([query, *candidates])
        return vectors[1:] @ vectors[0]

    def _score(self, query: _Query, general: str, candidates: list[str]) -> np.ndarray:
        scores = self._similarities(query.text, candidates)
        if query.phrase is not None and query.text != general:
            scores = scores + GLOBAL_WEIGHT * self._similarities(general, candidates)
        return scores

    def plan(self, prompt: str, layout: RuleLayout) -> RuleLayout:
        stated = parse_prompt(prompt)
        phrases = split_phrases(prompt)
        general_phrases = [p for p in phrases if not p.categories and p.zone is None and p.side is None]
        general = " ".join(p.text for p in general_phrases) or prompt or "a building"
        storey_m = storey_height(layout)
        centre = footprint_centre(layout)

        choices: dict[tuple, Style] = {}
        wall_materials: list[str] = []
        # Walls first, as the other categories lean to the walls' material; and a host before
        # what it carries, which must stand on the host's style (a dormer on a pitched roof).
        ordered = sorted(layout.components, key=lambda c: (c.category != "wall", _attachment_depth(layout, c)))
        styled: dict[str, Component] = {}
        for comp in ordered:
            template = self.templates[comp.category]
            zone = None if comp.category in ROOF_LEVEL else storey_zone(comp, storey_m)
            query = _query_for(comp.category, zone, component_side(comp, centre), phrases, general)
            host_category = layout.host_category(comp)
            host = styled.get(comp.attachment.target) if comp.attachment else None
            host_style = None
            if host is not None:
                assert host.style is not None  # styled holds only components already given their style
                host_style = host.style.family
            key = (comp.category, query.text, host_category, host_style)
            if key not in choices:
                choices[key] = self._choose(
                    template, template.styles_on(host_category, host_style), query, general, stated, wall_materials
                )
                if comp.category == "wall":
                    wall_materials.append(choices[key].material)
            style = choices[key]
            styled[comp.id] = comp.model_copy(
                update={"style": style, "subcomponents": list(template.subcomponents[style.family])}
            )
        return layout.model_copy(update={"components": [styled[c.id] for c in layout.components]})

    def instruct(self, instruction: str, layout: RuleLayout) -> Instruction:
        """An edit instruction as operations (bb_usd.planners.instructions), with MiniLM as the
        fallback for a value the clause does not name outright."""

        def nearest(query: str, values: tuple[Value, ...]) -> tuple[str, float]:
            scores = self._similarities(query, [v.text for v in values])
            best = int(np.argmax(scores))
            return values[best].name, float(scores[best])

        return parse_instruction(instruction, layout, nearest)

    def _choose(
        self,
        template: Template,
        styles: tuple[Value, ...],
        query: _Query,
        general: str,
        stated,
        wall_materials: list[str],
    ) -> Style:
        """The style (of `styles`, those that stand on the component's host) and material."""
        category = template.category
        about = f"'{query.text}'"
        names = tuple(v.name for v in styles)
        named_style = named_value(names, query.text)
        if category == "roof" and stated.roof in names:
            family, why_family = stated.roof, f"the prompt asks for a {stated.roof} roof"
        elif named_style:
            family, why_family = named_style, f"named in {about}"
        else:
            styles = tuple(v for v in styles if v.name not in template.by_name_only) or styles
            scores = self._score(query, general, [v.text for v in styles])
            best = int(np.argmax(scores))
            family = styles[best].name
            why_family = f"nearest description to {about} (score {scores[best]:.2f})"

        allowed = template.style_materials[family]
        named_material = named_value(allowed, query.text)
        if named_material:
            material, why_material = named_material, f"named in {about}"
        elif category == "wall" and stated.wall_material in allowed and not (query.phrase and query.phrase.zone):
            material, why_material = (
                stated.wall_material,
                f"the prompt states {stated.wall_material.replace('_', ' ')} walls",
            )
        else:
            texts = [self._material_description(template, m) for m in allowed]
            scores = self._score(query, general, texts)
            scores = scores + MATERIAL_DEFAULT_BONUS * np.array(
                [m == template.style_default_material[family] for m in allowed]
            )
            palette = wall_materials[0] if wall_materials and category != "wall" else None
            scores = scores + PALETTE_BONUS * np.array([m == palette for m in allowed])
            best = int(np.argmax(scores))
            material = allowed[best]
            why_material = f"nearest to {about} (score {scores[best]:.2f})"
        return Style(
            family=family,
            material=material,
            source=self.name,
            rationale=f"{family}: {why_family}; {material}: {why_material}",
        )

    @staticmethod
    def _material_description(template: Template, material: str) -> str:
        return next(v.description for v in template.materials if v.name == material)


def _query_for(category: str, zone: Zone | None, side: Side | None, phrases: list[Phrase], general: str) -> _Query:
    """The most specific phrase that covers the component; an uncategorised phrase limited to a
    storey or side speaks about that part's facade ("a glass ground floor": its walls, windows
    and doors); else the building-wide text. A phrase that only names the category ("a chimney")
    says nothing about its style, so it is passed over."""
    covering = [
        p
        for p in phrases
        if (p.categories or category in FACADE)
        and (p.categories or p.zone or p.side)
        and p.covers(category, zone, side)
        and has_content(p)
    ]
    if not covering:
        return _Query(None, general)
    best = max(covering, key=lambda p: (p.specificity, -phrases.index(p)))
    return _Query(best, best.text)
