"""The state of one grammar derivation and the helpers every rule family uses to read and add to
it: `assembly.Assembler` runs the derivation, and its rule families (entrance.py, facade.py,
accessories.py) are mixins over `Derivation`, so each sees the state declared here.

The state is set in derivation order: the constructor's inputs and part lists first, then
`Assembler.dimensions()`, then `Assembler.run()` and the rules, as the comments below say."""

from __future__ import annotations

import math

import numpy as np

from bb_usd.dataset.functions import FunctionRule
from bb_usd.dataset.parts import Door, GlazingPlan, Part, RoofRecord, overlap
from bb_usd.dataset.shapes import Facade, Mass
from bb_usd.dataset.spec import BuildingSpec
from bb_usd.vectors import vec3


class Derivation:
    """What a derivation knows so far; the rule families read it and add parts to it."""

    # the constructor's
    spec: BuildingSpec
    rule: FunctionRule
    palette: dict[str, tuple[str, str]]
    rng: np.random.Generator
    budget: int
    parts: list[Part]
    extras: list[Part]
    roofs: list[RoofRecord]
    doors: list[Door]
    # Assembler.dimensions()'s, in metres
    width: float
    depth: float
    heights: list[float]
    t: float  # wall thickness
    portico: bool
    plinth: float
    levels: list[float]  # the floor heights, plinth first, the eaves last
    slab_t: float
    parapet: float
    sill: float
    window_h: float
    window_w: float
    bay_w: float
    corner: float
    target: int  # the soft box budget
    # Assembler.run()'s and the rules'
    masses: list[Mass]
    platform: tuple[float, float, float, float] | None  # a pavilion's (x0, x1, y0, y1)
    facades: list[Facade]
    front: dict[int, int]  # mass index -> its front facade's index
    plans: list[GlazingPlan]
    roller_top: float
    stair_depth: float
    stair_span: tuple[float, float]
    pillar_size: float
    awning_top: float

    def u(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def part(self, category: str, role: str, lo, hi) -> Part:
        style, material = self.palette[role]
        return Part(category, vec3(lo), vec3(hi), style, material)

    def facade_part(
        self, category: str, role: str, f: Facade, u0: float, u1: float, z0: float, z1: float, n0: float, n1: float
    ) -> Part:
        """A box on facade f: along-facade [u0, u1], height [z0, z1], and [n0, n1] measured
        outward from the outer face (negative values lie inside the wall)."""
        if f.side in ("-y", "-x"):
            c0, c1 = f.plane - n1, f.plane - n0
        else:
            c0, c1 = f.plane + n0, f.plane + n1
        if f.along_x:
            return self.part(category, role, (u0, c0, z0), (u1, c1, z1))
        return self.part(category, role, (c0, u0, z0), (c1, u1, z1))

    def free(self, candidate: Part, ignore: tuple[str, ...] = ("wall", "floor")) -> bool:
        return not any(overlap(candidate, p) for p in self.parts + self.extras if p.category not in ignore)

    def add_if_free(self, candidate: Part, extra: bool = False, ignore: tuple[str, ...] = ("wall", "floor")) -> bool:
        if not self.free(candidate, ignore):
            return False
        (self.extras if extra else self.parts).append(candidate)
        return True

    def base(self, mass: Mass) -> float:
        return 0.0 if mass.s0 == 0 else self.levels[mass.s0]

    def roof_height(self, kind: str, short: float) -> float:
        if kind == "mansard":
            return self.u(2.5, 3.5)
        if kind == "dome":
            return float(np.clip(short / 2, 2.0, 6.0))
        if kind == "shed":
            return float(np.clip(math.tan(math.radians(self.u(10, 25))) * short, 2.0, 6.0))
        return float(np.clip(math.tan(math.radians(self.u(15, 45))) * short / 2, 2.0, 6.0))

    def bays(self, f: Facade) -> list[float]:
        """Bay centres along a facade (CGA repeat): equal bays of about the rule's width."""
        lo, hi = f.ua + self.corner, f.ub - self.corner
        if hi - lo < 1.0:
            lo, hi = f.ua + 0.3, f.ub - 0.3
        n = max(1, int((hi - lo) // self.bay_w))
        step = (hi - lo) / n
        return [lo + (k + 0.5) * step for k in range(n)]

    def bay_step(self, f: Facade) -> float:
        centres = self.bays(f)
        return centres[1] - centres[0] if len(centres) > 1 else (f.ub - f.ua - 0.6)
