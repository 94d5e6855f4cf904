"""Facade rules: the glazing plan of every facade (a window per bay and storey, or one glazing
band per storey) and balconies with their railings."""

from __future__ import annotations

import numpy as np

from bb_usd.dataset.derivation import Derivation
from bb_usd.dataset.parts import GlazingPlan, Infeasible, subtract


class FacadeRules(Derivation):
    """Rules mixed into `assembly.Assembler`; they read and extend the `Derivation` state."""

    # --- glazing --------------------------------------------------------------------------------

    def glazing_plans(self) -> list[GlazingPlan]:
        spec, rule = self.spec, self.rule
        plans = []
        glass = spec.wall_material == "glass"
        roller_top = getattr(self, "roller_top", None)
        for fi, f in enumerate(self.facades):
            mass = self.masses[f.mass]
            plan = GlazingPlan()
            centres = self.bays(f)
            ww = min(self.window_w, self.bay_step(f) - 0.5)
            doors = [d for d in self.doors if d.facade == fi]
            margin = self.u(0.3, 0.6)
            for s in range(mass.s0, mass.s1):
                floor_z, ceiling = self.levels[s], self.levels[s + 1]
                h = self.heights[s]
                sill = self.sill
                if s == 0 and roller_top is not None:
                    # Clerestory glazing clears the roller doors on every facade alike, so the
                    # ground storey's windows share one sill line.
                    sill = max(sill, roller_top - floor_z + 0.4)
                wh = min(self.window_h, h - sill - 0.4)
                z0, z1 = floor_z + sill, floor_z + sill + wh
                blocked = [(d.u0 - 0.2, d.u1 + 0.2) for d in doors if d.z0 < z1 and d.z1 > z0]
                plan.bays[s] = [
                    (c - ww / 2, c + ww / 2)
                    for c in centres
                    if not any(b0 < c + ww / 2 and b1 > c - ww / 2 for b0, b1 in blocked)
                ]
                plan.bay_z[s] = (z0, z1)
                if glass:
                    bz0, bz1 = floor_z + 0.1, ceiling - 0.35
                    role = "band"
                elif spec.function == "shop" and s == 0 and doors:
                    bz0 = floor_z + self.u(0.3, 0.5)
                    bz1 = min(bz0 + self.u(2.0, 2.4), ceiling - 0.8)
                    role = "shopfront"
                else:
                    bz0, bz1, role = z0, z1, "band"
                blocked = [(d.u0 - 0.3, d.u1 + 0.3) for d in doors if d.z0 < bz1 and d.z1 > bz0]
                plan.band[s] = subtract((f.ua + margin, f.ub - margin), blocked, 0.8)
                plan.band_z[s] = (bz0, bz1)
                plan.band_role[s] = role
                if role == "shopfront":
                    # A shop front is glazed across its ground storey whatever the upper
                    # storeys do, so it stands in for the bays there too.
                    plan.bays[s], plan.bay_z[s], plan.bay_role[s] = plan.band[s], plan.band_z[s], role
                elif s == 0 and "bay" in self.palette and fi in self.front.values():
                    plan.bay_role[s] = "bay"  # a Victorian front's ground-floor windows stand out as bays
            storeys = mass.s1 - mass.s0
            plan.mode = "band" if (rule.banded or glass or len(centres) * storeys > 12) else "bays"
            plan.included = f.along_x or self.rng.random() < rule.side_windows
            plans.append(plan)
        return plans

    def glazing(self) -> None:
        for fi, plan in enumerate(self.plans):
            if not plan.included:
                continue
            f = self.facades[fi]
            for s in sorted(plan.bays):
                if plan.mode == "bays":
                    ranges, (z0, z1), role = plan.bays[s], plan.bay_z[s], plan.bay_role.get(s, "window")
                else:
                    ranges, (z0, z1), role = plan.band[s], plan.band_z[s], plan.band_role[s]
                for u0, u1 in ranges:
                    self.parts.append(self.facade_part("window", role, f, u0, u1, z0, z1, -self.t, 0.0))

    # --- balconies and chimneys (counts fixed by the spec) ---------------------------------------

    def balconies(self) -> None:
        wanted = self.spec.balconies
        if wanted == 0:
            return
        depth = self.u(1.2, 2.0)
        if self.platform is not None:  # stay inside a pavilion's colonnade
            gap = min(self.masses[0].x0 - self.platform[0], self.masses[0].y0 - self.platform[2])
            depth = min(depth, gap - self.pillar_size - 0.2)
        rail = self.u(1.0, 1.1)
        columns = []
        order = sorted(
            range(len(self.facades)),
            key=lambda i: (i not in self.front.values(), not self.facades[i].along_x, -self.facades[i].length),
        )
        for fi in order:
            f = self.facades[fi]
            mass = self.masses[f.mass]
            storeys = [s for s in range(max(1, mass.s0), mass.s1) if not (mass.s0 > 0 and s == mass.s0)]
            if not storeys:
                continue
            step = self.bay_step(f)
            width = float(np.clip(step - 0.3, 2.0, 4.0))
            centres = self.bays(f)
            if step < width + 0.2:  # bays too narrow: space balconies on their own
                n = max(1, int((f.length - 0.4) // (width + 0.3)))
                room = (f.length - 0.4) / n
                centres = [f.ua + 0.2 + (k + 0.5) * room for k in range(n)]
                width = min(width, room - 0.1)
            for c in [centres[i] for i in self.rng.permutation(len(centres))]:
                columns.append((f, c, width, storeys))
        stacked = self.spec.function in ("apartment", "office")
        queue = []
        if stacked:
            for col in columns:
                queue += [(col, s) for s in col[3]]
        else:
            # One balcony per column first, each at its own storey, before any column takes two.
            offsets = [int(self.rng.integers(len(col[3]))) for col in columns]
            rounds = max(len(col[3]) for col in columns) if columns else 0
            for r in range(rounds):
                queue += [
                    (col, col[3][(r + off) % len(col[3])]) for col, off in zip(columns, offsets) if r < len(col[3])
                ]
        placed = 0
        for (f, c, width, _), s in queue:
            if placed == wanted:
                break
            z = self.levels[s]
            slab = self.facade_part(
                "balcony", "balcony", f, c - width / 2, c + width / 2, z - self.u(0.15, 0.25), z, 0.0, depth
            )
            railing = self.facade_part("railing", "railing", f, c - width / 2, c + width / 2, z, z + rail, 0.0, depth)
            if self.free(slab) and self.free(railing):
                self.parts += [slab, railing]
                placed += 1
        if placed < wanted:
            raise Infeasible(f"room for only {placed} of {wanted} balconies")
