"""The Blocks grammar: a CGA-like shape grammar that stands in for the paper's dataset.

A derivation runs: spec (function, region/era, footprint, storeys, roof kind, wall material,
counts) -> footprint split into masses (shapes.py) -> storey split, facade split into bays,
openings, roof ops, balconies, chimneys and accessories (assembly.py) -> labelled boxes in metres
with a ground-truth style and material each (palettes.py) -> descriptions (descriptions.py).

Public API:
    sample_spec(rng, constraints=None) -> BuildingSpec
    generate_building(spec, rng) -> GrammarBuilding
    STYLE_VOCABULARY: every style family and material per category the grammar may emit; the
        asset library provides exactly these.

Everything is drawn from the given numpy Generator only, so a seed reproduces a building.
The `bb-usd generate` procedural layout source runs
    spec = sample_spec(rng, parse_prompt(prompt)); building = generate_building(spec, rng)
and sample_spec honours every attribute the prompt states, or fails with a one-line InputError
when the stated attributes cannot be built together.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict

from bb_usd.dataset.assembly import Infeasible, assemble
from bb_usd.dataset.boxes import DECIMALS, LabelledBox, to_metric_layout
from bb_usd.dataset.descriptions import Description, describe
from bb_usd.dataset.functions import FOOTPRINT_STOREYS, FUNCTION_RULES, REGION_MATERIALS, REGION_ROOF_BIAS
from bb_usd.dataset.palettes import choose_palette, pick
from bb_usd.dataset.spec import MAX_BALCONIES, MAX_CHIMNEYS, MAX_STOREYS, BuildingSpec
from bb_usd.errors import InputError
from bb_usd.layout import DEFAULT_SLOTS, MetricLayout
from bb_usd.prompt import FUNCTIONS, Function, PromptAttributes

STYLE_VOCABULARY: dict[str, dict[str, list[str]]] = {
    "wall": {
        "styles": ["plain", "panelled", "curtain", "rusticated", "timber_frame", "industrial"],
        "materials": ["brick_red", "brick_yellow", "stone", "concrete", "stucco", "timber", "glass", "metal_panel"],
    },
    "window": {
        "styles": ["casement", "sliding", "double_hung", "arched", "round", "curtain", "bay"],
        "materials": ["timber", "aluminium", "steel", "pvc"],
    },
    "door": {
        "styles": ["panel", "glazed", "double", "roller", "arched", "revolving"],
        "materials": ["timber", "aluminium", "steel", "glass"],
    },
    "roof": {
        "styles": ["flat", "gable", "hip", "shed", "pyramid", "mansard", "dome"],
        "materials": ["clay_tile", "slate", "metal", "concrete", "copper", "bitumen"],
    },
    "floor": {"styles": ["slab", "plinth", "terrace"], "materials": ["concrete", "stone", "timber"]},
    "balcony": {"styles": ["slab", "cantilever", "loggia"], "materials": ["concrete", "steel", "timber", "stone"]},
    "railing": {"styles": ["bars", "glass", "solid"], "materials": ["steel", "wrought_iron", "glass", "timber"]},
    "stair": {
        "styles": ["straight", "flared", "stepped_plinth"],
        "materials": ["concrete", "stone", "timber", "steel"],
    },
    "pillar": {"styles": ["doric", "ionic", "square"], "materials": ["stone", "concrete", "marble", "timber"]},
    "chimney": {
        "styles": ["brick_stack", "metal_flue", "stone_stack"],
        "materials": ["brick_red", "stone", "metal", "stucco"],
    },
    "awning": {"styles": ["fabric", "glass", "metal"], "materials": ["canvas", "glass", "metal"]},
    "pipe": {"styles": ["downpipe", "duct", "vent"], "materials": ["zinc", "copper", "pvc", "steel"]},
    "accessory": {
        "styles": ["rooftop_unit", "antenna", "dormer", "sign", "lamp"],
        "materials": ["metal", "timber", "plastic"],
    },
}

# Sampling weights of functions over the dataset.
FUNCTION_WEIGHTS: dict[Function, float] = {
    "house": 1.2,
    "villa": 1.0,
    "townhouse": 1.0,
    "apartment": 1.2,
    "office": 1.2,
    "shop": 1.0,
    "warehouse": 0.8,
    "church": 0.7,
    "pavilion": 0.6,
    "school": 0.8,
}
assert set(FUNCTION_WEIGHTS) == set(FUNCTIONS) == set(FUNCTION_RULES)

_WALLS = {"rect": 4, "L": 7, "T": 8, "U": 10, "courtyard": 12, "setback": 8}
_MASSES = {"rect": 1, "L": 2, "T": 2, "U": 3, "courtyard": 4, "setback": 1}


class GrammarBuilding(BaseModel):
    """One derived building: its spec, its boxes (metres, z up, ground at z = 0) and
    descriptions that each keep the attributes they state."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    spec: BuildingSpec
    boxes: list[LabelledBox]
    descriptions: list[Description]

    @property
    def texts(self) -> list[str]:
        return [d.text for d in self.descriptions]

    def to_metric_layout(self, prompt: str = "", seed: int | None = None) -> MetricLayout:
        return to_metric_layout(self.boxes, prompt=prompt, seed=seed)


def minimum_boxes(spec: BuildingSpec) -> int:
    """An upper bound on the boxes a spec needs before any optional glazing or extra: walls,
    slabs, roofs, doors, steps, porch, one glazing band per storey (two where a door splits it),
    balconies with their railings, and chimneys. The grammar fits the rest around it."""
    units = spec.units if spec.footprint == "rect" else 1
    pavilion = spec.function == "pavilion"
    walls = (
        4
        if pavilion
        else (_WALLS["rect"] if units == 1 else 2 * units + 2)
        if spec.footprint == "rect"
        else _WALLS[spec.footprint]
    )
    masses = 1 if pavilion else (units if spec.footprint == "rect" else _MASSES[spec.footprint])
    floors = spec.storeys * (1 if spec.footprint == "setback" else masses)
    doors = units + (2 if spec.function == "warehouse" else 0)
    stairs = units if spec.has_stair else 0
    porch = 0
    if pavilion:
        porch = 12
    elif spec.has_porch:
        porch = 1 + (8 if spec.function == "church" else 4)
    windows = spec.storeys + 2
    return walls + floors + masses + doors + stairs + porch + windows + 2 * spec.balconies + spec.chimneys


def balcony_storeys(balconies: int | None, footprint: str | None) -> int:
    """Storeys that `balconies` balconies need: every upper storey has at least four facades
    with room for one (a setback's first tower storey stands on the terrace and has none)."""
    if not balconies:
        return 1
    return 1 + math.ceil(balconies / 4) + (1 if footprint == "setback" else 0)


def _storey_range(function: str, footprint: str) -> tuple[int, int]:
    lo, hi = FUNCTION_RULES[function].storeys
    flo, fhi = FOOTPRINT_STOREYS[footprint]
    return max(lo, flo), min(hi, fhi)


def _check_constraints(c: PromptAttributes) -> None:
    if c.storeys is not None and c.storeys > MAX_STOREYS:
        raise InputError(f"storeys: {c.storeys} is more than the grammar builds (1 to {MAX_STOREYS})")
    if c.balconies is not None and c.balconies > MAX_BALCONIES:
        raise InputError(f"balconies: {c.balconies} is more than the grammar builds (at most {MAX_BALCONIES})")
    if c.chimneys is not None and c.chimneys > MAX_CHIMNEYS:
        raise InputError(f"chimneys: {c.chimneys} is more than the grammar builds (at most {MAX_CHIMNEYS})")
    if c.storeys is not None and c.footprint is not None:
        lo, hi = FOOTPRINT_STOREYS[c.footprint]
        if not lo <= c.storeys <= hi:
            raise InputError(f"storeys: a {c.footprint} footprint takes {lo} to {hi} storeys, not {c.storeys}")
    if c.function == "pavilion" and c.footprint not in (None, "rect"):
        raise InputError(f"footprint: a pavilion stands on a rectangular platform, not {c.footprint}")
    if c.function == "pavilion" and c.has_porch is False:
        raise InputError("has_porch: a pavilion is a roof on a colonnade, so it always has a porch")
    if c.storeys is not None and c.storeys < balcony_storeys(c.balconies or 0, c.footprint):
        raise InputError(
            f"balconies: {c.balconies} balconies need at least "
            f"{balcony_storeys(c.balconies or 0, c.footprint)} storeys "
            f"(up to 4 per upper storey), not {c.storeys}"
        )


def _sample_count(rng: np.random.Generator, rule: tuple[float, int, int]) -> int:
    p, lo, hi = rule
    return int(rng.integers(lo, hi + 1)) if hi > 0 and rng.random() < p else 0


def sample_spec(rng: np.random.Generator, constraints: PromptAttributes | None = None) -> BuildingSpec:
    """Draw a building spec; every attribute the constraints state is kept as stated."""
    c = constraints or PromptAttributes()
    _check_constraints(c)
    function = c.function or pick(rng, FUNCTION_WEIGHTS)
    rule = FUNCTION_RULES[function]

    if c.footprint is not None:
        footprint = c.footprint
    elif function == "pavilion":
        footprint = "rect"
    else:
        fits = {
            k: w
            for k, w in rule.footprints.items()
            if (c.storeys is None and _storey_range(function, k)[1] >= balcony_storeys(c.balconies, k))
            or (
                c.storeys is not None
                and FOOTPRINT_STOREYS[k][0] <= c.storeys <= FOOTPRINT_STOREYS[k][1]
                and c.storeys >= balcony_storeys(c.balconies, k)
            )
        }
        footprint = pick(rng, fits) if fits else "rect"

    need = balcony_storeys(c.balconies or 0, footprint)
    if c.storeys is not None:
        storeys = c.storeys
    else:
        lo, hi = _storey_range(function, footprint)
        flo, fhi = FOOTPRINT_STOREYS[footprint]
        lo = max(lo, need, flo)
        hi = min(max(hi, lo), fhi)
        storeys = int(rng.integers(lo, hi + 1))
    if storeys < need:
        raise InputError(f"balconies: {c.balconies} balconies need at least {need} storeys (up to 4 per upper storey)")

    if c.region is not None:
        region = c.region
    else:
        regions = rule.regions
        if c.wall_material is not None:
            regions = {r: w for r, w in regions.items() if c.wall_material in REGION_MATERIALS[r]} or regions
        region = pick(rng, regions)

    if c.wall_material is not None:
        material = c.wall_material
    else:
        options = {m: w for m, w in REGION_MATERIALS[region].items() if m not in rule.excluded_materials}
        material = pick(rng, options or REGION_MATERIALS[region])

    if c.roof is not None:
        roof = c.roof
    else:
        bias = REGION_ROOF_BIAS[region]
        roof = pick(rng, {k: w * bias.get(k, 1.0) for k, w in rule.roofs.items()})

    room = 4 * (storeys - balcony_storeys(1, footprint) + 1)
    balconies = c.balconies if c.balconies is not None else min(_sample_count(rng, rule.balconies), max(room, 0))
    chimneys = c.chimneys if c.chimneys is not None else _sample_count(rng, rule.chimneys)
    if c.has_porch is not None:
        has_porch = c.has_porch
    else:
        has_porch = function == "pavilion" or bool(rng.random() < rule.porch)
    if c.has_stair is not None:
        has_stair = c.has_stair
    else:
        has_stair = bool(rng.random() < rule.stair * (0.5 if region == "modern" else 1.0))
    units = int(rng.integers(1, 4)) if function == "townhouse" and footprint == "rect" else 1

    spec = BuildingSpec(
        function=function,
        region=region,
        footprint=footprint,
        storeys=storeys,
        roof=roof,
        wall_material=material,
        balconies=balconies,
        chimneys=chimneys,
        has_porch=has_porch,
        has_stair=has_stair,
        units=units,
    )
    return _fit(spec, c)


def _fit(spec: BuildingSpec, c: PromptAttributes) -> BuildingSpec:
    """Trim what the prompt left open (row length, balconies, chimneys, porch, steps, footprint,
    storeys)
    until the spec's minimum fits the box budget; fail if only stated attributes remain."""
    reducible = [
        ("units", lambda s: s.units > 1, lambda s: {"units": s.units - 1}),
        ("balconies", lambda s: c.balconies is None and s.balconies > 0, lambda s: {"balconies": s.balconies - 1}),
        ("chimneys", lambda s: c.chimneys is None and s.chimneys > 0, lambda s: {"chimneys": s.chimneys - 1}),
        (
            "has_porch",
            lambda s: c.has_porch is None and s.has_porch and s.function != "pavilion",
            lambda s: {"has_porch": False},
        ),
        ("has_stair", lambda s: c.has_stair is None and s.has_stair, lambda s: {"has_stair": False}),
        ("footprint", lambda s: c.footprint is None and s.footprint != "rect", lambda s: {"footprint": "rect"}),
        (
            "storeys",
            lambda s: (
                c.storeys is None
                and s.storeys > max(FOOTPRINT_STOREYS[s.footprint][0], balcony_storeys(s.balconies, s.footprint))
            ),
            lambda s: {"storeys": s.storeys - 1},
        ),
    ]
    while minimum_boxes(spec) > DEFAULT_SLOTS:
        for _, applies, change in reducible:
            if applies(spec):
                spec = spec.model_copy(update=change(spec))
                break
        else:
            stated = ", ".join(f"{k}={v}" for k, v in c.stated().items())
            raise InputError(
                f"prompt: {stated} need more than {DEFAULT_SLOTS} boxes; ask for fewer storeys, balconies or chimneys"
            )
    return spec


def generate_building(spec: BuildingSpec, rng: np.random.Generator) -> GrammarBuilding:
    """Derive one building from its spec: boxes in metres with style and material, and
    3 to 5 descriptions."""
    palette = choose_palette(spec, rng)
    try:
        parts = assemble(spec, FUNCTION_RULES[spec.function], palette, rng, DEFAULT_SLOTS)
    except Infeasible as exc:
        raise InputError(
            f"spec: cannot build a {spec.storeys}-storey {spec.function} ({spec.footprint}): {exc}"
        ) from None
    boxes = [
        LabelledBox.model_construct(
            category=p.category,
            center=tuple(round((a + b) / 2, DECIMALS) for a, b in zip(p.lo, p.hi)),
            size=tuple(round(b - a, DECIMALS) for a, b in zip(p.lo, p.hi)),
            style=p.style,
            material=p.material,
        )
        for p in parts
    ]
    descriptions = describe(spec, rng, chimney_material=palette["chimney"][1])
    return GrammarBuilding.model_construct(spec=spec, boxes=boxes, descriptions=descriptions)
