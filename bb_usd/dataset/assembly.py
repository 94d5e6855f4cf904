"""The grammar's rules below the footprint: storey split, facade and bay split, openings,
roof ops and accessories, all inside the 64-box budget.

Rules run in the order a CGA derivation would: masses -> walls, storey slabs, roof ->
entrance (entrance.py) -> glazing plan and balconies (facade.py) -> chimneys and optional
extras (accessories.py) -> fit to the budget -> glazing boxes.

Parts that the spec asks for (walls, slabs, roofs, entrance, porch, stairs, balconies,
chimneys) are always built. The glazing plan and the optional extras are then fitted around
them (ARCHITECTURE §2, the box budget), in two passes:

1. a soft target drawn per building (SOFT_TARGET) sheds extras beyond the first few and the
   glazing of facades that no storey needs, so the dataset averages about 35 boxes like the
   paper's data while small buildings keep one window per bay and storey;
2. the hard budget (64 slots) then also turns bay windows into one glazing band per storey and
   facade.

Every storey keeps windows on some facade and its own slab, so the storey count stays legible
from the boxes.
"""

from __future__ import annotations

import numpy as np

from bb_usd.dataset.accessories import AccessoryRules
from bb_usd.dataset.entrance import EntranceRules
from bb_usd.dataset.facade import FacadeRules
from bb_usd.dataset.functions import FunctionRule
from bb_usd.dataset.parts import Door, Infeasible, Part, RoofRecord
from bb_usd.dataset.shapes import Mass, find_facades, split_footprint
from bb_usd.dataset.spec import BuildingSpec

__all__ = ["Assembler", "Infeasible", "Part", "assemble"]

SOFT_TARGET = (30, 60)  # per-building box target range (see fit_budget)
KEEP_EXTRAS = 3  # extras that survive until facades start losing their glazing


class Assembler(EntranceRules, FacadeRules, AccessoryRules):
    """One derivation: call run() once; the rule methods come from the mixins."""

    def __init__(
        self,
        spec: BuildingSpec,
        rule: FunctionRule,
        palette: dict[str, tuple[str, str]],
        rng: np.random.Generator,
        budget: int,
    ):
        self.spec, self.rule, self.palette, self.rng, self.budget = spec, rule, palette, rng, budget
        self.parts: list[Part] = []
        self.extras: list[Part] = []
        self.roofs: list[RoofRecord] = []
        self.doors: list[Door] = []

    # --- the derivation --------------------------------------------------------------------------

    def run(self) -> list[Part]:
        self.dimensions()
        self.masses = self.footprint()
        self.facades = find_facades(self.masses, self.t)
        self.front = self.front_facades()
        self.walls()
        self.floors()
        if self.platform is not None:
            self.colonnade(self.platform)
        self.roof()
        self.entrances()
        self.plans = self.glazing_plans()
        self.balconies()
        self.chimneys()
        self.add_extras()
        self.fit_budget()
        self.glazing()
        return self.parts + self.extras

    def dimensions(self) -> None:
        spec, rule = self.spec, self.rule
        self.width = self.u(*rule.width)
        self.depth = self.u(*rule.depth)
        minimum = {"L": 8.0, "T": 10.5, "U": 13.0, "courtyard": 16.0, "setback": 11.0}
        self.width = max(self.width, minimum.get(spec.footprint, 0.0))
        if spec.footprint == "setback":
            self.depth = max(self.depth, 9.0)
        if spec.footprint == "courtyard":
            self.depth = min(max(self.depth, 6.0), 10.0)
        if spec.function == "pavilion" and spec.roof in ("dome", "pyramid"):
            self.depth = self.width  # a centred roof wants a square platform
        n = spec.storeys
        ground = self.u(*rule.ground_height)
        upper = self.u(*rule.upper_height)
        self.heights = [ground] + [upper] * (n - 1)
        thickness = {
            "brick_red": (0.3, 0.45),
            "brick_yellow": (0.3, 0.45),
            "stone": (0.35, 0.45),
            "concrete": (0.25, 0.35),
            "stucco": (0.3, 0.4),
            "timber": (0.2, 0.25),
            "glass": (0.15, 0.15),
            "metal_panel": (0.2, 0.25),
        }[spec.wall_material]
        self.t = self.u(*thickness) if thickness[0] < thickness[1] else thickness[0]
        self.portico = spec.has_porch and spec.function == "church"
        if spec.has_stair:
            self.plinth = self.u(0.6, 1.5) if self.portico else self.u(0.45, 1.2)
        else:
            self.plinth = self.u(0.1, 0.2)
        self.levels = [self.plinth]
        for h in self.heights:
            self.levels.append(self.levels[-1] + h)
        self.slab_t = self.u(0.2, 0.3)
        self.parapet = self.u(0.6, 1.1)
        self.sill = self.u(*rule.sill)
        self.window_h = self.u(*rule.window_height)
        self.window_w = self.u(*rule.window_width)
        self.bay_w = self.u(*rule.bay)
        self.corner = self.u(0.5, 0.9)
        self.target = int(self.rng.integers(*SOFT_TARGET))

    def footprint(self) -> list[Mass]:
        spec = self.spec
        if spec.function == "pavilion":
            # A platform under one roof on a colonnade, with an enclosed core room inside.
            w, d = self.width, self.depth
            cw, cd = max(w * self.u(0.5, 0.7), 3.2), max(d * self.u(0.5, 0.7), 3.2)
            if spec.balconies:
                # Leave room for a 1.2 m balcony inside the colonnade on every side.
                w, d = max(w, 7.6), max(d, 7.6)
                cw, cd = min(cw, w - 4.4), min(cd, d - 4.4)
            self.platform = (0.0, w, 0.0, d)
            x0, y0 = (w - cw) / 2, (d - cd) / 2
            return [Mass(x0, x0 + cw, y0, y0 + cd, 0, spec.storeys, door=True)]
        self.platform = None
        units = spec.units if spec.footprint == "rect" else 1
        return split_footprint(spec.footprint, self.width, self.depth, spec.storeys, units, self.rng)

    def front_facades(self) -> dict[int, int]:
        """For each mass with an entrance: its longest front (-y) facade."""
        front = {}
        for index, mass in enumerate(self.masses):
            if not mass.door:
                continue
            options = [i for i, f in enumerate(self.facades) if f.mass == index and f.side == "-y"]
            front[index] = max(options, key=lambda i: self.facades[i].length)
        return front

    def walls(self) -> None:
        flat = self.spec.roof == "flat"
        for f in self.facades:
            mass = self.masses[f.mass]
            top = self.levels[mass.s1]
            if ((flat and mass.roofed) or not mass.roofed) and self.platform is None:
                top += self.parapet  # a parapet rises around flat roofs and terraces
            self.parts.append(self.facade_part("wall", "wall", f, f.a, f.b, self.base(mass), top, -self.t, 0.0))

    def floors(self) -> None:
        t, slab = self.t, self.slab_t
        if self.platform is not None:
            x0, x1, y0, y1 = self.platform
            self.parts.append(self.part("floor", "plinth", (x0, y0, 0.0), (x1, y1, self.plinth)))
        for mass in self.masses:
            if mass.s0 == 0 and self.platform is None:
                self.parts.append(
                    self.part("floor", "plinth", (mass.x0, mass.y0, 0.0), (mass.x1, mass.y1, self.plinth))
                )
            # A tier's first storey stands on the terrace of the tier below: no slab of its own.
            for s in range(mass.s0 + 1, mass.s1):
                z = self.levels[s]
                self.parts.append(
                    self.part("floor", "slab", (mass.x0 + t, mass.y0 + t, z - slab), (mass.x1 - t, mass.y1 - t, z))
                )
            if not mass.roofed:
                z = self.levels[mass.s1]
                self.parts.append(
                    self.part("floor", "terrace", (mass.x0 + t, mass.y0 + t, z - slab), (mass.x1 - t, mass.y1 - t, z))
                )

    def roof(self) -> None:
        kind = self.spec.roof
        plans = (
            [self.platform]
            if self.platform is not None
            else [(m.x0, m.x1, m.y0, m.y1) for m in self.masses if m.roofed]
        )
        eaves = self.levels[-1]
        overhang = self.u(0.3, 0.6)
        height = None
        for x0, x1, y0, y1 in plans:
            short = min(x1 - x0, y1 - y0)
            if height is None:
                height = self.roof_height(kind, short)  # one pitch for the whole building
            if kind == "flat":
                t = 0.0 if self.platform is not None else self.t
                lo, hi = (x0 + t, y0 + t, eaves), (x1 - t, y1 - t, eaves + self.u(0.25, 0.4))
            elif kind == "dome":
                # The dome box covers its whole mass (no wall is left open to the sky); PCG fits
                # the dome and its drum into it.
                lo, hi = (x0, y0, eaves), (x1, y1, eaves + height)
            else:
                o = 0.15 if kind == "mansard" else overhang
                lo, hi = (x0 - o, y0 - o, eaves), (x1 + o, y1 + o, eaves + height)
            self.parts.append(self.part("roof", "roof", lo, hi))
            self.roofs.append(RoofRecord(x0, x1, y0, y1, eaves, hi[2]))

    # --- the budget ------------------------------------------------------------------------------

    def fit_budget(self) -> None:
        plans = self.plans
        for s in range(self.spec.storeys):  # every storey keeps windows somewhere
            if not any(p.included and s in p.storeys() for p in plans):
                for p in plans:
                    if s in p.storeys():
                        p.included = True
                        break
        order = sorted(
            range(len(plans)),
            key=lambda i: (i not in self.front.values(), not self.facades[i].along_x, -self.facades[i].length),
        )

        def total() -> int:
            return len(self.parts) + len(self.extras) + sum(p.count() for p in plans if p.included)

        def removable(i: int) -> bool:
            others = set().union(*[p.storeys() for j, p in enumerate(plans) if j != i and p.included])
            return plans[i].storeys() <= others

        # Pass 1, the soft target: shed extras and redundant facade glazing, never bay windows.
        while total() > self.target:
            if len(self.extras) > KEEP_EXTRAS:
                self.extras.pop()
                continue
            victim = next((i for i in reversed(order) if plans[i].included and removable(i)), None)
            if victim is None:
                break
            plans[victim].included = False
        # Pass 2, the hard budget: bands before losing facades, then extras down to none.
        while total() > self.budget:
            banding = [
                p
                for p in plans
                if p.included
                and p.mode == "bays"
                and p.count("bays") > p.count("band")
                and p.storeys("bays") <= p.storeys("band")
            ]
            if banding:
                max(banding, key=lambda p: p.count("bays") - p.count("band")).mode = "band"
                continue
            if len(self.extras) > KEEP_EXTRAS:
                self.extras.pop()
                continue
            victim = next((i for i in reversed(order) if plans[i].included and removable(i)), None)
            if victim is not None:
                plans[victim].included = False
                continue
            if self.extras:
                self.extras.pop()
                continue
            raise Infeasible(f"{total()} boxes do not fit in {self.budget}")


def assemble(
    spec: BuildingSpec, rule: FunctionRule, palette: dict[str, tuple[str, str]], rng: np.random.Generator, budget: int
) -> list[Part]:
    parts = Assembler(spec, rule, palette, rng, budget).run()
    # Centre the building on the origin in plan; the ground stays at z = 0.
    lo = np.min([p.lo for p in parts], axis=0)
    hi = np.max([p.hi for p in parts], axis=0)
    cx, cy = float(lo[0] + hi[0]) / 2, float(lo[1] + hi[1]) / 2
    return [
        Part(
            p.category,
            (p.lo[0] - cx, p.lo[1] - cy, p.lo[2]),
            (p.hi[0] - cx, p.hi[1] - cy, p.hi[2]),
            p.style,
            p.material,
        )
        for p in parts
    ]
