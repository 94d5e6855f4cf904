"""Value types shared by the grammar's rule modules: emitted parts, roof and door records, the
glazing plan of a facade, and small interval helpers."""

from __future__ import annotations

from dataclasses import dataclass, field

GAP = 1e-3  # clearance between parts that must not touch


class Infeasible(Exception):
    """The spec cannot be built inside the budget (sample_spec prevents this)."""


@dataclass
class Part:
    category: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    style: str
    material: str


@dataclass
class RoofRecord:
    x0: float
    x1: float
    y0: float
    y1: float
    eaves: float
    top: float


@dataclass
class Door:
    facade: int
    u0: float
    u1: float
    z0: float
    z1: float
    roller: bool = False


@dataclass
class GlazingPlan:
    """Per facade, per storey: the u-ranges and z-range of its windows in both modes."""

    bays: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    bay_z: dict[int, tuple[float, float]] = field(default_factory=dict)
    band: dict[int, list[tuple[float, float]]] = field(default_factory=dict)
    band_z: dict[int, tuple[float, float]] = field(default_factory=dict)
    band_role: dict[int, str] = field(default_factory=dict)
    bay_role: dict[int, str] = field(default_factory=dict)  # where not a plain "window"
    mode: str = "bays"
    included: bool = True

    def count(self, mode: str | None = None) -> int:
        ranges = self.bays if (mode or self.mode) == "bays" else self.band
        return sum(len(r) for r in ranges.values())

    def storeys(self, mode: str | None = None) -> set[int]:
        ranges = self.bays if (mode or self.mode) == "bays" else self.band
        return {s for s, r in ranges.items() if r}


def overlap(p: Part, q: Part) -> bool:
    return all(p.lo[i] < q.hi[i] - GAP and q.lo[i] < p.hi[i] - GAP for i in range(3))


def subtract(
    span: tuple[float, float], holes: list[tuple[float, float]], keep: float = 0.0
) -> list[tuple[float, float]]:
    """The pieces of `span` outside every hole, keeping those longer than `keep`."""
    pieces = [span]
    for h0, h1 in holes:
        nxt = []
        for p0, p1 in pieces:
            if h1 <= p0 or h0 >= p1:
                nxt.append((p0, p1))
                continue
            nxt += [(p0, min(h0, p1)), (max(h1, p0), p1)]
        pieces = nxt
    return [(a, b) for a, b in pieces if b - a > keep]
