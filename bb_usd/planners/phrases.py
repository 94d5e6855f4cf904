"""Splitting a prompt or an edit instruction into phrases, and reading what each phrase is about.

A phrase is a clause of the text ("metal window frames", "brick above") with the categories it
names and the part of the building it is limited to: the ground storey, the storeys above it,
or one side. The embedding planner styles each component from the most specific phrase that
covers it; the edit parser uses the same reading to find which components an instruction means.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from bb_usd.layout import CATEGORIES, Box, Component, RuleLayout, canonical_category
from bb_usd.rules import wall_normal_axis

Zone = str  # "ground" | "upper"
Side = str  # "+x" | "-x" | "+y" | "-y"

SPLIT = re.compile(r"[,;.|:!?]|\b(?:and|with|but|while|whereas|then)\b", re.IGNORECASE)
ZONE_PATTERNS: dict[Zone, re.Pattern[str]] = {
    "ground": re.compile(
        r"\bground[- ]?(?:floor|storey|story|level)s?\b|\bstreet[- ]level\b|"
        r"\bshop[- ]?fronts?\b|\bat the base\b|\bdownstairs\b",
        re.IGNORECASE,
    ),
    "upper": re.compile(
        r"\babove\b|\bupper (?:floors?|storeys?|stories|levels?)\b|\bupstairs\b|"
        r"\btop (?:floors?|storeys?)\b|\bhigher (?:floors?|storeys?)\b",
        re.IGNORECASE,
    ),
}
# Sides in the building's frame: +y is the front (the grammar puts the entrance there).
SIDE_WORDS: dict[str, Side] = {
    "east": "+x",
    "west": "-x",
    "north": "+y",
    "south": "-y",
    "right": "+x",
    "left": "-x",
    "back": "+y",
    "rear": "+y",
    "front": "-y",
    "street": "-y",
}
# Words naming a category that canonical_category does not know; "floor" is left out because
# "ground floor" and "two floors" almost always mean storeys, not slabs.
EXTRA_NOUNS: dict[str, str] = {
    "facades": "wall",
    "cladding": "wall",
    "walls": "wall",
    "entrance": "door",
    "entrances": "door",
    "doorway": "door",
    "doorways": "door",
    "glazing": "window",
    "roofing": "roof",
    "columns": "pillar",
    "colonnade": "pillar",
    "steps": "stair",
    "canopies": "awning",
    "gutters": "pipe",
    "downpipes": "pipe",
    "balustrade": "railing",
    "balustrades": "railing",
    "oculus": "window",
}
NOT_CATEGORY_WORDS = frozenset({"floor", "floors", "ground", "base", "platform", "slab"})


def category_words(text: str) -> list[tuple[str, str]]:
    """(word, category) for every word of `text` that names a category, in order."""
    found = []
    for word in re.findall(r"[a-z]+", text.lower()):
        if word in NOT_CATEGORY_WORDS:
            continue
        category = EXTRA_NOUNS.get(word)
        if category is None:
            try:
                category = canonical_category(word)
            except ValueError:
                continue
        found.append((word, category))
    return found


@dataclass(frozen=True)
class Phrase:
    text: str
    categories: frozenset[str]
    zone: Zone | None
    side: Side | None

    def covers(self, category: str, zone: Zone | None, side: Side | None) -> bool:
        """Whether this phrase speaks about a component of `category` in `zone` on `side`
        (zone None: the component spans storeys, so only a phrase without a zone covers it)."""
        if self.categories and category not in self.categories:
            return False
        if self.zone is not None and self.zone != zone:
            return False
        return self.side is None or self.side == side

    @property
    def specificity(self) -> int:
        return 4 * bool(self.categories) + 2 * (self.zone is not None) + (self.side is not None)


def read_phrase(text: str) -> Phrase:
    zone = next((z for z, pattern in ZONE_PATTERNS.items() if pattern.search(text)), None)
    side = next((SIDE_WORDS[w] for w in re.findall(r"[a-z]+", text.lower()) if w in SIDE_WORDS), None)
    categories = frozenset(c for _, c in category_words(text) if c in CATEGORIES)
    return Phrase(text=" ".join(text.split()), categories=categories, zone=zone, side=side)


def split_phrases(text: str) -> list[Phrase]:
    """The clauses of `text`, in order, empty ones dropped."""
    return [read_phrase(part) for part in SPLIT.split(text) if part and part.strip()]


FILLER = frozenset(
    "a an the of its their some one two three four five six many several small large big "
    "little few is are has have".split()
)


def has_content(phrase: Phrase) -> bool:
    """Whether the phrase says more than which category or part it is about ("bay windows" does,
    "a chimney" and "two balconies" do not)."""
    named = {w for w, _ in category_words(phrase.text)}
    words = [w for w in re.findall(r"[a-z]+", phrase.text.lower()) if w not in FILLER and w not in named]
    return bool(words)


def named_value(names: tuple[str, ...], text: str) -> str | None:
    """The allowed value the text names outright ("red brick" names brick_red, "slate" names
    slate); the longest name wins, then library order."""
    words = {w.removesuffix("s") for w in re.findall(r"[a-z]+", text.lower())}
    named = [n for n in names if {part.removesuffix("s") for part in n.split("_")} <= words]
    return max(named, key=lambda n: (len(n.split("_")), -names.index(n)), default=None)


# --- Where a component is ----------------------------------------------------------------------


def storey_zone(comp: Component, storey_m: float) -> Zone | None:
    """'ground' for a component within the ground storey, 'upper' above it, None if it spans."""
    bottom = comp.center_m[2] - comp.size_m[2] / 2
    top = comp.center_m[2] + comp.size_m[2] / 2
    if top <= storey_m * 1.1:
        return "ground"
    if bottom >= storey_m * 0.9:
        return "upper"
    return None


def component_side(comp: Component, centre: np.ndarray) -> Side | None:
    """The side a component looks out of: its attachment face, or for a wall the side of the
    building it stands on."""
    if comp.attachment is not None and comp.attachment.face in ("+x", "-x", "+y", "-y"):
        return comp.attachment.face
    if comp.category == "wall":
        axis = wall_normal_axis(Box(category="wall", center=comp.center_m, size=comp.size_m))
        return ("+" if comp.center_m[axis] >= centre[axis] else "-") + "xy"[axis]
    return None


def footprint_centre(layout: RuleLayout) -> np.ndarray:
    lo = np.min([np.asarray(c.center_m) - np.asarray(c.size_m) / 2 for c in layout.components], axis=0)
    hi = np.max([np.asarray(c.center_m) + np.asarray(c.size_m) / 2 for c in layout.components], axis=0)
    return (lo + hi) / 2


def storey_height(layout: RuleLayout) -> float:
    walls = [c for c in layout.components if c.category == "wall"] or layout.components
    top = max(c.center_m[2] + c.size_m[2] / 2 for c in walls)
    return top / (layout.storeys or 1)
