"""Attributes a building prompt can state, and a keyword parser that reads them.

The parser is deliberately simple (regular expressions over a lower-cased prompt), but it reads
back every description the Blocks grammar writes (a test checks that round trip over many
buildings), and it reads the usual ways people say the same thing: digits or words ("3 storey",
"three-storey", "five stories", "two-floor"), synonyms ("pitched roof" -> gable, "flat-roofed",
"domed", "skyscraper" -> office, "block of flats" -> apartment), negations ("no balconies",
"without a chimney"); "a balcony on each floor" and "with balconies" state no count, only that
balconies are wanted (`wants_balconies`).

An attribute the prompt does not state stays None; the grammar then samples it.

The vocabularies below (functions, regions, footprints, roof kinds, wall materials) are shared
with the grammar in `bb_usd.dataset`, which builds exactly these.
"""

from __future__ import annotations

import re
from typing import Literal, TypeVar, get_args

from pydantic import BaseModel, ConfigDict, Field

Function = Literal[
    "house", "villa", "townhouse", "apartment", "office", "shop", "warehouse", "church", "pavilion", "school"
]
Region = Literal["north_european", "mediterranean", "classical", "modern", "industrial", "victorian", "colonial"]
Footprint = Literal["rect", "L", "U", "T", "courtyard", "setback"]
RoofKind = Literal["flat", "gable", "hip", "shed", "pyramid", "mansard", "dome"]
WallMaterial = Literal["brick_red", "brick_yellow", "stone", "concrete", "stucco", "timber", "glass", "metal_panel"]
T = TypeVar("T")  # a phrase table's value type: one of the Literals above

FUNCTIONS: tuple[str, ...] = get_args(Function)
REGIONS: tuple[str, ...] = get_args(Region)
FOOTPRINTS: tuple[str, ...] = get_args(Footprint)
ROOF_KINDS: tuple[str, ...] = get_args(RoofKind)
WALL_MATERIALS: tuple[str, ...] = get_args(WallMaterial)


class PromptAttributes(BaseModel):
    """What a prompt states about a building. None means "not stated"."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    function: Function | None = None
    region: Region | None = None
    footprint: Footprint | None = None
    storeys: int | None = Field(default=None, ge=1)
    roof: RoofKind | None = None
    wall_material: WallMaterial | None = None
    balconies: int | None = Field(default=None, ge=0)
    # "with balconies", "balconies on every floor": balconies asked for with no count (`balconies`
    # stays None); the verifier holds a layout to having some.
    wants_balconies: bool | None = None
    chimneys: int | None = Field(default=None, ge=0)
    has_porch: bool | None = None
    has_stair: bool | None = None

    def stated(self) -> dict[str, object]:
        """Only the attributes that are stated (not None)."""
        return self.model_dump(exclude_none=True)


# --- numbers ------------------------------------------------------------------------------------

NUMBER_WORDS: dict[str, int] = {
    "one": 1,
    "two": 2,
    "three": 3,
    "four": 4,
    "five": 5,
    "six": 6,
    "seven": 7,
    "eight": 8,
    "nine": 9,
    "ten": 10,
    "eleven": 11,
    "twelve": 12,
    "thirteen": 13,
    "fourteen": 14,
    "fifteen": 15,
    "sixteen": 16,
    "seventeen": 17,
    "eighteen": 18,
    "nineteen": 19,
    "twenty": 20,
}
# Longest first, so "seventeen" is not read as "seven".
_NUMBER = r"(?:\d{1,3}|" + "|".join(sorted(NUMBER_WORDS, key=len, reverse=True)) + r")"
_STOREY_UNIT = r"(?:storeys|storey|stories|story|storied|storeyed|floors|floor|levels|level)"

# Words that end a run of adjectives between a count and its noun ("two small balconies" is
# fine, "three storeys with balconies" must not read as three balconies).
_STOP_WORDS = (
    "a|an|the|no|and|or|with|without|of|on|in|at|to|by|has|have|is|are|its|it|"
    "single|pair|twin|any|" + _STOREY_UNIT[3:-1] + "|" + "|".join(NUMBER_WORDS)
)
_ADJECTIVE = rf"(?!(?:{_STOP_WORDS})\b)[a-z]+(?:-[a-z]+)*"


def _number_value(token: str) -> int:
    return int(token) if token.isdigit() else NUMBER_WORDS[token]


def _count_pattern(noun: str) -> re.Pattern[str]:
    """`<count> [up to two adjectives] <noun>`, where count is a number, a/an/single, twin or
    "a pair of" (2), or "no" (0); plus "without [a/any] [adjectives] <noun>" (0)."""
    count = rf"(?P<count>{_NUMBER}|a pair of|twin|single|an|a|no)"
    return re.compile(
        rf"\b(?:{count}|(?P<without>without)(?:\s+(?:a|an|any))?)\s+"
        rf"(?:{_ADJECTIVE}\s+){{0,2}}(?:{noun})\b"
    )


def _count_value(match: re.Match[str]) -> int:
    if match.group("without"):
        return 0
    token = match.group("count")
    if token in ("a", "an", "single"):
        return 1
    if token in ("a pair of", "twin"):
        return 2
    if token == "no":
        return 0
    return _number_value(token)


_STOREYS = re.compile(rf"\b(?P<n>{_NUMBER}|single)[\s-]*{_STOREY_UNIT}\b")
_BALCONIES = _count_pattern(r"balcony|balconies")
_BALCONY_WORD = re.compile(r"\bbalcon(?:y|ies)\b")
_CHIMNEYS = _count_pattern(r"chimneys|chimney")
# "a balcony on each floor", "balconies on every level" state balconies but no count the
# verifier could hold a layout to: read as "a balcony" they would ask for exactly one, and read
# as one per upper storey (the grammar puts none on the ground) they chose a five-storey block
# with four balconies and an open front over sound ones with fewer. So no count is stated.
_BALCONY_PER_STOREY = re.compile(
    rf"\bbalcon(?:y|ies)\s+(?:on|at|to|for)\s+(?:each|every|all(?:\s+the)?)\s+(?:upper\s+)?{_STOREY_UNIT}\b"
)


# A bungalow is one storey (the grammar names only its one-storey houses so); a count stated
# beside the word wins.
_BUNGALOW = re.compile(r"\bbungalows?\b")


def _parse_storeys(text: str) -> int | None:
    for match in _STOREYS.finditer(text):
        token = match.group("n")
        value = 1 if token == "single" else _number_value(token)
        if value >= 1:  # "0 floors" states nothing usable
            return value
    return 1 if _BUNGALOW.search(text) else None


def _parse_count(pattern: re.Pattern[str], text: str) -> int | None:
    match = pattern.search(text)
    return _count_value(match) if match else None


def _parse_balconies(text: str) -> int | None:
    return None if _BALCONY_PER_STOREY.search(text) else _parse_count(_BALCONIES, text)


def _wants_balconies(text: str, balconies: int | None) -> bool | None:
    """True when the text names balconies but states no count of them (`balconies`, parsed)."""
    return True if balconies is None and _BALCONY_WORD.search(text) else None


# --- keyword tables: (pattern, value), the earliest match in the text wins ------------------------


def _table(entries: list[tuple[str, T]]) -> list[tuple[re.Pattern[str], T]]:
    return [(re.compile(pattern), value) for pattern, value in entries]


# Compound names come first so that, at the same position, "apartment block" and "row house"
# win over "house"; across positions the earliest mention is the building's function.
_FUNCTION_TABLE: list[tuple[re.Pattern[str], Function]] = _table(
    [
        (r"\b(?:town[\s-]?houses?|row[\s-]?houses?|terrace[d]?[\s-]houses?)\b", "townhouse"),
        (r"\bschool[\s-]?houses?\b", "school"),
        (r"\b(?:apartments?|flats|tenements?|condominiums?|condos?)\b", "apartment"),
        (r"\bresidential\s+(?:block|building|tower)s?\b", "apartment"),
        (r"\b(?:offices?|skyscrapers?|headquarters)\b", "office"),
        (r"\b(?:shops?|stores?|boutiques?|bakery|retail)\b", "shop"),
        (r"\b(?:warehouses?|factory|factories|depots?|workshops?|mills?)\b", "warehouse"),
        (r"\b(?:churche?s?|chapels?|temples?|cathedrals?|basilicas?|shrines?)\b", "church"),
        (r"\b(?:pavilions?|gazebos?|kiosks?)\b", "pavilion"),
        (r"\b(?:schools?|academy|college|kindergarten)\b", "school"),
        (r"\b(?:villas?|mansions?)\b", "villa"),
        (r"\b(?:houses?|homes?|cottages?|bungalows?|farmhouses?|cabins?|dwellings?)\b", "house"),
    ]
)

_REGION_TABLE: list[tuple[re.Pattern[str], Region]] = _table(
    [
        (r"\b(?:north(?:ern)?[\s-]+european|nordic|scandinavian)\b", "north_european"),
        (r"\b(?:mediterranean|tuscan)\b", "mediterranean"),
        (r"\b(?:neo-?classical|classical|greek[\s-]+revival)\b", "classical"),
        (r"\b(?:modern|modernist|contemporary)\b", "modern"),
        (r"\bindustrial\b", "industrial"),
        (r"\bvictorian\b", "victorian"),
        (r"\bcolonial\b", "colonial"),
    ]
)

_FOOTPRINT_TABLE: list[tuple[re.Pattern[str], Footprint]] = _table(
    [
        (r"\bl[\s-]?(?:shaped|plan)\b", "L"),
        (r"\bu[\s-]?(?:shaped|plan)\b", "U"),
        (r"\bt[\s-]?(?:shaped|plan)\b", "T"),
        (r"\b(?:courtyard|quadrangle)\b", "courtyard"),
        (r"\b(?:set-?backs?|tiered|wedding-cake)\b", "setback"),
        (r"\bstepped\b(?![\s-]+(?:plinth|base|entrance|gable))", "setback"),
        (r"\b(?:rectangular|oblong)\b", "rect"),
    ]
)

_ROOF_TABLE: list[tuple[re.Pattern[str], RoofKind]] = _table(
    [
        (r"\bflat[\s-]+roof|\bflat-roofed\b", "flat"),
        (r"\bgable[ds]?\b", "gable"),
        (r"\bhip(?:ped)?[\s-]+roof|\bhip-roofed\b|\bhipped\b", "hip"),
        (r"\bshed[\s-]+roof|\bshed-roofed\b|\bmono-?pitch(?:ed)?\b|\blean-to\b|\bskillion\b", "shed"),
        (r"\bpyramid(?:al)?\b|\btent(?:ed)?[\s-]+roof", "pyramid"),
        (r"\bmansard\b", "mansard"),
        (r"\bdomed?\b|\bcupola\b", "dome"),
    ]
)
_PITCHED = re.compile(r"\bpitched\b")  # a generic pitched roof reads as gable

# Ordered so that "yellow brick" wins over plain "brick" at the same position.
_MATERIAL_TABLE: list[tuple[re.Pattern[str], WallMaterial]] = _table(
    [
        (r"\b(?:yellow|buff)[\s-]+brick(?:work|s)?\b", "brick_yellow"),
        (r"\b(?:red[\s-]+)?brick(?:work|s|-built)?\b", "brick_red"),
        (r"\b(?:stone|limestone|sandstone|granite)(?:-built)?\b", "stone"),
        (r"\bconcrete\b", "concrete"),
        (r"\b(?:stucco|rendered|plastered|whitewashed)\b", "stucco"),
        # A colour of walls is render's: the library's white and cream walls are stucco, and so are
        # a white house's ("a narrow white lighthouse keeper's cottage").
        (
            r"\b(?:white|cream)(?:[\s-]+(?:painted|washed))?[\s-]+walls?\b|\b(?:white|cream)-walled\b"
            r"|\b(?:white|cream)[\s-]+(?:[\w']+[\s-]+){0,3}?(?:house|cottage|villa|bungalow|farmhouse|townhouse|"
            r"chapel|church|home)s?\b",
            "stucco",
        ),
        (r"\b(?:timber|wooden|wood)(?:-clad)?\b", "timber"),
        (
            r"\bmetal[\s-]+(?:clad|panel|panels|panelled|sheet)\b|\bcorrugated\b|\b(?:steel|aluminium)-clad\b",
            "metal_panel",
        ),
        (r"\b(?:glass|glazed|curtain[\s-]+wall(?:s|ed)?)\b", "glass"),
        (r"\bmetal\b", "metal_panel"),
    ]
)
# A material word followed closely by one of these nouns describes that component, not the walls
# ("glass railings", "a copper dome", "stone steps", "two brick chimneys").
_NOT_WALL = re.compile(
    r"(?:roofs?|roofed|doors?|doorway|windows?|frames?|framed|railings?|railed|balustrades?|"
    r"balcon(?:y|ies)|awnings?|canopy|canopies|steps|stairs?|staircase|stoop|plinth|base|"
    r"pillars?|columns?|colonnade|portico|porch|veranda|chimneys?|pipes?|domes?|domed|tiles?|"
    r"tiled|signs?|lamps?|floors?|deck|terraces?|shutters?|fence|gates?|dormers?)\b"
)

_PORCH = re.compile(r"\b(?:porch|porches|portico|veranda|verandah)\b")
_NO_PORCH = re.compile(
    rf"\b(?:no|without(?:\s+(?:a|an|any))?)\s+(?:{_ADJECTIVE}\s+){{0,2}}"
    r"(?:porch|porches|portico|veranda|verandah)\b"
)
_STAIR = re.compile(r"\b(?:steps|stairs?|staircase|stoop)\b(?![\s-]+(?:back|up|down))")
_NO_STAIR = re.compile(
    rf"\b(?:no|without(?:\s+(?:a|an|any))?)\s+(?:{_ADJECTIVE}\s+){{0,2}}"
    r"(?:steps|stairs?|staircase|stoop)\b"
)


def _earliest(table: list[tuple[re.Pattern[str], T]], text: str) -> T | None:
    best: tuple[int, int, T] | None = None
    for order, (pattern, value) in enumerate(table):
        match = pattern.search(text)
        if match and (best is None or match.start() < best[0]):
            best = (match.start(), order, value)
    return best[2] if best else None


def _parse_roof(text: str) -> RoofKind | None:
    kind = _earliest(_ROOF_TABLE, text)
    if kind is None and _PITCHED.search(text):
        return "gable"
    return kind


def _parse_wall_material(text: str) -> WallMaterial | None:
    candidates: list[tuple[int, int, WallMaterial]] = []
    for order, (pattern, value) in enumerate(_MATERIAL_TABLE):
        for match in pattern.finditer(text):
            following = text[match.end() :].split()[:2]
            if any(_NOT_WALL.match(word.strip(",.;:!?")) for word in following):
                continue
            candidates.append((match.start(), order, value))
            break
    return min(candidates)[2] if candidates else None


def _parse_flag(yes: re.Pattern[str], no: re.Pattern[str], text: str) -> bool | None:
    if no.search(text):
        return False
    if yes.search(text):
        return True
    return None


def parse_prompt(text: str) -> PromptAttributes:
    """Read the attributes a prompt states. Never raises on odd text: it states less."""
    lowered = " ".join(str(text).lower().replace("\u2011", "-").replace("\u2013", "-").split())
    balconies = _parse_balconies(lowered)
    return PromptAttributes(
        function=_earliest(_FUNCTION_TABLE, lowered),
        region=_earliest(_REGION_TABLE, lowered),
        footprint=_earliest(_FOOTPRINT_TABLE, lowered),
        storeys=_parse_storeys(lowered),
        roof=_parse_roof(lowered),
        wall_material=_parse_wall_material(lowered),
        balconies=balconies,
        wants_balconies=_wants_balconies(lowered, balconies),
        chimneys=_parse_count(_CHIMNEYS, lowered),
        has_porch=_parse_flag(_PORCH, _NO_PORCH, lowered),
        has_stair=_parse_flag(_STAIR, _NO_STAIR, lowered),
    )
