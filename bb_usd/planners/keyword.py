"""The simple offline default planner: word overlap between the prompt and the asset library.

One palette per building: every component of a category gets the same style and material, so
the result is coherent even when the prompt says little. Styles are scored by how many prompt
words (plus tags implied by the building's function) appear in a style's name, tags and
description; ties go to the library's first style. A roof kind or wall material stated in the
prompt is taken as said.
"""

from __future__ import annotations

import re

from bb_usd.asset_library import AssetLibrary, AssetStyle, load_library
from bb_usd.layout import RuleLayout, Style
from bb_usd.prompt import PromptAttributes, parse_prompt

FUNCTION_TAGS: dict[str, tuple[str, ...]] = {
    "house": ("residential", "traditional"),
    "villa": ("residential", "villa"),
    "townhouse": ("residential", "traditional"),
    "apartment": ("residential", "apartment", "modern"),
    "office": ("modern", "office", "glass"),
    "shop": ("shop", "modern"),
    "warehouse": ("industrial",),
    "church": ("church", "classical"),
    "temple": ("church", "classical"),
    "school": ("civic", "school"),
    "pavilion": ("pavilion", "classical"),
}
STOPWORDS = frozenset("a an the of and with for on in to or at its by".split())


def _words(text: str) -> set[str]:
    return {w for w in re.findall(r"[a-z]+", text.lower()) if w not in STOPWORDS}


class KeywordPlanner:
    name = "keyword"

    def __init__(self, library: AssetLibrary | None = None):
        self.library = library or load_library()

    def _cues(self, prompt: str, attrs: PromptAttributes) -> set[str]:
        cues = _words(prompt)
        if attrs.function:
            cues.update(FUNCTION_TAGS.get(attrs.function, ()))
        return cues

    def _choose_style(self, category: str, cues: set[str], attrs: PromptAttributes) -> tuple[AssetStyle, str]:
        styles = self.library.styles(category)
        if category == "roof" and attrs.roof:
            stated = [s for s in styles if s.name == attrs.roof]
            if stated:
                return stated[0], f"the prompt asks for a {attrs.roof} roof"

        def score(style: AssetStyle) -> int:
            vocabulary = set(style.name.split("_")) | set(style.tags) | _words(style.description)
            return len(cues & vocabulary)

        best = max(styles, key=lambda s: (score(s), -styles.index(s)))
        matched = sorted(cues & (set(best.name.split("_")) | set(best.tags) | _words(best.description)))
        if not matched:
            return best, "no cue in the prompt; the library's first style"
        return best, "matches " + ", ".join(f"'{w}'" for w in matched)

    def _choose_material(self, category: str, style: AssetStyle, cues: set[str],
                         attrs: PromptAttributes) -> tuple[str, str]:
        if category == "wall" and attrs.wall_material in style.materials:
            return attrs.wall_material, f"the prompt states {attrs.wall_material.replace('_', ' ')} walls"
        for material in style.materials:
            if set(material.split("_")) <= cues:
                return material, f"the prompt mentions {material.replace('_', ' ')}"
        return style.default_material, "the style's default material"

    def plan(self, prompt: str, layout: RuleLayout) -> RuleLayout:
        attrs = parse_prompt(prompt)
        cues = self._cues(prompt, attrs)
        palette: dict[str, tuple[AssetStyle, Style]] = {}
        for category in dict.fromkeys(c.category for c in layout.components):
            style, why_style = self._choose_style(category, cues, attrs)
            material, why_material = self._choose_material(category, style, cues, attrs)
            palette[category] = (style, Style(family=style.name, material=material, source=self.name,
                                              rationale=f"{style.name}: {why_style}; {material}: {why_material}"))
        components = [
            c.model_copy(update={"style": palette[c.category][1],
                                 "subcomponents": list(palette[c.category][0].subcomponents)})
            for c in layout.components
        ]
        return layout.model_copy(update={"components": components})
