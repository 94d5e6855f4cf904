"""Geometry of one component, part by part, in the component's local frame (centred on its box).

The asset's stretch rule decides how each sub-component fills the box:
- `scale`: the part fills the box (inside a frame when the asset also has a fixed-border frame);
- `fixed-border`: a frame whose bars keep FRAME_BORDER_M at any size (doors have no sill bar);
- walls are their slab minus every opening, cut in one `batch_boolean` (see `carve_wall`).
Deeper stretch behaviour (tiles, muntins, roof shapes) belongs to the asset library's PCG.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from manifold3d import Manifold, OpType

from bb_usd.asset_library import AssetStyle
from bb_usd.layout import Component

FRAME_BORDER_M = 0.06
PANE_THICKNESS_M = 0.02
LEAF_THICKNESS_M = 0.05
# Cutters overshoot both wall faces: a flush or inset cutter leaves a sealed membrane.
CUTTER_OVERSHOOT_M = 0.05


@dataclass(frozen=True)
class PartMesh:
    """A triangle mesh of one sub-component. `material` is None when it follows the component's
    material variant, else the fixed material it always takes."""

    name: str
    vertices: np.ndarray     # (n, 3) float64, metres, component-local
    triangles: np.ndarray    # (m, 3) int32
    material: str | None


def box(size, centre=(0.0, 0.0, 0.0)) -> Manifold:
    return Manifold.cube(tuple(float(s) for s in size), True).translate(tuple(float(c) for c in centre))


def to_arrays(solid: Manifold) -> tuple[np.ndarray, np.ndarray]:
    mesh = solid.to_mesh()
    return np.asarray(mesh.vert_properties[:, :3], dtype=np.float64), np.asarray(mesh.tri_verts, dtype=np.int32)


def opening_axes(component: Component, wall: Component | None) -> tuple[int, int]:
    """(along, normal) horizontal axes of an opening: from its wall when attached, else its box."""
    if wall is not None:
        normal = 0 if wall.size_m[0] <= wall.size_m[1] else 1
    else:
        normal = 0 if component.size_m[0] <= component.size_m[1] else 1
    return 1 - normal, normal


def _frame(size: np.ndarray, along: int, normal: int, with_sill: bool, depth: float) -> Manifold:
    width, height = size[along], size[2]
    border = min(FRAME_BORDER_M, 0.25 * width, 0.25 * height)
    bars = []

    def bar(extent_along: float, extent_z: float, offset_along: float, offset_z: float) -> Manifold:
        s, c = np.zeros(3), np.zeros(3)
        s[along], s[normal], s[2] = extent_along, depth, extent_z
        c[along], c[2] = offset_along, offset_z
        return box(s, c)

    bars.append(bar(width, border, 0.0, height / 2 - border / 2))
    bottom = -height / 2
    if with_sill:
        bars.append(bar(width, border, 0.0, bottom + border / 2))
        bottom += border
    side_height = height / 2 - border - bottom
    side_centre = bottom + side_height / 2
    bars.append(bar(border, side_height, -width / 2 + border / 2, side_centre))
    bars.append(bar(border, side_height, width / 2 - border / 2, side_centre))
    return Manifold.batch_boolean(bars, OpType.Add)


def _panel(size: np.ndarray, along: int, normal: int, framed: bool, with_sill: bool, thickness: float) -> Manifold:
    border = min(FRAME_BORDER_M, 0.25 * size[along], 0.25 * size[2]) if framed else 0.0
    s, c = np.zeros(3), np.zeros(3)
    s[along] = size[along] - 2 * border
    bottom = -size[2] / 2 + (border if with_sill else 0.0)
    top = size[2] / 2 - border
    s[2], c[2] = top - bottom, (top + bottom) / 2
    s[normal] = min(thickness, size[normal])
    return box(s, c)


def carve_wall(wall: Component, openings: list[Component]) -> Manifold:
    """The wall slab minus every opening, in the wall's local frame, in one batch_boolean.

    Each cutter is the opening's outer profile in the wall plane and spans the wall's full
    thickness plus CUTTER_OVERSHOOT_M on both sides.
    """
    slab = box(wall.size_m)
    if not openings:
        return slab
    normal = 0 if wall.size_m[0] <= wall.size_m[1] else 1
    centre = np.asarray(wall.center_m)
    cutters = []
    for opening in openings:
        size = np.asarray(opening.size_m, dtype=np.float64)
        size[normal] = wall.size_m[normal] + 2 * CUTTER_OVERSHOOT_M
        offset = np.asarray(opening.center_m) - centre
        offset[normal] = 0.0
        cutters.append(box(size, offset))
    return Manifold.batch_boolean([slab, *cutters], OpType.Subtract)


def build_parts(component: Component, style: AssetStyle, wall: Component | None = None,
                openings: list[Component] = ()) -> list[PartMesh]:
    """Every sub-component mesh of `component` in the style `style`."""
    size = np.asarray(component.size_m, dtype=np.float64)
    along, normal = opening_axes(component, wall)
    framed = "fixed-border" in style.stretch.values()
    with_sill = component.category != "door"
    parts = []
    for name, rule in style.stretch.items():
        if component.category == "wall":
            solid = carve_wall(component, list(openings))
        elif rule == "fixed-border":
            solid = _frame(size, along, normal, with_sill, depth=size[normal])
        elif framed:
            thickness = PANE_THICKNESS_M if component.category == "window" else LEAF_THICKNESS_M
            solid = _panel(size, along, normal, True, with_sill, thickness)
        else:
            solid = box(size)
        vertices, triangles = to_arrays(solid)
        parts.append(PartMesh(name=name, vertices=vertices, triangles=triangles,
                              material=style.fixed_materials.get(name)))
    return parts
