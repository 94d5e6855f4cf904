"""Arched and round openings drawn at their fitted size, so their curves stay circular.

A `fixed-border` part keeps its borders and scales its middle, so an arch stretched wider would
become an ellipse. The parts whose outline holds a curve are `profile` parts instead: the asset
declares a `ProfileSpec` for each (its head, its piece, the frame's bar and sill, its depth)
and they are drawn here, at natural size for the asset file and at the target size for a
payload, in the canonical frame (x along the face, z up, centred; y the depth).

Heads, inside the frame's inner rectangle:
- arch: straight sides up to the springing line, then a circular arc to the crown (CLEARANCE_M
  below the top, so the tympanum stays one piece). A
  semicircle where the opening is tall enough; where it is not, a segmental arch (still a
  circle, of radius (half span² + rise²) / (2 rise)) whose rise is ARCH_RISE_SHARE of the inner
  height.
- round: the largest circle the inner rectangle holds (less CLEARANCE_M), centred in it.

Pieces: frame (round: the rectangular ring and the circle's ring), arch (the arc's band, one bar
wide), glass (a window's glazing: the opening less the arch band; round: inside the ring), leaf
(a door's: the whole opening) and tympanum (the inner rectangle less the opening).
"""

from __future__ import annotations

import math

import numpy as np
from manifold3d import CrossSection, Manifold

from bb_usd.assets.specs import ProfileSpec

SEGMENTS = 24  # around a full circle
ARCH_RISE_SHARE = 0.5
_THINNEST_M = 1e-4  # an inner rectangle narrower than this holds no outline
# An arch's crown stops this far below the inner rectangle's top, and a round window's circle
# this far inside it: touching, the tympanum's two spandrels met in one point (and a round
# frame's rings too), which a DCC's weld check flags as co-located points.
CLEARANCE_M = 0.002


def rect(x0: float, x1: float, z0: float, z1: float) -> CrossSection:
    return CrossSection([[(x0, z0), (x1, z0), (x1, z1), (x0, z1)]])


def disc(cx: float, cz: float, r: float) -> CrossSection:
    return CrossSection.circle(r, SEGMENTS).translate((cx, cz))


def extrude_xz(outline: CrossSection, depth: float, y: float = 0.0) -> Manifold:
    """An outline drawn in the (x, z) plane, given thickness `depth` along y around `y`."""
    solid = Manifold.extrude(outline, depth)
    return solid.transform(np.array([[1, 0, 0, 0], [0, 0, -1, y + depth / 2], [0, 1, 0, 0]], dtype=float))


def ring(w: float, h: float, bar: float, sill: float) -> CrossSection:
    """A rectangular frame: the outline w x h less its inside, `sill` deep at the bottom."""
    return rect(-w / 2, w / 2, -h / 2, h / 2) - rect(-w / 2 + bar, w / 2 - bar, -h / 2 + sill, h / 2 - bar)


def arch_outline(x0: float, x1: float, z0: float, centre_z: float, radius: float) -> CrossSection:
    """Sides x0 and x1 from z0 up to where the circle about (centre x, centre_z) of `radius`
    meets them, then that circle's arc over the top."""
    half, cx = (x1 - x0) / 2, (x0 + x1) / 2
    spring = centre_z + math.sqrt(max(radius**2 - half**2, 0.0))
    start = math.atan2(spring - centre_z, half)
    steps = max(2, math.ceil(SEGMENTS * (math.pi - 2 * start) / (2 * math.pi)))
    arc = [
        (cx + radius * math.cos(a), centre_z + radius * math.sin(a))
        for a in np.linspace(start, math.pi - start, steps + 1)[1:-1]
    ]
    return CrossSection([[(x0, z0), (x1, z0), (x1, spring), *arc, (x0, spring)]])


def _arch_pieces(inner: tuple[float, float, float, float], bar: float) -> dict[str, CrossSection]:
    x0, x1, z0, z1 = inner
    half, crown = (x1 - x0) / 2, max(z1 - CLEARANCE_M, (z0 + z1) / 2)
    rise = min(half, ARCH_RISE_SHARE * (crown - z0))
    radius = (half**2 + rise**2) / (2 * rise)
    centre_z = crown - radius
    spring = crown - rise
    opening = arch_outline(x0, x1, z0, centre_z, radius)
    inside = arch_outline(x0 + bar, x1 - bar, z0, centre_z, radius - bar) if half > bar else CrossSection()
    band = (opening - inside) - rect(x0, x1, z0, spring)
    return {"arch": band, "glass": opening - band, "leaf": opening, "tympanum": rect(*inner) - opening}


def _round_pieces(w: float, h: float, inner: tuple[float, float, float, float], bar: float, sill: float):
    x0, x1, z0, z1 = inner
    fits = min(x1 - x0, z1 - z0) / 2
    radius, cz = max(fits - CLEARANCE_M, fits / 2), (z0 + z1) / 2
    glass = disc(0, cz, radius - bar) if radius > bar else CrossSection()
    return {
        "frame": ring(w, h, bar, sill) + (disc(0, cz, radius) - glass),
        "glass": glass,
        "tympanum": rect(*inner) - disc(0, cz, radius),
    }


def build_profile(spec: ProfileSpec, natural, target) -> Manifold:
    """The piece `spec` names, drawn for a box of size `target` (w, d, h); its depth follows
    the box's as the asset's does (natural depth, or less in a thinner wall)."""
    w, d, h = (float(v) for v in target)
    inner = (-w / 2 + spec.bar, w / 2 - spec.bar, -h / 2 + spec.sill, h / 2 - spec.bar)
    depth = spec.depth * d / float(natural[1])
    if inner[1] - inner[0] < _THINNEST_M or inner[3] - inner[2] < _THINNEST_M:  # all frame
        return extrude_xz(ring(w, h, spec.bar, spec.sill), depth) if spec.piece == "frame" else Manifold()
    pieces = _arch_pieces(inner, spec.bar) if spec.head == "arch" else _round_pieces(w, h, inner, spec.bar, spec.sill)
    return extrude_xz(pieces[spec.piece], depth)
