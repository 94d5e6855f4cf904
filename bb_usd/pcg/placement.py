"""Where each component's asset goes: the facts PCG reads off the layout, gathered in one
`ComponentInputs` per component, which is also exactly what the inputs hash covers.

- Frame: every asset is modelled in a canonical frame (x along the face, y outward, z up).
  A component's frame turns that by quarter turns about z: its outward side is the face it is
  attached to, for a wall the side with no floor beyond it (`bb_usd.rules.outer_sign`), else
  the side away from the building's centre; its `along` axis is the other
  horizontal axis (for a free-standing part, the longer side of its box). A railing on a
  balcony takes its balcony's frame, so the side it leaves open is the wall's.
- Openings are fitted into their wall (the rules' alignment, enforced in the geometry): clamped
  inside the wall's face and centred in its thickness, so no part pokes out of the wall. The
  same fitted box is the cutter that carves the wall, so every opening fits its part.
- Walls: their cutters, and the overlap they cede to an overlapping wall. Where two walls
  overlap, the overlap belongs to the larger one (then the lower index), so the walls together
  are the union of their boxes with no doubled faces, and each stays its own payload. A wall's
  cladding, standing on its outer face, is also cut back from every other wall it would reach
  into (`abutting_walls`), so at a corner or a junction it stops at the neighbour's face.
- Roofs are fitted to the walls they stand on: seated on their top and spanning their footprint
  plus ROOF_OVERHANG_M. How steep each style at least rises is the parts' business
  (`bb_usd.pcg.parts.fitted_rise`): a gable and a flat roof share these inputs.
- Where two roofs of a building overlap, the overlap belongs to the larger one (then the lower
  index), as with walls; the other roof is trimmed against what the owner really is in its
  selected style (`covering_roofs`). That makes a roof's geometry depend on another
  component's style, so the owner's style is one of its inputs: restyling a roof rebuilds the
  roofs it covers, and a variant switched in a DCC leaves them stale until `bb-usd rebuild`
  (validate says so). Trimming against the owner's box alone would keep every variant
  independent, but cut visible roof away wherever a pitched owner's box is empty.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from bb_usd.layout import OPENINGS, Box, Component, RuleLayout
from bb_usd.rules import outer_sign
from bb_usd.vectors import Vec3, vec3

SNAP_DECIMALS = 3  # 1 mm: the grid box bounds snap to before any boolean
# Cutters overshoot both wall faces (a flush or inset cutter leaves a membrane) by enough to
# clear the cladding on a wall's outer face too.
CUTTER_OVERSHOOT_M = 0.2
ROOF_OVERHANG_M = 0.3
ROOF_SEAT_M = 1.5  # walls whose top is this close to a roof's bottom carry it
ROOF_REACH_M = 1.0  # a roof spans the walls below at most this far beyond its own box
ROOF_MIN_M = 0.1  # a roof box below its walls' top still rises this far above them
MIN_OPENING_M = 0.05
# Quarter turns about +z as exact integer matrices: a float rotation would leave 1e-17 residues.
TURNS = {0: ((1, 0), (0, 1)), 1: ((0, -1), (1, 0)), 2: ((-1, 0), (0, -1)), 3: ((0, 1), (-1, 0))}
# Past the deepest cladding the asset library has (11 cm of rustication or battens on the face).
CLADDING_REACH_M = 0.15


def snapped(values) -> np.ndarray:
    return np.round(np.asarray(values, dtype=np.float64), SNAP_DECIMALS) + 0.0  # + 0.0: no -0.0


def bounds(comp: Component) -> tuple[np.ndarray, np.ndarray]:
    """A box's corners on the 1 mm grid. Everything PCG reads of a box derives from these, never
    from its centre or size directly: the rules put corners on the grid (a centre may sit on a
    half millimetre), and corners read back from a stage's float32 values snap to the same grid,
    so a layout and its stage give the same inputs, bit for bit."""
    centre, half = np.asarray(comp.center_m, dtype=np.float64), np.asarray(comp.size_m, dtype=np.float64) / 2
    return snapped(centre - half), snapped(centre + half)


def centre_of(comp: Component) -> np.ndarray:
    lo, hi = bounds(comp)
    return (lo + hi) / 2


def size_of(comp: Component) -> np.ndarray:
    lo, hi = bounds(comp)
    return hi - lo


def thin_axis(comp: Component) -> int:
    size = size_of(comp)
    return 0 if size[0] <= size[1] else 1


@dataclass(frozen=True)
class Site:
    """What every component's placement may depend on beyond its own box."""

    centre: np.ndarray
    walls: tuple[Component, ...]
    roofs: tuple[Component, ...]
    floors: list[Box]  # the floor slabs, which tell a wall's inside from its outside

    @classmethod
    def of(cls, layout: RuleLayout) -> "Site":
        lo = np.min([bounds(c)[0] for c in layout.components], axis=0)
        hi = np.max([bounds(c)[1] for c in layout.components], axis=0)
        return cls(
            centre=(lo + hi) / 2,
            walls=tuple(c for c in layout.components if c.category == "wall"),
            roofs=tuple(c for c in layout.components if c.category == "roof"),
            floors=[_box(c) for c in layout.components if c.category == "floor"],
        )


def _box(comp: Component) -> Box:
    return Box(category=comp.category, center=comp.center_m, size=comp.size_m)


@dataclass(frozen=True)
class ComponentInputs:
    """Everything a component's geometry is built from, in its local frame: centred on its box's
    snapped centre (within half a millimetre of the prim's own origin).

    `size` is the canonical (w, d, h) the asset fills, `offset` where that canonical box's centre
    sits, `turns` the quarter turns about z from the canonical frame. Walls also carry their
    cutters, the wall boxes they cede, and the other walls their cladding could stand in (within
    CLADDING_REACH_M of their box), as (lo, hi) pairs; roofs the roofs that own their overlap."""

    category: str
    turns: int
    size: tuple[float, float, float]
    offset: tuple[float, float, float]
    cutters: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = field(default=())
    ceded: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = field(default=())
    abutting: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...] = field(default=())
    covering: tuple["CoveringRoof", ...] = field(default=())

    @property
    def framed_size(self) -> tuple[float, float, float]:
        """`size` turned into the component's frame."""
        width, depth, height = self.size
        return (width, depth, height) if self.turns % 2 == 0 else (depth, width, height)

    def to_json(self) -> dict:
        return {
            "category": self.category,
            "turns": self.turns,
            "size": self.size,
            "offset": self.offset,
            "cutters": self.cutters,
            "ceded": self.ceded,
            "abutting": self.abutting,
            "covering": [c.to_json() for c in self.covering],
        }


@dataclass(frozen=True)
class CoveringRoof:
    """A roof that owns its overlap with the roof being built: its selected style, and its own
    inputs, whose frame sits `shift` from the covered roof's."""

    style: str
    inputs: ComponentInputs
    shift: tuple[float, float, float]

    def to_json(self) -> dict:
        return {"style": self.style, "inputs": self.inputs.to_json(), "shift": self.shift}


def quarter_turns(normal_axis: int, outward: int) -> int:
    """Quarter turns about +z that take canonical +y to the outward direction."""
    if normal_axis == 1:
        return 0 if outward > 0 else 2
    return 3 if outward > 0 else 1


def _outward(comp: Component, site: Site, normal: int, reference: Component | None = None) -> int:
    face = comp.attachment.face if comp.attachment else ""
    if len(face) == 2 and face[1] == "xy"[normal]:
        return 1 if face[0] == "+" else -1
    if comp.category == "wall":
        return outer_sign(_box(comp), site.floors, site.centre)
    return 1 if centre_of(reference or comp)[normal] >= site.centre[normal] else -1


def _frame(comp: Component, site: Site, wall: Component | None) -> tuple[int, int]:
    """(normal axis, outward sign) of a component's canonical frame."""
    if wall is not None:
        normal = thin_axis(wall)
        return normal, _outward(comp, site, normal, reference=wall)
    face = comp.attachment.face if comp.attachment else ""
    if len(face) == 2 and face[1] in "xy":
        normal = "xy".index(face[1])
    else:
        normal = thin_axis(comp)
    return normal, _outward(comp, site, normal)


def _canonical(values: np.ndarray, normal: int) -> tuple[float, float, float]:
    along = 1 - normal
    return float(values[along]), float(values[normal]), float(values[2])


def fitted_opening(opening: Component, wall: Component) -> tuple[np.ndarray, np.ndarray]:
    """The opening's box clamped inside its wall's face and spanning the wall's thickness."""
    lo, hi = bounds(opening)
    wlo, whi = bounds(wall)
    normal = thin_axis(wall)
    for axis in (1 - normal, 2):
        lo[axis], hi[axis] = np.clip(lo[axis], wlo[axis], whi[axis]), np.clip(hi[axis], wlo[axis], whi[axis])
        if hi[axis] - lo[axis] < MIN_OPENING_M:  # an opening that only grazes its wall keeps a sliver
            mid = np.clip((lo[axis] + hi[axis]) / 2, wlo[axis] + MIN_OPENING_M / 2, whi[axis] - MIN_OPENING_M / 2)
            lo[axis], hi[axis] = mid - MIN_OPENING_M / 2, mid + MIN_OPENING_M / 2
    lo[normal], hi[normal] = wlo[normal], whi[normal]
    return snapped(lo), snapped(hi)


def attached_openings(wall: Component, layout: RuleLayout) -> list[Component]:
    return [c for c in layout.children(wall.id) if c.category in OPENINGS]


def _overlap(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    return float(np.prod(np.clip(np.minimum(a[1], b[1]) - np.maximum(a[0], b[0]), 0, None)))


def ceded_walls(wall: Component, site: Site) -> list[Component]:
    """The overlapping walls that own the overlap with `wall` (see the module docstring). A wall
    lying wholly inside another keeps its box: ceding would leave nothing of it."""
    box = bounds(wall)
    volume = float(np.prod(box[1] - box[0]))
    rank = lambda c: (-float(np.prod(size_of(c))), site.walls.index(c))  # noqa: E731
    owners = []
    for other in site.walls:
        if other is wall or rank(other) > rank(wall):
            continue
        shared = _overlap(box, bounds(other))
        if shared > 0 and shared < volume - 1e-9:
            owners.append(other)
    return owners


def abutting_walls(wall: Component, site: Site) -> list[Component]:
    """The walls, other than those `wall` cedes to, that come within CLADDING_REACH_M of its
    box: where its cladding, standing on its outer face, could reach into them."""
    lo, hi = bounds(wall)
    reach = (lo - CLADDING_REACH_M, hi + CLADDING_REACH_M)
    owners = ceded_walls(wall, site)
    return [w for w in site.walls if w is not wall and w not in owners and _overlap(reach, bounds(w)) > 0]


def _floats(values) -> Vec3:
    return vec3(float(v) + 0.0 for v in values)  # + 0.0: no -0.0


def _relative(box: tuple[np.ndarray, np.ndarray], centre: np.ndarray) -> tuple[Vec3, Vec3]:
    return _floats(box[0] - centre), _floats(box[1] - centre)


def _wall_inputs(wall: Component, layout: RuleLayout, site: Site) -> ComponentInputs:
    centre = centre_of(wall)
    normal, outward = _frame(wall, site, None)
    cutters = []
    for opening in attached_openings(wall, layout):
        lo, hi = fitted_opening(opening, wall)
        lo[normal] -= CUTTER_OVERSHOOT_M
        hi[normal] += CUTTER_OVERSHOOT_M
        cutters.append(_relative((lo, hi), centre))
    ceded = [_relative(bounds(w), centre) for w in ceded_walls(wall, site)]
    abutting = [_relative(bounds(w), centre) for w in abutting_walls(wall, site)]
    return ComponentInputs(
        "wall",
        quarter_turns(normal, outward),
        _canonical(size_of(wall), normal),
        (0.0, 0.0, 0.0),
        tuple(cutters),
        tuple(ceded),
        tuple(abutting),
    )


def _opening_inputs(comp: Component, wall: Component, site: Site) -> ComponentInputs:
    normal, outward = _frame(comp, site, wall)
    lo, hi = fitted_opening(comp, wall)
    return ComponentInputs(
        comp.category,
        quarter_turns(normal, outward),
        _canonical(hi - lo, normal),
        _floats((lo + hi) / 2 - centre_of(comp)),
    )


def _fitted_roof(roof: Component, site: Site) -> ComponentInputs:
    lo, hi = bounds(roof)
    below = []
    for wall in site.walls:
        wlo, whi = bounds(wall)
        overlaps = np.all(np.minimum(hi[:2], whi[:2]) > np.maximum(lo[:2], wlo[:2]))
        if overlaps and abs(whi[2] - lo[2]) <= ROOF_SEAT_M:
            below.append((wlo, whi))
    if below:
        plan_lo = np.maximum(np.min([b[0][:2] for b in below], axis=0), lo[:2] - ROOF_REACH_M) - ROOF_OVERHANG_M
        plan_hi = np.minimum(np.max([b[1][:2] for b in below], axis=0), hi[:2] + ROOF_REACH_M) + ROOF_OVERHANG_M
        seat = max(b[1][2] for b in below)
        rise = max(hi[2] - seat, ROOF_MIN_M)
        lo = np.array([plan_lo[0], plan_lo[1], seat])
        hi = np.array([plan_hi[0], plan_hi[1], seat + rise])
    size = hi - lo
    normal = 1 if size[0] >= size[1] else 0  # the ridge runs along the longer side
    return ComponentInputs(
        "roof", quarter_turns(normal, 1), _canonical(size, normal), _floats((lo + hi) / 2 - centre_of(roof))
    )


def _roof_reach(roof: Component, inputs: ComponentInputs) -> tuple[np.ndarray, np.ndarray]:
    """Where a roof can stand in any style: its fitted plan, from its seat up as far as a style
    could raise it (no style rises more than its span)."""
    centre = centre_of(roof) + np.asarray(inputs.offset)
    half = np.asarray(inputs.framed_size) / 2
    lo, hi = centre - half, centre + half
    hi[2] += 2 * float(min(half[:2]))
    return lo, hi


def covering_roofs(roof: Component, site: Site) -> list[Component]:
    """The roofs that own their overlap with `roof`: those that could meet it and rank above it
    (the larger fitted plan, then the lower index)."""
    fitted = {r.id: _fitted_roof(r, site) for r in site.roofs}
    area = lambda r: float(fitted[r.id].size[0] * fitted[r.id].size[1])  # noqa: E731
    rank = lambda r: (-area(r), site.roofs.index(r))  # noqa: E731
    reach = _roof_reach(roof, fitted[roof.id])
    return [
        other
        for other in site.roofs
        if other is not roof and rank(other) < rank(roof) and _overlap(reach, _roof_reach(other, fitted[other.id])) > 0
    ]


def _roof_inputs(roof: Component, site: Site) -> ComponentInputs:
    covering = []
    for owner in covering_roofs(roof, site):
        assert owner.style is not None  # bb_usd.pcg.build.all_inputs styles every roof first
        shift = _floats(centre_of(owner) - centre_of(roof))
        covering.append(CoveringRoof(owner.style.family, _fitted_roof(owner, site), shift))
    return replace(_fitted_roof(roof, site), covering=tuple(covering))


def component_inputs(comp: Component, layout: RuleLayout, site: Site) -> ComponentInputs:
    if comp.category == "wall":
        return _wall_inputs(comp, layout, site)
    wall = layout.component(comp.parent) if comp.parent and comp.category in OPENINGS else None
    if wall is not None and wall.category == "wall":
        return _opening_inputs(comp, wall, site)
    if comp.category == "roof":
        return _roof_inputs(comp, site)
    parent = layout.component(comp.parent) if comp.parent else None
    on_balcony = comp.category == "railing" and parent is not None and parent.category == "balcony"
    normal, outward = _frame(parent if on_balcony and parent is not None else comp, site, None)
    return ComponentInputs(
        comp.category, quarter_turns(normal, outward), _canonical(size_of(comp), normal), (0.0, 0.0, 0.0)
    )
