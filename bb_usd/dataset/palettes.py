"""Ground-truth style and material per component, chosen once per building.

A building's components share a palette, drawn from its region/era and function, so the labels
are coherent with each other and with the descriptions: the walls carry the spec's wall material
("a red brick townhouse" has brick_red walls), a modern glass office has curtain walls, curtain
glazing and aluminium frames, a roof's style is the roof kind. grammar.py checks every label
against STYLE_VOCABULARY.

A palette maps a *role* (wall, window, band, door, plinth, ...) to (style, material); roles are
finer than categories because, e.g., a shop front and an upper-storey window of one building
differ.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

import numpy as np

from bb_usd.dataset.spec import BuildingSpec

K = TypeVar("K")  # what is picked: a name, or a (style, material) choice
Choice = tuple[str, str]
Options = dict[Choice, float]


def pick(rng: np.random.Generator, options: Mapping[K, float]) -> K:
    """A weighted choice; keys are kept in insertion order so draws are reproducible."""
    keys = list(options)
    weights = np.asarray([options[k] for k in keys], dtype=float)
    return keys[int(rng.choice(len(keys), p=weights / weights.sum()))]


# Per region: (style, material) options for the roles whose look depends on place and era.
_REGION: dict[str, dict[str, Options]] = {
    "north_european": {
        "window": {("casement", "timber"): 3, ("casement", "pvc"): 1, ("double_hung", "timber"): 1},
        "door": {("panel", "timber"): 3, ("glazed", "timber"): 1},
        "balcony": {("cantilever", "steel"): 2, ("cantilever", "timber"): 1, ("slab", "concrete"): 1},
        "railing": {("bars", "steel"): 2, ("solid", "timber"): 1, ("bars", "timber"): 1},
        "stair": {("straight", "stone"): 2, ("straight", "concrete"): 1, ("straight", "timber"): 1},
        "pillar": {("square", "timber"): 2, ("doric", "stone"): 1},
    },
    "mediterranean": {
        "window": {("casement", "timber"): 3, ("arched", "timber"): 2},
        "door": {("arched", "timber"): 2, ("panel", "timber"): 2},
        "balcony": {("slab", "stone"): 2, ("loggia", "stone"): 1, ("slab", "concrete"): 1},
        "railing": {("bars", "wrought_iron"): 4, ("solid", "timber"): 1},
        "stair": {("straight", "stone"): 3, ("flared", "stone"): 1},
        "pillar": {("doric", "stone"): 2, ("square", "stone"): 2},
    },
    "classical": {
        "window": {("double_hung", "timber"): 3, ("arched", "timber"): 2, ("round", "timber"): 0.3},
        "door": {("double", "timber"): 3, ("arched", "timber"): 1},
        "balcony": {("slab", "stone"): 3, ("loggia", "stone"): 1},
        "railing": {("bars", "wrought_iron"): 2, ("solid", "timber"): 0.5, ("bars", "steel"): 1},
        "stair": {("flared", "stone"): 2, ("straight", "stone"): 2},
        "pillar": {("doric", "stone"): 2, ("ionic", "marble"): 2, ("doric", "marble"): 1},
    },
    "modern": {
        "window": {("sliding", "aluminium"): 3, ("casement", "aluminium"): 1, ("sliding", "pvc"): 1},
        "door": {("glazed", "aluminium"): 3, ("glazed", "glass"): 1},
        "balcony": {("cantilever", "concrete"): 3, ("cantilever", "steel"): 1, ("loggia", "concrete"): 1},
        "railing": {("glass", "glass"): 3, ("bars", "steel"): 2},
        "stair": {("straight", "concrete"): 3, ("straight", "steel"): 1},
        "pillar": {("square", "concrete"): 4, ("square", "timber"): 1},
    },
    "industrial": {
        "window": {("casement", "steel"): 3, ("sliding", "aluminium"): 1},
        "door": {("panel", "steel"): 2, ("glazed", "steel"): 1},
        "balcony": {("cantilever", "steel"): 3, ("slab", "concrete"): 1},
        "railing": {("bars", "steel"): 4},
        "stair": {("straight", "steel"): 2, ("straight", "concrete"): 2},
        "pillar": {("square", "concrete"): 3},
    },
    "victorian": {
        "window": {("double_hung", "timber"): 4, ("arched", "timber"): 1},
        "door": {("panel", "timber"): 4, ("glazed", "timber"): 1},
        "balcony": {("slab", "stone"): 2, ("cantilever", "steel"): 1},
        "railing": {("bars", "wrought_iron"): 4},
        "stair": {("straight", "stone"): 2, ("flared", "stone"): 1},
        "pillar": {("ionic", "stone"): 1, ("square", "timber"): 1, ("doric", "stone"): 1},
    },
    "colonial": {
        "window": {("double_hung", "timber"): 4, ("casement", "timber"): 1},
        "door": {("panel", "timber"): 4},
        "balcony": {("slab", "timber"): 2, ("cantilever", "timber"): 1},
        "railing": {("bars", "timber"): 2, ("solid", "timber"): 1, ("bars", "wrought_iron"): 1},
        "stair": {("straight", "timber"): 2, ("straight", "stone"): 1},
        "pillar": {("square", "timber"): 2, ("doric", "timber"): 2},
    },
}

_WALL_STYLE: dict[str, Options] = {
    "brick_red": {("plain", "brick_red"): 1},
    "brick_yellow": {("plain", "brick_yellow"): 1},
    "stone": {("plain", "stone"): 1, ("rusticated", "stone"): 1},
    "concrete": {("plain", "concrete"): 1, ("panelled", "concrete"): 1},
    "stucco": {("plain", "stucco"): 1},
    "timber": {("timber_frame", "timber"): 1, ("panelled", "timber"): 1},
    "glass": {("curtain", "glass"): 1},
    "metal_panel": {("panelled", "metal_panel"): 1, ("industrial", "metal_panel"): 1},
}

_ROOF_MATERIAL: dict[str, dict[str, float]] = {
    "flat": {"bitumen": 3, "concrete": 2},
    "gable": {"clay_tile": 2, "slate": 2, "metal": 1},
    "hip": {"clay_tile": 3, "slate": 2},
    "shed": {"metal": 3, "bitumen": 1},
    "pyramid": {"slate": 2, "clay_tile": 1, "copper": 1},
    "mansard": {"slate": 3, "metal": 1, "copper": 1},
    "dome": {"copper": 3, "metal": 1, "concrete": 1},
}
_ROOF_MATERIAL_BIAS: dict[str, dict[str, float]] = {
    "mediterranean": {"clay_tile": 4},
    "north_european": {"slate": 1.5, "clay_tile": 1.5},
    "victorian": {"slate": 3},
    "industrial": {"metal": 3},
    "modern": {"metal": 2, "concrete": 2},
}

_CHIMNEY: dict[str, Choice] = {
    "brick_red": ("brick_stack", "brick_red"),
    "brick_yellow": ("brick_stack", "brick_red"),
    "stone": ("stone_stack", "stone"),
    "stucco": ("brick_stack", "stucco"),
    "timber": ("brick_stack", "brick_red"),
    "concrete": ("metal_flue", "metal"),
    "glass": ("metal_flue", "metal"),
    "metal_panel": ("metal_flue", "metal"),
}


def _region_choice(rng: np.random.Generator, spec: BuildingSpec, role: str) -> Choice:
    return pick(rng, _REGION[spec.region][role])


def choose_palette(spec: BuildingSpec, rng: np.random.Generator) -> dict[str, Choice]:
    """Draw the (style, material) of every role for one building."""
    region, function, wall = spec.region, spec.function, spec.wall_material
    wall_choice = pick(rng, _WALL_STYLE[wall])
    if region == "industrial" and wall in ("brick_red", "brick_yellow", "metal_panel"):
        wall_choice = ("industrial", wall)
    palette: dict[str, Choice] = {"wall": wall_choice}

    window = _region_choice(rng, spec, "window")
    if function == "church":
        window = pick(rng, {("arched", "timber"): 3, ("arched", "steel"): 1, ("round", "timber"): 0.5})
    glazing_frame = "aluminium" if region in ("modern", "classical") or wall == "glass" else "steel"
    palette["window"] = window
    if region == "victorian" and function in ("house", "townhouse", "villa"):
        palette["bay"] = ("bay", window[1])  # the front's ground-floor windows (facade.py)
    palette["band"] = ("curtain", "aluminium") if wall == "glass" else ("sliding", glazing_frame)
    palette["shopfront"] = ("curtain", pick(rng, {"aluminium": 2, "steel": 1, "timber": 1}))

    door = _region_choice(rng, spec, "door")
    if function in ("church", "school", "villa") or (function == "apartment" and rng.random() < 0.5):
        door = ("double", door[1] if door[1] != "glass" else "aluminium")
    if function == "church" and rng.random() < 0.5:
        door = ("arched", "timber")
    if function == "office":
        door = (
            pick(rng, {("revolving", "glass"): 2, ("glazed", "aluminium"): 2, ("double", "glass"): 1})
            if region != "classical"
            else ("double", "timber")
        )
    if function == "shop":
        door = ("glazed", pick(rng, {"timber": 1, "aluminium": 1}))
    palette["door"] = door
    palette["roller_door"] = ("roller", "steel")
    palette["service_door"] = ("panel", "steel")

    masonry = wall in ("stone", "brick_red", "brick_yellow", "stucco")
    palette["plinth"] = ("plinth", "stone" if masonry or region == "classical" else "concrete")
    palette["slab"] = (
        "slab",
        "timber" if function in ("house", "townhouse") and region in ("north_european", "colonial") else "concrete",
    )
    palette["terrace"] = ("terrace", pick(rng, {"concrete": 2, "stone": 1, "timber": 1}))

    roof_materials = dict(_ROOF_MATERIAL[spec.roof])
    for material, factor in _ROOF_MATERIAL_BIAS.get(region, {}).items():
        if material in roof_materials:
            roof_materials[material] *= factor
    palette["roof"] = (spec.roof, pick(rng, roof_materials))

    for role in ("balcony", "railing", "stair", "pillar"):
        palette[role] = _region_choice(rng, spec, role)
    if function == "church" and region == "classical":
        palette["stair"] = ("stepped_plinth", "stone")

    palette["chimney"] = _CHIMNEY[wall]
    if function == "warehouse":
        palette["chimney"] = pick(rng, {("metal_flue", "metal"): 2, ("brick_stack", "brick_red"): 1})
    palette["awning"] = (
        pick(rng, {("fabric", "canvas"): 3, ("metal", "metal"): 1, ("glass", "glass"): 1})
        if region != "modern"
        else pick(rng, {("glass", "glass"): 2, ("metal", "metal"): 2, ("fabric", "canvas"): 1})
    )
    palette["downpipe"] = ("downpipe", pick(rng, {"zinc": 3, "copper": 1, "pvc": 1}))
    palette["duct"] = ("duct", "steel")
    palette["vent"] = ("vent", pick(rng, {"steel": 2, "pvc": 1}))
    palette["rooftop_unit"] = ("rooftop_unit", "metal")
    palette["antenna"] = ("antenna", "metal")
    palette["dormer"] = ("dormer", "metal" if spec.roof == "mansard" and rng.random() < 0.5 else "timber")
    palette["sign"] = ("sign", pick(rng, {"metal": 2, "plastic": 1, "timber": 1}))
    palette["lamp"] = ("lamp", "metal")
    return palette
