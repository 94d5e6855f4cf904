"""The entrance rules: facade bays (CGA repeat), doors, entrance steps, porches, a temple's
portico and a pavilion's colonnade."""

from __future__ import annotations

import numpy as np

from bb_usd.dataset.derivation import Derivation
from bb_usd.dataset.parts import Door
from bb_usd.dataset.shapes import Facade


class EntranceRules(Derivation):
    """Rules mixed into `assembly.Assembler`; they read and extend the `Derivation` state."""

    # --- entrance: doors, stairs, porch ----------------------------------------------------------

    def entrances(self) -> None:
        spec, rule = self.spec, self.rule
        for unit, (_mass, fi) in enumerate(sorted(self.front.items())):
            f = self.facades[fi]
            centres = self.bays(f)
            step = self.bay_step(f)
            room = step - 0.4
            if spec.function in ("house", "shop"):
                k = int(self.rng.integers(len(centres)))
            elif spec.function == "townhouse":
                k = 0 if unit % 2 == 0 else len(centres) - 1
            else:
                k = len(centres) // 2
            if rule.door == "roller":
                # A factory front: roller doors, and a personnel door in another bay.
                self.roller_doors(fi, centres, k, room)
                door = self.add_door(
                    fi, centres[(k + 1) % len(centres)], min(self.u(0.9, 1.0), room), 2.1, "service_door"
                )
            else:
                door = self.standard_door(fi, centres, k, room)
            if spec.has_stair:
                self.stair(f, door)
            if spec.has_porch and unit == 0:
                self.porch(f, door)

    def standard_door(self, fi: int, centres: list[float], k: int, room: float) -> Door:
        """Doors follow the dimensions table: single 0.9-1.0 x 2.1, double about 1.8 x 2.2,
        a shop door up to 2.4 tall; a bay too narrow for the door gets a narrower one."""
        spec, kind = self.spec, self.rule.door
        if kind == "double":
            w, h = self.u(1.8, 2.0), self.u(2.2, 2.8 if spec.function == "church" else 2.3)
        elif kind == "shop":
            w, h = self.u(1.0, 1.2), self.u(2.2, 2.4)
        else:
            w, h = self.u(0.9, 1.0), 2.1
        w = min(w, room)
        h = min(h, self.heights[0] - 0.4)
        return self.add_door(fi, centres[k], w, h, "door")

    def add_door(self, fi: int, c: float, w: float, h: float, role: str, roller: bool = False) -> Door:
        f = self.facades[fi]
        z0 = self.levels[0]
        self.parts.append(self.facade_part("door", role, f, c - w / 2, c + w / 2, z0, z0 + h, -self.t, 0.0))
        door = Door(fi, c - w / 2, c + w / 2, z0, z0 + h, roller)
        self.doors.append(door)
        return door

    def roller_doors(self, fi: int, centres: list[float], k: int, room: float) -> None:
        count = 1 if len(centres) < 3 or self.rng.random() < 0.5 else 2
        picks = [k] if count == 1 else [k, (k + 2) % len(centres)]
        h = min(self.u(3.0, 4.5), self.heights[0] - 2.2)
        for j in dict.fromkeys(picks):
            w = min(self.u(2.5, 5.0), room - 0.2)
            self.add_door(fi, centres[j], w, h, "roller_door", roller=True)
        self.roller_top = self.levels[0] + h

    def stair(self, f: Facade, door: Door) -> None:
        """Entrance steps up to the raised ground floor: rise 0.15-0.18, tread 0.28-0.30."""
        steps = max(2, round(self.plinth / self.u(0.15, 0.18)))
        self.stair_depth = steps * self.u(0.28, 0.30)
        if self.portico:
            self.stair_span = (f.ua, f.ub)  # a stepped plinth across the whole portico
            return  # built with the portico, which sets its depth
        c = (door.u0 + door.u1) / 2
        w = min(door.u1 - door.u0 + self.u(0.4, 1.2), f.ub - f.ua)
        c = float(np.clip(c, f.ua + w / 2, f.ub - w / 2))
        self.stair_span = (c - w / 2, c + w / 2)
        n0 = 0.0
        if self.platform is not None:  # a pavilion's steps climb to its platform edge
            n0 = f.plane - self.platform[2]
        self.parts.append(
            self.facade_part("stair", "stair", f, c - w / 2, c + w / 2, 0.0, self.plinth, n0, n0 + self.stair_depth)
        )

    def porch(self, f: Facade, door: Door) -> None:
        if self.platform is not None:
            return  # a pavilion's colonnade is its porch (pillars())
        if self.portico:
            return self.portico_front(f)
        size = self.u(0.3, 0.5)
        stair_d = self.stair_depth if self.spec.has_stair else 0.0
        stair_w = (self.stair_span[1] - self.stair_span[0]) if self.spec.has_stair else 0.0
        depth = max(self.u(1.5, 3.0), stair_d + size + 0.2)
        width = max(self.u(2.5, 4.5), stair_w + 2 * size + 0.4, door.u1 - door.u0 + 2 * size + 0.6)
        width = min(width, f.ub - f.ua)
        c = float(np.clip((door.u0 + door.u1) / 2, f.ua + width / 2, f.ub - width / 2))
        z_roof = self.levels[0] + max(self.u(2.6, 3.0), door.z1 - self.levels[0] + 0.4)
        z_roof = min(z_roof, self.levels[1] - 0.3) if len(self.levels) > 2 else z_roof
        roof_h = self.u(0.25, 0.35) if self.spec.roof == "flat" else self.u(0.6, 1.2)
        self.parts.append(
            self.facade_part("roof", "roof", f, c - width / 2, c + width / 2, z_roof, z_roof + roof_h, 0.0, depth)
        )
        count = 2 if width < 4.0 else 4
        for k in range(count):
            u = c - width / 2 + size / 2 + k * (width - size) / (count - 1)
            self.parts.append(
                self.facade_part("pillar", "pillar", f, u - size / 2, u + size / 2, 0.0, z_roof, depth - size, depth)
            )

    def portico_front(self, f: Facade) -> None:
        """A temple front: a colonnade across the facade carrying a pediment at the eaves."""
        size = self.u(0.5, 0.8)
        depth = self.u(2.5, 4.0)
        u0, u1 = f.ua + 0.2, f.ub - 0.2
        count = int(np.clip(round((u1 - u0) / self.u(2.0, 3.5)) + 1, 4, 8))
        count -= count % 2  # an even count leaves a central opening
        eaves = self.levels[-1]
        bottom = 0.0
        if self.spec.has_stair:
            # The stepped plinth carries the columns, and runs on in front of them as steps.
            self.parts.append(
                self.facade_part("stair", "stair", f, u0, u1, 0.0, self.plinth, 0.0, depth + self.stair_depth)
            )
            bottom = self.plinth
        roof_h = min(self.roof_height("gable", u1 - u0), 3.0)
        self.parts.append(self.facade_part("roof", "roof", f, u0, u1, eaves, eaves + roof_h, 0.0, depth))
        for k in range(count):
            u = u0 + size / 2 + k * (u1 - u0 - size) / (count - 1)
            self.parts.append(
                self.facade_part("pillar", "pillar", f, u - size / 2, u + size / 2, bottom, eaves, depth - size, depth)
            )

    def colonnade(self, platform: tuple[float, float, float, float]) -> None:
        """A pavilion's pillars around the edge of its platform (x0, x1, y0, y1), 2-3.5 m apart,
        carrying the roof."""
        x0, x1, y0, y1 = platform
        size = self.pillar_size = self.u(0.3, 0.5)
        kx = int(np.clip(round((x1 - x0) / self.u(2.5, 3.5)), 1, 3))
        ky = int(np.clip(round((y1 - y0) / self.u(2.5, 3.5)), 1, 3))
        points = set()
        for i in range(kx + 1):
            for j in range(ky + 1):
                if i in (0, kx) or j in (0, ky):
                    points.add((i, j))
        for i, j in sorted(points):
            cx = x0 + size / 2 + 0.1 + i * (x1 - x0 - size - 0.2) / kx
            cy = y0 + size / 2 + 0.1 + j * (y1 - y0 - size - 0.2) / ky
            self.parts.append(
                self.part(
                    "pillar",
                    "pillar",
                    (cx - size / 2, cy - size / 2, self.plinth),
                    (cx + size / 2, cy + size / 2, self.levels[-1]),
                )
            )
