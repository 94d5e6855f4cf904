"""Roof and wall accessories: chimneys (a count the spec fixes), then optional extras: awnings,
signs, lamps, downpipes, a factory's ducts and vents, rooftop units, antennas and dormers."""

from __future__ import annotations

from bb_usd.dataset.derivation import Derivation
from bb_usd.dataset.parts import Door, Infeasible
from bb_usd.dataset.shapes import Facade


class AccessoryRules(Derivation):
    """Rules mixed into `assembly.Assembler`; they read and extend the `Derivation` state."""

    def chimneys(self) -> None:
        wanted = self.spec.chimneys
        if wanted == 0:
            return
        size = self.u(0.5, 1.0)
        tall = self.spec.function == "warehouse" and self.palette["chimney"][0] == "metal_flue"
        candidates = []
        for roof in sorted(self.roofs, key=lambda r: -(r.x1 - r.x0) * (r.y1 - r.y0)):
            along_x = (roof.x1 - roof.x0) >= (roof.y1 - roof.y0)
            length = (roof.x1 - roof.x0) if along_x else (roof.y1 - roof.y0)
            short = (roof.y1 - roof.y0) if along_x else (roof.x1 - roof.x0)
            cols = max(1, int((length - 2.0) // 1.4))
            rows = (
                [0.0]
                if short < 3.0
                else ([-0.2 * short, 0.2 * short] if short < 4.5 else [-0.25 * short, 0.0, 0.25 * short])
            )
            # Ends first, then the middle: chimneys sit at gable ends before they crowd the ridge.
            col_order = sorted(range(cols), key=lambda k: (min(k, cols - 1 - k), k))
            for k in col_order:
                for r in rows:
                    a = (roof.x0 if along_x else roof.y0) + 1.0 + (k + 0.5) * (length - 2.0) / cols
                    b = (roof.y0 + roof.y1) / 2 + r if along_x else (roof.x0 + roof.x1) / 2 + r
                    candidates.append((roof, a, b) if along_x else (roof, b, a))
        placed = 0
        for roof, cx, cy in candidates:
            if placed == wanted:
                break
            above = self.u(3.0, 6.0) if tall else (self.u(1.0, 2.0) if self.spec.roof == "flat" else self.u(0.6, 1.0))
            part = self.part(
                "chimney",
                "chimney",
                (cx - size / 2, cy - size / 2, roof.eaves),
                (cx + size / 2, cy + size / 2, roof.top + above),
            )
            if self.add_if_free(part, ignore=("wall", "floor", "roof")):
                placed += 1
        if placed < wanted:
            raise Infeasible(f"room for only {placed} of {wanted} chimneys")

    # --- optional extras -------------------------------------------------------------------------

    def add_extras(self) -> None:
        function = self.spec.function
        main = self.facades[self.front[min(self.front)]]
        main_door = next(d for d in self.doors if self.facades[d.facade] is main and not d.roller)
        if function == "shop":
            self.shop_awnings(main)
            self.sign(main, main_door)
        if function == "warehouse":
            self.industrial_pipes()
        if function in ("office", "school"):
            self.sign(main, main_door)
        if (
            function in ("apartment", "office", "school", "house", "villa", "townhouse")
            and not self.spec.has_porch
            and self.rng.random() < 0.5
        ):
            self.door_awning(main, main_door)
        if self.rng.random() < 0.6:
            self.lamp(main, main_door)
        self.roof_accessories()
        self.downpipes()

    def shop_awnings(self, f: Facade) -> None:
        z0 = self.levels[0] + self.u(2.4, 3.0)
        z1 = z0 + self.u(0.3, 0.6)
        depth = self.u(1.0, 2.0)
        centres = self.bays(f)
        step = self.bay_step(f)
        if self.rng.random() < 0.4 or len(centres) == 1:
            spans = [(f.ua + 0.3, f.ub - 0.3)]
        else:
            spans = [(c - step / 2 + 0.15, c + step / 2 - 0.15) for c in centres]
        for u0, u1 in spans:
            self.add_if_free(self.facade_part("awning", "awning", f, u0, u1, z0, z1, 0.0, depth), extra=True)
        self.awning_top = z1

    def door_awning(self, f: Facade, door: Door) -> None:
        z0 = max(self.levels[0] + 2.4, door.z1 + 0.2)
        part = self.facade_part(
            "awning", "awning", f, door.u0 - 0.4, door.u1 + 0.4, z0, z0 + self.u(0.2, 0.4), 0.0, self.u(1.0, 1.5)
        )
        self.add_if_free(part, extra=True)

    def sign(self, f: Facade, door: Door) -> None:
        z0 = max(self.levels[0] + 2.9, getattr(self, "awning_top", 0.0) + 0.1, door.z1 + 0.3)
        w = self.u(1.0, 2.0)
        c = (door.u0 + door.u1) / 2 if self.spec.function != "shop" else (f.ua + f.ub) / 2
        part = self.facade_part(
            "accessory", "sign", f, c - w / 2, c + w / 2, z0, z0 + self.u(0.4, 0.8), 0.0, self.u(0.1, 0.2)
        )
        self.add_if_free(part, extra=True)

    def lamp(self, f: Facade, door: Door) -> None:
        z = self.levels[0] + 2.0
        u = door.u1 + 0.4 if self.rng.random() < 0.5 else door.u0 - 0.7
        if u < f.ua + 0.1 or u + 0.3 > f.ub - 0.1:
            return
        part = self.facade_part("accessory", "lamp", f, u, u + 0.3, z, z + self.u(0.4, 0.6), 0.0, 0.3)
        self.add_if_free(part, extra=True)

    def downpipes(self) -> None:
        count = int(self.rng.integers(0, 3)) if self.spec.function != "warehouse" else 2
        fronts = [f for f in self.facades if f.along_x]
        for k in range(count):
            f = fronts[int(self.rng.integers(len(fronts)))]
            mass = self.masses[f.mass]
            d = self.u(0.1, 0.2)
            u = f.ua + 0.05 if k % 2 == 0 else f.ub - 0.05 - d
            part = self.facade_part("pipe", "downpipe", f, u, u + d, self.base(mass), self.levels[mass.s1], 0.0, d)
            self.add_if_free(part, extra=True)

    def industrial_pipes(self) -> None:
        """A factory's services: ducts up a side wall and vents on the roof."""
        sides = [f for f in self.facades if not f.along_x]
        for k in range(int(self.rng.integers(1, 3))):
            f = sides[k % len(sides)]
            d = self.u(0.15, 0.2)
            u = f.ua + (f.ub - f.ua) * self.u(0.2, 0.8)
            part = self.facade_part(
                "pipe", "duct", f, u, u + d, self.u(0.3, 0.8), self.levels[-1] + self.u(0.5, 1.5), 0.0, d
            )
            self.add_if_free(part, extra=True, ignore=("wall", "floor", "roof"))
        roof = self.roofs[0]
        for _ in range(int(self.rng.integers(1, 4))):
            d = self.u(0.1, 0.2)
            cx, cy = self.u(roof.x0 + 1, roof.x1 - 1), self.u(roof.y0 + 1, roof.y1 - 1)
            part = self.part(
                "pipe",
                "vent",
                (cx - d / 2, cy - d / 2, roof.top - 0.2),
                (cx + d / 2, cy + d / 2, roof.top + self.u(0.6, 1.2)),
            )
            self.add_if_free(part, extra=True, ignore=("wall", "floor", "roof"))

    def roof_accessories(self) -> None:
        kind, function = self.spec.roof, self.spec.function
        roof = self.roofs[0]
        if kind == "flat" and function in ("office", "apartment", "warehouse", "shop", "school"):
            for _ in range(int(self.rng.integers(1, 4))):
                w, d, h = self.u(1.0, 3.0), self.u(1.0, 3.0), self.u(1.0, 2.0)
                if roof.x1 - roof.x0 < w + 2.5 or roof.y1 - roof.y0 < d + 2.5:
                    break
                cx = self.u(roof.x0 + 1.2 + w / 2, roof.x1 - 1.2 - w / 2)
                cy = self.u(roof.y0 + 1.2 + d / 2, roof.y1 - 1.2 - d / 2)
                part = self.part(
                    "accessory",
                    "rooftop_unit",
                    (cx - w / 2, cy - d / 2, roof.top),
                    (cx + w / 2, cy + d / 2, roof.top + h),
                )
                self.add_if_free(part, extra=True, ignore=("wall", "floor", "roof"))
        if kind in ("gable", "hip", "mansard") and function in (
            "house",
            "villa",
            "townhouse",
            "apartment",
            "school",
            "shop",
        ):
            self.dormers()
        if self.rng.random() < 0.3:
            d = self.u(0.1, 0.3)
            cx, cy = (roof.x0 + roof.x1) / 2 + self.u(-1, 1), (roof.y0 + roof.y1) / 2
            part = self.part(
                "accessory",
                "antenna",
                (cx - d / 2, cy - d / 2, roof.top - 0.1),
                (cx + d / 2, cy + d / 2, roof.top + self.u(1.0, 2.0)),
            )
            self.add_if_free(part, extra=True, ignore=("wall", "floor", "roof"))

    def dormers(self) -> None:
        """Dormers on the front slope, over the top storey's bays; three at most per building."""
        left = 3
        for mass_index, fi in sorted(self.front.items()):
            mass, f = self.masses[mass_index], self.facades[fi]
            if not mass.roofed or mass.width < mass.depth:
                continue
            roof = next(r for r in self.roofs if r.x0 == mass.x0 and r.y0 == mass.y0)
            rise = roof.top - roof.eaves
            if rise < 2.0:
                continue
            centres = self.bays(f)
            count = int(self.rng.integers(1, min(3, len(centres)) + 1))
            count, left = min(count, left), left - min(count, left)
            if count == 0:
                break
            picks = sorted(self.rng.choice(len(centres), size=count, replace=False))
            w, d = self.u(1.2, 1.8), min(self.u(1.2, 2.0), mass.depth / 2 - 0.8)
            h = min(self.u(1.4, 2.0), rise - 0.4)
            for k in picks:
                c = centres[int(k)]
                z0 = roof.eaves + 0.2
                part = self.part(
                    "accessory", "dormer", (c - w / 2, mass.y0 + 0.4, z0), (c + w / 2, mass.y0 + 0.4 + d, z0 + h)
                )
                self.add_if_free(part, extra=True, ignore=("wall", "floor", "roof"))
