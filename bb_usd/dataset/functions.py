"""Per-function rules of the Blocks grammar: what each building type looks like.

Ranges follow the real-world dimensions table of ARCHITECTURE §2 (metres). Weights are relative
sampling weights; an attribute a prompt states overrides them (any function can take any
roof, footprint or material when asked).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypedDict

from bb_usd.prompt import Footprint, Region, RoofKind, WallMaterial

Range = tuple[float, float]


@dataclass(frozen=True)
class FunctionRule:
    storeys: tuple[int, int]  # sampled when the prompt does not say
    footprints: dict[Footprint, float]
    regions: dict[Region, float]
    roofs: dict[RoofKind, float]
    width: Range  # front facade of the main bar
    depth: Range  # depth of the main bar
    ground_height: Range  # storey heights, floor to floor
    upper_height: Range
    bay: Range  # facade bay width (window repeat)
    window_width: Range
    window_height: Range
    sill: Range  # above its storey's floor
    door: str  # single | double | shop | roller
    banded: bool  # glazing bands rather than one window per bay
    balconies: tuple[float, int, int]  # probability of any, then count range
    chimneys: tuple[float, int, int]
    porch: float  # probability of a porch
    stair: float  # probability of a raised ground floor with steps
    side_windows: float = 0.7  # probability that side facades get windows
    excluded_materials: frozenset[str] = field(default_factory=frozenset)


class _Heights(TypedDict):
    ground_height: Range
    upper_height: Range
    window_height: Range
    sill: Range


_RESIDENTIAL = _Heights(ground_height=(2.7, 3.2), upper_height=(2.7, 3.2), window_height=(1.2, 1.6), sill=(0.8, 1.0))
_NO_CLADDING = frozenset({"glass", "metal_panel"})

FUNCTION_RULES: dict[str, FunctionRule] = {
    "house": FunctionRule(
        storeys=(1, 3),
        footprints={"rect": 6, "L": 3, "T": 1},
        regions={"north_european": 3, "mediterranean": 2, "victorian": 2, "colonial": 2, "modern": 2},
        roofs={"gable": 5, "hip": 3, "shed": 1, "flat": 1, "mansard": 1, "pyramid": 1},
        width=(7.0, 12.0),
        depth=(6.0, 10.0),
        bay=(2.4, 3.2),
        window_width=(0.8, 1.4),
        door="single",
        banded=False,
        balconies=(0.3, 1, 2),
        chimneys=(0.75, 1, 2),
        porch=0.45,
        stair=0.6,
        side_windows=0.6,
        excluded_materials=_NO_CLADDING,
        **_RESIDENTIAL,
    ),
    "villa": FunctionRule(
        storeys=(1, 3),
        footprints={"rect": 3, "L": 2, "U": 1, "T": 1, "courtyard": 1},
        regions={"mediterranean": 3, "classical": 2, "modern": 2, "colonial": 2, "victorian": 1},
        roofs={"hip": 4, "flat": 2, "gable": 2, "mansard": 1, "pyramid": 1},
        width=(12.0, 20.0),
        depth=(9.0, 13.0),
        bay=(2.8, 3.6),
        window_width=(1.0, 1.6),
        door="double",
        banded=False,
        balconies=(0.6, 1, 3),
        chimneys=(0.6, 1, 3),
        porch=0.55,
        stair=0.7,
        side_windows=0.6,
        excluded_materials=frozenset({"metal_panel"}),
        **_RESIDENTIAL,
    ),
    "townhouse": FunctionRule(
        storeys=(2, 5),
        footprints={"rect": 1},
        regions={"north_european": 3, "victorian": 3, "classical": 1, "modern": 1, "colonial": 1},
        roofs={"gable": 4, "mansard": 2, "flat": 1, "hip": 1},
        width=(4.5, 7.0),
        depth=(8.0, 12.0),
        bay=(2.0, 2.8),
        window_width=(0.8, 1.2),
        door="single",
        banded=False,
        balconies=(0.45, 1, 3),
        chimneys=(0.8, 1, 3),
        porch=0.15,
        stair=0.75,
        side_windows=0.4,
        excluded_materials=_NO_CLADDING,
        **_RESIDENTIAL,
    ),
    "apartment": FunctionRule(
        storeys=(3, 8),
        footprints={"rect": 4, "L": 2, "U": 1, "T": 1, "courtyard": 1, "setback": 1},
        regions={"modern": 3, "north_european": 2, "mediterranean": 2, "victorian": 1, "industrial": 1},
        roofs={"flat": 4, "gable": 2, "hip": 1, "mansard": 1},
        width=(14.0, 28.0),
        depth=(10.0, 15.0),
        bay=(2.8, 3.6),
        window_width=(1.0, 1.6),
        door="double",
        banded=False,
        balconies=(0.85, 2, 8),
        chimneys=(0.3, 1, 2),
        porch=0.1,
        stair=0.5,
        side_windows=0.5,
        **_RESIDENTIAL,
    ),
    "office": FunctionRule(
        storeys=(3, 12),
        footprints={"rect": 4, "L": 1, "T": 1, "U": 1, "courtyard": 1, "setback": 3},
        regions={"modern": 5, "classical": 2, "industrial": 1},
        roofs={"flat": 8, "mansard": 1, "pyramid": 1, "hip": 1},
        width=(18.0, 36.0),
        depth=(14.0, 22.0),
        ground_height=(3.5, 4.5),
        upper_height=(3.3, 4.0),
        bay=(3.0, 4.0),
        window_width=(1.4, 1.6),
        window_height=(1.4, 1.6),
        sill=(0.8, 0.9),
        door="double",
        banded=True,
        balconies=(0.15, 1, 2),
        chimneys=(0.0, 0, 0),
        porch=0.1,
        stair=0.3,
        side_windows=0.4,
        excluded_materials=frozenset({"timber"}),
    ),
    "shop": FunctionRule(
        storeys=(1, 3),
        footprints={"rect": 5, "L": 1},
        regions={"victorian": 2, "modern": 2, "mediterranean": 2, "north_european": 2, "colonial": 1},
        roofs={"flat": 4, "gable": 3, "shed": 1, "hip": 1},
        width=(6.0, 14.0),
        depth=(8.0, 14.0),
        ground_height=(3.5, 4.5),
        upper_height=(2.8, 3.2),
        bay=(2.8, 3.6),
        window_width=(0.9, 1.4),
        window_height=(1.2, 1.6),
        sill=(0.8, 1.0),
        door="shop",
        banded=False,
        balconies=(0.25, 1, 2),
        chimneys=(0.35, 1, 1),
        porch=0.0,
        stair=0.1,
        side_windows=0.4,
    ),
    "warehouse": FunctionRule(
        storeys=(1, 2),
        footprints={"rect": 5, "L": 1, "T": 1},
        regions={"industrial": 5, "modern": 2, "north_european": 1},
        roofs={"shed": 3, "gable": 3, "flat": 3},
        width=(20.0, 44.0),
        depth=(15.0, 28.0),
        ground_height=(5.0, 9.0),
        upper_height=(5.0, 7.0),
        bay=(5.5, 7.5),
        window_width=(1.2, 1.6),
        window_height=(1.0, 1.6),
        sill=(2.5, 3.5),
        door="roller",
        banded=True,
        balconies=(0.0, 0, 0),
        chimneys=(0.35, 1, 2),
        porch=0.0,
        stair=0.1,
        side_windows=0.8,
        excluded_materials=frozenset({"stucco", "timber", "glass"}),
    ),
    "church": FunctionRule(
        storeys=(1, 1),
        footprints={"rect": 3, "T": 1},
        regions={"classical": 3, "north_european": 2, "mediterranean": 2, "victorian": 1, "colonial": 1},
        roofs={"gable": 5, "dome": 3, "hip": 1},
        width=(10.0, 16.0),
        depth=(18.0, 30.0),
        ground_height=(6.0, 10.0),
        upper_height=(3.5, 4.5),
        bay=(3.0, 4.5),
        window_width=(1.0, 1.6),
        window_height=(2.4, 4.0),
        sill=(1.5, 2.5),
        door="double",
        banded=False,
        balconies=(0.0, 0, 0),
        chimneys=(0.0, 0, 0),
        porch=0.6,
        stair=0.85,
        side_windows=1.0,
        excluded_materials=_NO_CLADDING,
    ),
    "pavilion": FunctionRule(
        storeys=(1, 2),
        footprints={"rect": 1},
        regions={"classical": 2, "modern": 2, "colonial": 1, "mediterranean": 1},
        roofs={"pyramid": 3, "dome": 2, "hip": 2, "flat": 2, "gable": 1},
        width=(7.0, 12.0),
        depth=(7.0, 12.0),
        ground_height=(3.0, 4.5),
        upper_height=(2.8, 3.2),
        bay=(1.8, 2.6),
        window_width=(0.8, 1.4),
        window_height=(1.2, 1.6),
        sill=(0.8, 1.0),
        door="double",
        banded=False,
        balconies=(0.0, 0, 0),
        chimneys=(0.0, 0, 0),
        porch=1.0,
        stair=0.6,
        side_windows=1.0,
        excluded_materials=frozenset({"metal_panel"}),
    ),
    "school": FunctionRule(
        storeys=(1, 4),
        footprints={"rect": 3, "L": 2, "U": 2, "T": 1, "courtyard": 1},
        regions={"victorian": 2, "modern": 3, "north_european": 2, "colonial": 1, "classical": 1},
        roofs={"gable": 3, "hip": 2, "flat": 3, "shed": 1},
        width=(20.0, 36.0),
        depth=(10.0, 14.0),
        ground_height=(3.5, 4.2),
        upper_height=(3.5, 4.2),
        bay=(3.0, 4.0),
        window_width=(1.4, 1.6),
        window_height=(1.4, 1.6),
        sill=(0.8, 0.9),
        door="double",
        banded=False,
        balconies=(0.0, 0, 0),
        chimneys=(0.4, 1, 2),
        porch=0.2,
        stair=0.5,
        side_windows=0.5,
        excluded_materials=frozenset({"timber"}),
    ),
}

# Storeys a footprint can carry inside the 64-box budget (every mass has a slab per storey).
FOOTPRINT_STOREYS: dict[str, tuple[int, int]] = {
    "rect": (1, 12),
    "setback": (3, 12),
    "L": (1, 8),
    "T": (1, 8),
    "U": (1, 6),
    "courtyard": (1, 4),
}

# Region / era: the wall materials it builds in, and how it tilts the roof choice.
REGION_MATERIALS: dict[Region, dict[WallMaterial, float]] = {
    "north_european": {"brick_red": 4, "brick_yellow": 2, "timber": 2, "stucco": 1},
    "mediterranean": {"stucco": 4, "stone": 3},
    "classical": {"stone": 4, "stucco": 2},
    "modern": {"concrete": 3, "glass": 3, "stucco": 2, "metal_panel": 1, "timber": 1},
    "industrial": {"brick_red": 3, "brick_yellow": 1, "metal_panel": 3, "concrete": 2},
    "victorian": {"brick_red": 4, "brick_yellow": 2, "stone": 2},
    "colonial": {"timber": 3, "stucco": 2, "brick_red": 2},
}
REGION_ROOF_BIAS: dict[Region, dict[RoofKind, float]] = {
    "north_european": {"gable": 2.0, "flat": 0.5},
    "mediterranean": {"hip": 2.0, "flat": 1.5, "gable": 0.7},
    "classical": {"dome": 2.0, "hip": 1.5, "pyramid": 1.5},
    "modern": {"flat": 4.0, "shed": 2.0, "gable": 0.5, "mansard": 0.2},
    "industrial": {"shed": 2.0, "flat": 1.5},
    "victorian": {"mansard": 2.5, "gable": 1.5, "flat": 0.5},
    "colonial": {"hip": 2.0, "gable": 1.5, "flat": 0.5},
}
