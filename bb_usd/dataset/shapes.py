"""Footprint split (CGA's first rule): a footprint kind becomes rectangular masses, and each
mass side that is not hidden against another mass becomes a facade.

Coordinates: x along the front, y into the building (the entrance faces -y), z up; a mass spans
storeys [s0, s1). Facades are what later rules split into storeys and bays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bb_usd.dataset.parts import subtract

EPS = 1e-6
MIN_FACADE = 1.0  # shorter exposed strips (slivers at flush corners) get no wall box


@dataclass
class Mass:
    x0: float
    x1: float
    y0: float
    y1: float
    s0: int
    s1: int
    roofed: bool = True  # False: the top is a terrace under the next tier (setback)
    door: bool = False  # carries an entrance on its front (-y) facade

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def depth(self) -> float:
        return self.y1 - self.y0


@dataclass
class Facade:
    mass: int  # index into the masses
    side: str  # "-y" (front), "+y", "-x", "+x": the outward normal
    plane: float  # coordinate of the outer face on the normal axis
    a: float  # wall extent along the facade, corners closed
    b: float
    ua: float  # exposed extent, where openings may go
    ub: float

    @property
    def length(self) -> float:
        return self.ub - self.ua

    @property
    def along_x(self) -> bool:
        return self.side in ("-y", "+y")


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def split_footprint(
    kind: str, width: float, depth: float, storeys: int, units: int, rng: np.random.Generator
) -> list[Mass]:
    """The masses of a footprint kind. The first mass is the main bar, entrance at its front."""
    n = storeys
    if kind == "rect":
        if units > 1:  # a townhouse row: one mass per house, each with its own entrance
            return [Mass(i * width, (i + 1) * width, 0.0, depth, 0, n, door=True) for i in range(units)]
        return [Mass(0.0, width, 0.0, depth, 0, n, door=True)]
    if kind == "L":
        wing_w = min(max(_u(rng, 0.3, 0.5) * width, 4.5), width - 3.0)
        wing_l = max(_u(rng, 0.5, 1.2) * depth, 3.0)
        x0 = 0.0 if rng.random() < 0.5 else width - wing_w
        return [Mass(0.0, width, 0.0, depth, 0, n, door=True), Mass(x0, x0 + wing_w, depth, depth + wing_l, 0, n)]
    if kind == "T":
        wing_w = min(max(_u(rng, 0.25, 0.45) * width, 4.5), width - 5.2)
        wing_l = max(_u(rng, 0.5, 1.0) * depth, 3.0)
        x0 = (width - wing_w) / 2
        return [Mass(0.0, width, 0.0, depth, 0, n, door=True), Mass(x0, x0 + wing_w, depth, depth + wing_l, 0, n)]
    if kind == "U":
        wing_w = min(max(_u(rng, 0.2, 0.33) * width, 4.5), (width - 3.0) / 2)
        wing_l = max(_u(rng, 0.6, 1.2) * depth, 4.0)
        return [
            Mass(0.0, width, 0.0, depth, 0, n, door=True),
            Mass(0.0, wing_w, depth, depth + wing_l, 0, n),
            Mass(width - wing_w, width, depth, depth + wing_l, 0, n),
        ]
    if kind == "courtyard":
        bar = min(depth, (width - 4.0) / 2)
        outer = max(width * _u(rng, 0.8, 1.3), 2 * bar + 4.0)
        return [
            Mass(0.0, width, 0.0, bar, 0, n, door=True),  # front bar
            Mass(0.0, width, outer - bar, outer, 0, n),  # back bar
            Mass(0.0, bar, bar, outer - bar, 0, n),  # left bar
            Mass(width - bar, width, bar, outer - bar, 0, n),
        ]  # right bar
    if kind == "setback":
        podium = int(np.clip(round(n * _u(rng, 0.25, 0.5)), 1, n - 1))
        inset_x = min(_u(rng, 1.5, 4.0), (width - 5.0) / 2)
        inset_y = min(_u(rng, 1.5, 3.0), (depth - 5.0) / 2)
        return [
            Mass(0.0, width, 0.0, depth, 0, podium, roofed=False, door=True),
            Mass(inset_x, width - inset_x, inset_y, depth - inset_y, podium, n),
        ]
    raise ValueError(f"unknown footprint {kind!r}")


def _covered(mass: Mass, side: str, other: Mass) -> tuple[float, float] | None:
    """The stretch of `mass`'s side that `other` hides by standing against it."""
    if other.s0 >= mass.s1 or mass.s0 >= other.s1:
        return None
    if side in ("-y", "+y"):
        touching = abs(other.y1 - mass.y0) < EPS if side == "-y" else abs(other.y0 - mass.y1) < EPS
        lo, hi = max(mass.x0, other.x0), min(mass.x1, other.x1)
    else:
        touching = abs(other.x1 - mass.x0) < EPS if side == "-x" else abs(other.x0 - mass.x1) < EPS
        lo, hi = max(mass.y0, other.y0), min(mass.y1, other.y1)
    return (lo, hi) if touching and hi - lo > EPS else None


def find_facades(masses: list[Mass], thickness: float) -> list[Facade]:
    """Every exposed strip of every mass side, as a facade. Where a strip ends against another
    mass (a re-entrant corner), its wall runs on by one wall thickness so the corner is closed."""
    facades = []
    for index, mass in enumerate(masses):
        for side in ("-y", "+y", "-x", "+x"):
            span = (mass.x0, mass.x1) if side in ("-y", "+y") else (mass.y0, mass.y1)
            plane = {"-y": mass.y0, "+y": mass.y1, "-x": mass.x0, "+x": mass.x1}[side]
            holes = [
                c for j, other in enumerate(masses) if j != index if (c := _covered(mass, side, other)) is not None
            ]
            for ua, ub in subtract(span, sorted(holes)):
                if ub - ua < MIN_FACADE:
                    continue
                a = ua - thickness if ua > span[0] + EPS else ua
                b = ub + thickness if ub < span[1] - EPS else ub
                facades.append(Facade(index, side, plane, a, b, ua, ub))
    return facades
