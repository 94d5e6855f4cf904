"""Tiled sub-components: elements that repeat with size instead of stretching.

A tile part is described by a `TileSpec` (stored in its asset's `bb` customData) and built here
at whatever size the component has. The asset generator builds each tile part with the same
function at the asset's natural size, so what a USD browser shows in asset_prims/ is exactly
what PCG makes at that size.

All geometry is in the canonical asset frame: x along the face, y out of it (+y outward),
z up, centred on the box.

Modes:
- `grid`: bars between panes (muntins, mullions, timber beams, courses). The pane counts come
  from `pane_counts`: about one pane per `pitch` metres, pane aspect within ASPECT_RANGE.
- `posts`: an element at each end and at most `pitch[1]` apart (railing posts, brackets).
- `panels`: one raised panel per cell of the same pane grid (door panels).
- `steps`: a flight of steps whose count follows the height at about `rise` per step; the top
  step sits against the wall (-y), the lowest reaches furthest out (+y).
"""

from __future__ import annotations

import math

import numpy as np
from manifold3d import CrossSection, Manifold, OpType

from bb_usd.assets.specs import TileSpec

ASPECT_RANGE = (0.5, 2.0)
PANEL_GAP_M = 0.06
# Elements set on a face sink this far into it, so they touch it instead of floating on it.
EMBED_M = 0.002


def _count_range(length: float, pitch: tuple[float, float]) -> range:
    low = max(1, math.ceil(length / pitch[1] - 1e-9))
    high = max(low, math.floor(length / pitch[0] + 1e-9))
    return range(low, high + 1)


def pane_counts(
    width: float, height: float, pitch: tuple[float, float] = (0.4, 1.0), axes: str = "xz"
) -> tuple[int, int]:
    """Panes across and up: the fewest panes at most `pitch[1]` (and where the size allows, at
    least `pitch[0]`) metres each whose aspect (width / height) stays in ASPECT_RANGE; where no
    count keeps it there, the squarest. Among equally few, the squarest."""
    if width <= 0 or height <= 0:
        return 1, 1
    across = _count_range(width, pitch) if "x" in axes else range(1, 2)
    up = _count_range(height, pitch) if "z" in axes else range(1, 2)

    def cost(counts: tuple[int, int]) -> tuple[int, int, float]:
        nx, nz = counts
        if not ("x" in axes and "z" in axes):
            return 0, nx + nz, 0.0
        aspect = (width / nx) / (height / nz)
        inside = ASPECT_RANGE[0] <= aspect <= ASPECT_RANGE[1]
        return (0 if inside else 1), nx + nz, abs(math.log(aspect))

    return min(((nx, nz) for nx in across for nz in up), key=cost)


def _box(size, centre) -> Manifold:
    return Manifold.cube(tuple(float(s) for s in size), True).translate(tuple(float(c) for c in centre))


def _region(spec: TileSpec, size) -> tuple[float, float, float, float]:
    """x0, x1, z0, z1 of the area the tiles fill."""
    w, _, h = size
    xlo, xhi, zlo, zhi = spec.margins
    return -w / 2 + xlo, w / 2 - xhi, -h / 2 + zlo, h / 2 - zhi


def _depth(spec: TileSpec, size) -> tuple[float, float]:
    """(depth, y centre) of the elements. Cladding stands on the box's +y face; every other tile
    stays inside the box's depth, so muntins in a thin wall are no deeper than the wall."""
    if spec.outer:
        return spec.bar[1], size[1] / 2 + spec.bar[1] / 2 - EMBED_M
    depth = min(spec.bar[1], size[1])
    return depth, float(min(max(spec.y, -size[1] / 2 + depth / 2), size[1] / 2 - depth / 2))


def _grid(spec: TileSpec, size) -> list[Manifold]:
    x0, x1, z0, z1 = _region(spec, size)
    width, height = x1 - x0, z1 - z0
    nx, nz = pane_counts(width, height, spec.pitch, spec.axes)
    bar_w = spec.bar[0]
    bar_d, y = _depth(spec, size)
    bars = [_box((bar_w, bar_d, height), (x0 + i * width / nx, y, (z0 + z1) / 2)) for i in range(1, nx)]
    bars += [_box((width, bar_d, bar_w), ((x0 + x1) / 2, y, z0 + j * height / nz)) for j in range(1, nz)]
    return bars


def _posts(spec: TileSpec, size) -> list[Manifold]:
    x0, x1, z0, z1 = _region(spec, size)
    bar_w = spec.bar[0]
    bar_d, y = _depth(spec, size)
    span = max(x1 - x0 - bar_w, 0.0)
    count = max(2, math.ceil(span / spec.pitch[1] - 1e-9) + 1)
    return [
        _box((bar_w, bar_d, z1 - z0), (x0 + bar_w / 2 + i * span / (count - 1), y, (z0 + z1) / 2)) for i in range(count)
    ]


def _panels(spec: TileSpec, size) -> list[Manifold]:
    x0, x1, z0, z1 = _region(spec, size)
    nx, nz = pane_counts(x1 - x0, z1 - z0, spec.pitch, spec.axes)
    cell_w, cell_h = (x1 - x0) / nx, (z1 - z0) / nz
    gap = min(PANEL_GAP_M, cell_w / 4, cell_h / 4)
    depth, y = _depth(spec, size)
    return [
        _box((cell_w - 2 * gap, depth, cell_h - 2 * gap), (x0 + (i + 0.5) * cell_w, y, z0 + (j + 0.5) * cell_h))
        for i in range(nx)
        for j in range(nz)
    ]


def step_count(height: float, rise: float = 0.18) -> int:
    return max(1, round(height / rise))


def _steps(spec: TileSpec, size) -> list[Manifold]:
    """One solid flight: its side profile (y, z) run along x, so the treads and risers are
    single clean faces."""
    w, d, h = size
    n = step_count(h, spec.rise)
    rise, tread = h / n, d / n
    profile = [(-d / 2, -h / 2), (d / 2, -h / 2)]
    for i in range(n):
        front = d / 2 - i * tread
        profile += [(front, -h / 2 + (i + 1) * rise), (front - tread, -h / 2 + (i + 1) * rise)]
    flight = Manifold.extrude(CrossSection([profile[:-1]]), w)
    # profile (X, Y) = (y, z), extruded along Z = x: rotate into place and centre on x
    return [flight.transform(np.array([[0, 0, 1, -w / 2], [1, 0, 0, 0], [0, 1, 0, 0]], dtype=float))]


BUILDERS = {"grid": _grid, "posts": _posts, "panels": _panels, "steps": _steps}


def through(solid: Manifold) -> Manifold:
    """A thin part's outline (e.g. arched glass, centred on y = 0) run far through y: the clip
    volume for tiles that must stay inside it."""
    lo_y, hi_y = solid.bounding_box()[1], solid.bounding_box()[4]
    return solid.scale((1.0, 4.0 / max(hi_y - lo_y, 1e-6), 1.0))


def build_tiles(spec: TileSpec, size, clip: Manifold | None = None) -> Manifold:
    """The tile part of a box of canonical `size` (w, d, h); empty when the size needs no
    element (a window small enough for one pane has no muntins) or leaves no room inside the
    margins."""
    x0, x1, z0, z1 = _region(spec, size)
    if x1 - x0 <= 0 or z1 - z0 <= 0 or min(size) <= 0:
        return Manifold()
    elements = BUILDERS[spec.mode](spec, size)
    if not elements:
        return Manifold()
    solid = Manifold.batch_boolean(elements, OpType.Add)
    if clip is not None:
        solid = solid ^ through(clip)
    return solid
