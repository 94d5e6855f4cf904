"""Text descriptions of grammar buildings, with the attributes each one states.

Several templates (noun phrase, sentence, "this ... has ...", keyword list, short caption,
inverted order) take synonyms, digits or words, and optional clauses, so the texts vary the
way people's prompts do. Each description keeps `stated`: exactly the attributes its text
states (storeys, roof kind, balconies, chimneys, function, wall material, region, footprint,
porch, entrance steps). All of these are measurable from the boxes (see measure.py), and
`parse_prompt(text) == stated` holds for every description (a test checks it).

Why one file past 450 lines: the phrase tables and the templates that use them must change
together (a synonym added to one template's table is a word the parser has to read), so they
stay side by side.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict

from bb_usd.dataset.spec import BuildingSpec
from bb_usd.prompt import NUMBER_WORDS, PromptAttributes

_WORDS = {v: k for k, v in NUMBER_WORDS.items()}


class Description(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    text: str
    stated: PromptAttributes


def _choice(rng: np.random.Generator, options: list) -> object:
    return options[int(rng.integers(len(options)))]


def _number(rng: np.random.Generator, n: int) -> str:
    return _WORDS[n] if n in _WORDS and rng.random() < 0.6 else str(n)


def _article(phrase: str) -> str:
    word = phrase.split()[0].lower() if phrase else ""
    vowel = word[:1] in tuple("aeio") or (word[:1] == "u" and not word.startswith(("u-", "uni")))
    if word.startswith(("8", "11", "18", "l-")) or word in ("l",):
        vowel = True
    if word.startswith("one"):
        vowel = False
    return "an" if vowel else "a"


def _join(items: list[str]) -> str:
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


# --- vocabulary ---------------------------------------------------------------------------------

_FUNCTION_NOUNS: dict[str, list[str]] = {
    "house": ["house", "family house", "detached house", "home"],
    "villa": ["villa", "country villa", "villa"],
    "townhouse": ["townhouse", "town house", "row house", "terraced house"],
    "apartment": ["apartment block", "apartment building", "block of flats", "residential block"],
    "office": ["office building", "office block", "office"],
    "shop": ["shop", "store", "corner shop", "retail building"],
    "warehouse": ["warehouse", "factory", "depot", "workshop"],
    "church": ["church", "chapel"],
    "pavilion": ["pavilion", "garden pavilion", "park pavilion"],
    "school": ["school", "school building", "primary school"],
}

_REGION_ADJECTIVES: dict[str, list[str]] = {
    "north_european": ["North European", "Nordic", "Scandinavian"],
    "mediterranean": ["Mediterranean", "Tuscan"],
    "classical": ["classical", "neoclassical"],
    "modern": ["modern", "contemporary", "modernist"],
    "industrial": ["industrial", "industrial-style"],
    "victorian": ["Victorian"],
    "colonial": ["colonial", "colonial-style"],
}

_MATERIAL_ADJECTIVES: dict[str, list[str]] = {
    "brick_red": ["red brick", "red-brick"],
    "brick_yellow": ["yellow brick", "yellow-brick", "buff brick"],
    "stone": ["stone", "stone-built", "limestone", "sandstone"],
    "concrete": ["concrete", "exposed-concrete"],
    "stucco": ["stucco", "rendered", "whitewashed"],
    "timber": ["timber", "wooden", "timber-clad"],
    "glass": ["glass", "glass-clad", "glazed"],
    "metal_panel": ["metal-clad", "corrugated-metal", "metal-panelled"],
}
# Nouns for "with ... walls", "its walls are ...", "clad in ...".
_MATERIAL_NOUNS: dict[str, list[str]] = {
    "brick_red": ["red brick", "red brickwork"],
    "brick_yellow": ["yellow brick", "buff brick"],
    "stone": ["stone", "limestone", "sandstone"],
    "concrete": ["concrete", "exposed concrete"],
    "stucco": ["stucco", "white stucco"],
    "timber": ["timber", "wood"],
    "glass": ["glass", "glass curtain walling"],
    "metal_panel": ["metal panels", "corrugated metal"],
}

_ROOF_ADJECTIVES: dict[str, list[str]] = {
    "flat": ["flat"],
    "gable": ["gable", "gabled", "pitched", "steep gabled"],
    "hip": ["hip", "hipped"],
    "shed": ["shed", "mono-pitch", "lean-to", "skillion"],
    "pyramid": ["pyramid", "pyramidal", "tented"],
    "mansard": ["mansard"],
    "dome": ["domed"],
}
_ROOFED: dict[str, list[str]] = {
    "flat": ["flat-roofed"],
    "gable": ["gable-roofed", "gabled"],
    "hip": ["hip-roofed", "hipped"],
    "shed": ["shed-roofed"],
    "pyramid": ["pyramid-roofed"],
    "mansard": ["mansard-roofed"],
    "dome": ["domed"],
}

_FOOTPRINT_ADJECTIVES: dict[str, list[str]] = {
    "rect": ["rectangular"],
    "L": ["L-shaped"],
    "U": ["U-shaped"],
    "T": ["T-shaped"],
    "courtyard": ["courtyard"],
    "setback": ["stepped", "tiered"],
}
_FOOTPRINT_CLAUSES: dict[str, list[str]] = {
    "rect": ["on a rectangular plan", "on a simple rectangular footprint"],
    "L": ["on an L-shaped plan", "laid out in an L-shaped plan"],
    "U": ["on a U-shaped plan", "wrapped in a U-shaped plan"],
    "T": ["on a T-shaped plan"],
    "courtyard": ["built around a courtyard", "around an inner courtyard"],
    "setback": ["with stepped setbacks", "rising in tiered setbacks"],
}

_CHIMNEY_ADJECTIVES = {"brick_red": "brick", "stone": "stone", "metal": "metal", "stucco": "rendered"}


# --- phrases, each returning (text, {attribute: value}) -------------------------------------------


class _Phrases:
    def __init__(self, spec: BuildingSpec, rng: np.random.Generator, chimney_material: str):
        self.spec, self.rng, self.chimney_material = spec, rng, chimney_material

    def pick(self, options: list) -> str:
        return _choice(self.rng, options)  # type: ignore[return-value]

    def function(self) -> tuple[str, dict]:
        spec = self.spec
        nouns = list(_FUNCTION_NOUNS[spec.function])
        if spec.function == "office" and spec.storeys >= 6:
            nouns += ["office tower", "office tower"] + (["skyscraper"] if spec.storeys >= 10 else [])
        if spec.function == "house" and spec.storeys <= 2:
            nouns.append("cottage")
        if spec.function == "house" and spec.storeys == 1:
            nouns.append("bungalow")
        if spec.function == "church" and spec.region == "classical":
            nouns.append("temple")
        if spec.function == "villa" and spec.storeys >= 2:
            nouns.append("mansion")
        if spec.function == "townhouse" and spec.units > 1:
            count = _number(self.rng, spec.units)
            nouns = [f"row of {count} townhouses", f"row of {count} terraced houses"]
        noun = self.pick(nouns)
        # A bungalow is a one-storey house, and the parser reads the word so.
        return noun, {"function": spec.function, **({"storeys": 1} if noun == "bungalow" else {})}

    def region(self) -> tuple[str, dict]:
        return self.pick(_REGION_ADJECTIVES[self.spec.region]), {"region": self.spec.region}

    def storeys_adjective(self) -> tuple[str, dict]:
        n = self.spec.storeys
        if n == 1 and self.rng.random() < 0.4:
            return self.pick(["single-storey", "single-story", "one-storey"]), {"storeys": 1}
        unit = self.pick(["storey", "story", "floor", "level", "storey"])
        sep = self.pick(["-", "-", " "])
        return f"{_number(self.rng, n)}{sep}{unit}", {"storeys": n}

    def storeys_predicate(self) -> tuple[str, dict]:
        n = self.spec.storeys
        num = _number(self.rng, n)
        if n == 1:
            text = self.pick(["of a single storey", "with one floor", "of one storey", "on a single level"])
        else:
            text = self.pick(
                [
                    f"of {num} storeys",
                    f"with {num} floors",
                    f"rising {num} storeys",
                    f"{num} stories tall",
                    f"over {num} levels",
                    f"{num} floors high",
                ]
            )
        return text, {"storeys": n}

    def material_adjective(self) -> tuple[str, dict]:
        m = self.spec.wall_material
        return self.pick(_MATERIAL_ADJECTIVES[m]), {"wall_material": m}

    def material_clause(self) -> tuple[str, dict]:
        m = self.spec.wall_material
        noun = self.pick(_MATERIAL_NOUNS[m])
        text = self.pick(
            [f"with {noun} walls", f"clad in {noun}", f"built of {noun}", f"with walls of {noun}", f"faced in {noun}"]
        )
        if m == "glass" and text.endswith("walling walls"):
            text = "with glass curtain walls"
        return text, {"wall_material": m}

    def material_noun(self) -> tuple[str, dict]:
        m = self.spec.wall_material
        return self.pick(_MATERIAL_NOUNS[m]), {"wall_material": m}

    def roof(self) -> tuple[str, dict]:
        kind = self.spec.roof
        if kind == "dome":
            text = self.pick(["a dome", "a domed roof", "a large dome"])
        else:
            adjective = self.pick(_ROOF_ADJECTIVES[kind])
            text = f"{_article(adjective)} {adjective} roof"
        return text, {"roof": kind}

    def roof_clause(self) -> tuple[str, dict]:
        text, stated = self.roof()
        verb = self.pick(["under", "topped by", "with", "crowned by", "covered by"])
        return f"{verb} {text}", stated

    def roofed(self) -> tuple[str, dict]:
        kind = self.spec.roof
        return self.pick(_ROOFED[kind]), {"roof": kind}

    def balconies(self) -> tuple[str, dict]:
        n = self.spec.balconies
        if n == 0:
            text = self.pick(["no balconies", "no balcony"])
        elif n == 1:
            text = self.pick(["a balcony", "one balcony", "a single balcony", "a small balcony"])
        else:
            options = [
                f"{_number(self.rng, n)} balconies",
                f"{_number(self.rng, n)} small balconies",
                f"{_number(self.rng, n)} projecting balconies",
            ]
            if n == 2:
                options += ["a pair of balconies", "twin balconies"]
            text = self.pick(options)
        return text, {"balconies": n}

    def chimneys(self) -> tuple[str, dict]:
        n = self.spec.chimneys
        adjective = _CHIMNEY_ADJECTIVES.get(self.chimney_material, "tall")
        if n == 0:
            text = self.pick(["no chimney", "no chimneys"])
        elif n == 1:
            text = self.pick(["a chimney", "one chimney", f"a {adjective} chimney", "a single chimney"])
        else:
            options = [
                f"{_number(self.rng, n)} chimneys",
                f"{_number(self.rng, n)} {adjective} chimneys",
                f"{_number(self.rng, n)} tall chimneys",
            ]
            if n == 2:
                options.append("twin chimneys")
            text = self.pick(options)
        return text, {"chimneys": n}

    def porch(self) -> tuple[str, dict] | None:
        spec = self.spec
        if spec.function == "pavilion":
            return None  # its colonnade is its porch; nothing to say
        if spec.has_porch:
            options = (
                ["a portico", "a columned portico"]
                if spec.function == "church"
                else ["a porch", "a front porch", "a columned porch", "an entrance porch"]
            )
            return self.pick(options), {"has_porch": True}
        return self.pick(["no porch"]), {"has_porch": False}

    def stair(self) -> tuple[str, dict]:
        if self.spec.has_stair:
            options = ["entrance steps", "front steps", "a flight of entrance steps"]
            if self.spec.function == "townhouse":
                options.append("a stoop")
            return self.pick(options), {"has_stair": True}
        return self.pick(["no front steps", "no entrance steps"]), {"has_stair": False}

    def footprint_adjective(self) -> tuple[str, dict]:
        return self.pick(_FOOTPRINT_ADJECTIVES[self.spec.footprint]), {"footprint": self.spec.footprint}

    def footprint_clause(self) -> tuple[str, dict]:
        return self.pick(_FOOTPRINT_CLAUSES[self.spec.footprint]), {"footprint": self.spec.footprint}

    def features(self, chance: float, skip: tuple[str, ...] = ()) -> tuple[list[str], dict]:
        """A random subset of with-clauses (roof, balconies, chimneys, porch, steps)."""
        spec = self.spec
        # Absences ("no balconies") are stated now and then, not for every warehouse and church.
        absent = {
            "balconies": spec.balconies == 0,
            "chimneys": spec.chimneys == 0,
            "porch": not spec.has_porch,
            "stair": not spec.has_stair,
        }
        texts, stated = [], {}
        for name, maker, p in (
            ("roof", self.roof, 0.9),
            ("balconies", self.balconies, 0.6),
            ("chimneys", self.chimneys, 0.5),
            ("porch", self.porch, 0.3),
            ("stair", self.stair, 0.2),
        ):
            if absent.get(name):
                p *= 0.35
            if name not in skip and self.rng.random() < p * chance:
                made = maker()
                if made is None:
                    continue
                texts.append(made[0])
                stated.update(made[1])
        order = self.rng.permutation(len(texts))
        return [texts[i] for i in order], stated


def _maybe(rng: np.random.Generator, p: float, made: tuple[str, dict] | None, stated: dict) -> str:
    if made is None or rng.random() >= p:
        return ""
    stated.update(made[1])
    return made[0]


def _words(*parts: str) -> str:
    return " ".join(p for p in parts if p)


def _noun_phrase(ph: _Phrases, rng: np.random.Generator) -> tuple[str, dict]:
    """ "a three-storey Victorian red brick townhouse with a gable roof and two balconies"."""
    stated: dict = {}
    head = _words(
        _maybe(rng, 0.8, ph.storeys_adjective(), stated),
        _maybe(rng, 0.35, ph.region(), stated),
        _maybe(rng, 0.6, ph.material_adjective(), stated),
        _maybe(rng, 0.15, ph.footprint_adjective(), stated) if ph.spec.footprint != "courtyard" else "",
    )
    noun = _maybe(rng, 0.95, ph.function(), stated) or "building"
    features, more = ph.features(1.0)
    stated.update(more)
    text = _words(head, noun)
    text = f"{_article(text)} {text}"
    if features:
        text += " with " + _join(features)
    return text, stated


def _sentence(ph: _Phrases, rng: np.random.Generator) -> tuple[str, dict]:
    """ "A villa of two storeys, clad in stone, under a hipped roof, with a porch."."""
    stated: dict = {}
    noun = _maybe(rng, 0.9, ph.function(), stated) or "building"
    region = _maybe(rng, 0.3, ph.region(), stated)
    head = _words(region, noun)
    clauses = [
        c
        for c in (
            _maybe(rng, 0.8, ph.storeys_predicate(), stated),
            _maybe(rng, 0.6, ph.material_clause(), stated),
            _maybe(rng, 0.8, ph.roof_clause(), stated),
            _maybe(rng, 0.2, ph.footprint_clause(), stated),
        )
        if c
    ]
    order = rng.permutation(len(clauses))
    text = f"{_article(head)} {head}"
    if clauses:
        text += " " + ", ".join(clauses[i] for i in order)
    features, more = ph.features(0.5, skip=("roof",) if "roof" in stated else ())
    if features:
        text += ", with " + _join(features)
        stated.update(more)
    return text + ".", stated


def _this_has(ph: _Phrases, rng: np.random.Generator) -> tuple[str, dict]:
    """ "This modern office building rises five storeys. Its walls are glass. It has ..."."""
    stated: dict = {}
    head = _words(_maybe(rng, 0.4, ph.region(), stated), _maybe(rng, 0.95, ph.function(), stated) or "building")
    text = f"This {head}"
    n = ph.spec.storeys
    if rng.random() < 0.85:
        num = _number(rng, n)
        stated["storeys"] = n
        text += (
            " "
            + (
                ph.pick(["has a single storey", "has one floor", "is one storey high"])
                if n == 1
                else ph.pick(
                    [
                        f"rises {num} storeys",
                        f"has {num} floors",
                        f"is {num} storeys high",
                        f"stands {num} stories tall",
                    ]
                )
            )
            + "."
        )
    else:
        text += " stands on its own plot."
    if rng.random() < 0.6:
        noun, more = ph.material_noun()
        stated.update(more)
        text += f" Its walls are {noun}."
    features, more = ph.features(1.0)
    if features:
        stated.update(more)
        text += " It has " + _join(features) + "."
    return text, stated


def _keywords(ph: _Phrases, rng: np.random.Generator) -> tuple[str, dict]:
    """ "office; 8 storeys; flat roof; glass; no balconies" (how people type prompts)."""
    stated: dict = {}
    items = [_maybe(rng, 0.9, ph.function(), stated)]
    n = ph.spec.storeys
    if rng.random() < 0.8:
        stated["storeys"] = n
        items.append(f"{n} {'storey' if n == 1 else ph.pick(['storeys', 'floors'])}")
    if rng.random() < 0.8:
        kind = ph.spec.roof
        stated["roof"] = kind
        items.append("dome" if kind == "dome" else f"{ph.pick(_ROOF_ADJECTIVES[kind])} roof")
    items += [
        _maybe(rng, 0.5, ph.material_adjective(), stated),
        _maybe(rng, 0.5, ph.balconies(), stated),
        _maybe(rng, 0.4, ph.chimneys(), stated),
        _maybe(rng, 0.3, ph.region(), stated),
    ]
    items = [i for i in items if i]
    if not items:  # a keyword prompt always names something
        noun, more = ph.function()
        items, stated = [noun], more
    sep = ph.pick(["; ", ", ", " | "])
    return sep.join(items), stated


def _caption(ph: _Phrases, rng: np.random.Generator) -> tuple[str, dict]:
    """ "Flat-roofed concrete apartment block" (a short caption)."""
    stated: dict = {}
    roofed = ph.roofed()[0]
    material = _maybe(rng, 0.7, ph.material_adjective(), stated)
    footprint = _maybe(rng, 0.4, ph.footprint_adjective(), stated) if ph.spec.footprint != "courtyard" else ""
    noun, function_stated = ph.function()
    text = _words(roofed, material, footprint, noun)
    stated.update({"roof": ph.spec.roof, **function_stated})
    return text[0].upper() + text[1:], stated


def _inverted(ph: _Phrases, rng: np.random.Generator) -> tuple[str, dict]:
    """ "A hipped roof tops this two-storey stone villa, which has a porch and one chimney."."""
    stated: dict = {}
    roof, more = ph.roof()
    stated.update(more)
    verb = ph.pick(["tops", "covers", "crowns", "sits on"])
    head = _words(
        _maybe(rng, 0.7, ph.storeys_adjective(), stated),
        _maybe(rng, 0.5, ph.material_adjective(), stated),
        _maybe(rng, 0.9, ph.function(), stated) or "building",
    )
    text = f"{roof} {verb} this {head}"
    features, more = ph.features(0.8, skip=("roof",))
    if features:
        stated.update(more)
        text += ", which has " + _join(features)
    return text[0].upper() + text[1:] + ".", stated


_TEMPLATES = (_noun_phrase, _sentence, _this_has, _keywords, _caption, _inverted)


def describe(
    spec: BuildingSpec, rng: np.random.Generator, chimney_material: str = "", count: int | None = None
) -> list[Description]:
    """3 to 5 descriptions of one building, each from a different template."""
    count = count if count is not None else int(rng.integers(3, 6))
    phrases = _Phrases(spec, rng, chimney_material)
    picks = rng.permutation(len(_TEMPLATES))[:count]
    out = []
    for index in picks:
        text, stated = _TEMPLATES[int(index)](phrases, rng)
        text = text[0].upper() + text[1:]
        out.append(Description(text=text, stated=PromptAttributes(**stated)))
    return out
