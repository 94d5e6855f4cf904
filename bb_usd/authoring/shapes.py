"""The natural-size geometry of every asset style, for the asset generator (bb_usd.authoring.library).

Each builder takes the style's natural size (w, d, h) and returns an `AssetShape`: its named
sub-components with their stretch rules, and the slice border and stretching axes that PCG
applies (bb_usd.pcg.stretch). A `scale` or `fixed-border` part is a solid modelled here; a
`tile` part is a `TileSpec`, built by bb_usd.pcg.tiles at any size, and a `profile` part (an
arch, a round window) a `ProfileSpec`, drawn by bb_usd.pcg.profiles at any size.

Canonical frame: x along the face (width), y out of the building (+y outward, the wall side is
-y), z up, centred on the box. Openings are rectangular in outline whatever their style, so
the hole carved in a wall fits every style variant of the opening that fills it: an arched
window is an arch in a rectangular frame, with a tympanum in the spandrels.

Why one file past 450 lines: one builder per category, each a branch per style over the same
small set of solid helpers at the top; the builders share those helpers and the canonical
frame, and only the library writer uses them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from manifold3d import CrossSection, Manifold, OpType

from bb_usd.assets.specs import Border, ProfileSpec, TileSpec
from bb_usd.pcg.profiles import SEGMENTS, extrude_xz, rect, ring


@dataclass(frozen=True)
class AssetShape:
    parts: dict[str, tuple[str, Manifold | TileSpec | ProfileSpec]]  # name -> (stretch rule, solid or spec)
    border: Border = field(default_factory=Border)
    stretch_axes: str = "xyz"


# --- primitives (canonical frame) ---------------------------------------------------------------


def box(size, centre=(0.0, 0.0, 0.0)) -> Manifold:
    return Manifold.cube(tuple(float(s) for s in size), True).translate(tuple(float(c) for c in centre))


def union(*solids: Manifold) -> Manifold:
    return Manifold.batch_boolean(list(solids), OpType.Add)


def extrude_yz(outline: CrossSection, length: float) -> Manifold:
    """A profile drawn in the (y, z) plane, run along x over `length`, centred."""
    solid = Manifold.extrude(outline, length)
    return solid.transform(np.array([[0, 0, 1, -length / 2], [1, 0, 0, 0], [0, 1, 0, 0]], dtype=float))


def cylinder_z(radius: float, height: float, centre=(0.0, 0.0, 0.0), top_radius: float | None = None) -> Manifold:
    solid = Manifold.cylinder(height, radius, radius if top_radius is None else top_radius, SEGMENTS, True)
    return solid.translate(tuple(float(c) for c in centre))


def hull(points) -> Manifold:
    return Manifold.hull_points([tuple(float(v) for v in p) for p in points])


# --- openings -----------------------------------------------------------------------------------


def window(
    size,
    *,
    bar: float = 0.06,
    sill: float | None = None,
    head: str = "flat",
    pitch=(0.4, 1.0),
    axes: str = "xz",
    muntin=(0.03, 0.04),
) -> AssetShape:
    w, d, h = size
    sill = bar if sill is None else sill
    glass_d = 0.02
    inner = (-w / 2 + bar, w / 2 - bar, -h / 2 + sill, h / 2 - bar)
    parts: dict = {}
    border = Border(((bar, bar), (0, 0), (sill, bar)))
    if head == "flat":
        parts["frame"] = ("fixed-border", extrude_xz(ring(w, h, bar, sill), d))
        parts["glass"] = (
            "scale",
            box((inner[1] - inner[0], glass_d, inner[3] - inner[2]), (0, 0, (inner[2] + inner[3]) / 2)),
        )
    elif head in ("arch", "round"):
        # Drawn at every size (pcg/profiles.py), so the arch or circle stays one.
        depths = {"frame": d, "arch": d, "glass": glass_d, "tympanum": d / 2}
        pieces = ("arch", "glass", "tympanum") if head == "arch" else ("frame", "glass", "tympanum")
        if head == "arch":
            parts["frame"] = ("fixed-border", extrude_xz(ring(w, h, bar, sill), d))
        for piece in pieces:
            parts[piece] = ("profile", ProfileSpec(head, piece, bar, sill, depths[piece]))
    parts["muntins"] = (
        "tile",
        TileSpec(
            "grid",
            axes=axes,
            pitch=pitch,
            bar=muntin,
            margins=(bar, bar, sill, bar),
            clip="glass" if head != "flat" else "",
        ),
    )
    return AssetShape(parts=parts, border=border, stretch_axes="xz")


def bay(size, *, projection: float, bar: float = 0.08, glass_d: float = 0.02) -> AssetShape:
    """A bay window: a box standing `projection` out of the wall (canonical +y), glazed on its
    front and both sides between corner posts, on a sill board and under a head board, capped by
    its own lean-to roof that rises back to the wall. The rest of the depth, behind, is a frame
    ring that sits in the wall's hole (PCG seats it there: pcg/parts.seat_opening)."""
    w, d, h = size
    wall_y = d / 2 - projection  # the wall's outer face
    rise = min(0.3, 0.2 * h)  # the roof's, inside the box's height
    top = h / 2 - rise  # the bay's body below its roof
    out = wall_y + projection / 2
    posts = [box((bar, bar, top + h / 2), (x * (w / 2 - bar / 2), d / 2 - bar / 2, (top - h / 2) / 2)) for x in (-1, 1)]
    frame = union(
        extrude_xz(ring(w, h, bar, bar), d - projection, (wall_y - d / 2) / 2),
        box((w, projection, bar), (0, out, -h / 2 + bar / 2)),
        box((w, projection, bar), (0, out, top - bar / 2)),
        *posts,
    )
    pane_h, pane_z = top - bar - (-h / 2 + bar), (top - bar + (-h / 2 + bar)) / 2
    glass = union(
        box((w - 2 * bar, glass_d, pane_h), (0, d / 2 - bar / 2, pane_z)),
        *(box((glass_d, projection - bar, pane_h), (x * (w / 2 - bar / 2), out - bar / 2, pane_z)) for x in (-1, 1)),
    )
    roof = extrude_yz(CrossSection([[(wall_y, top), (d / 2, top), (wall_y, h / 2)]]), w)
    parts = {"frame": ("fixed-border", frame), "glass": ("fixed-border", glass), "roof": ("fixed-border", roof)}
    return AssetShape(parts=parts, border=Border(((bar, bar), (0, 0), (bar, bar + rise))), stretch_axes="xz")


def door(size, *, kind: str, bar: float = 0.07) -> AssetShape:
    w, d, h = size
    leaf_d = 0.05
    frame = extrude_xz(ring(w, h, bar, 0.0), d)
    inside = (-w / 2 + bar, w / 2 - bar, -h / 2, h / 2 - bar)
    leaf_box = box((inside[1] - inside[0], leaf_d, inside[3] - inside[2]), (0, 0, (inside[2] + inside[3]) / 2))
    border = Border(((bar, bar), (0, 0), (0, bar)))
    on_leaf = leaf_d / 2 + 0.01 - 0.002
    if kind == "panel":
        parts = {
            "frame": ("fixed-border", frame),
            "leaf": ("scale", leaf_box),
            "panels": (
                "tile",
                TileSpec(
                    "panels",
                    pitch=(0.35, 0.9),
                    bar=(0.0, 0.02),
                    y=on_leaf,
                    margins=(bar + 0.05, bar + 0.05, 0.1, bar + 0.05),
                ),
            ),
        }
    elif kind == "double":
        half = (inside[1] - inside[0]) / 2 - 0.005
        leaves = union(
            box((half, leaf_d, inside[3] - inside[2]), (-(half / 2 + 0.005), 0, (inside[2] + inside[3]) / 2)),
            box((half, leaf_d, inside[3] - inside[2]), (half / 2 + 0.005, 0, (inside[2] + inside[3]) / 2)),
        )
        parts = {
            "frame": ("fixed-border", frame),
            "leaf": ("scale", leaves),
            "panels": (
                "tile",
                TileSpec(
                    "panels",
                    axes="xz",
                    pitch=(0.35, 0.9),
                    bar=(0.0, 0.02),
                    y=on_leaf,
                    margins=(bar + 0.06, bar + 0.06, 0.12, bar + 0.06),
                ),
            ),
        }
    elif kind == "glazed":
        stile, bottom = 0.12, 0.3
        glass_hole = rect(inside[0] + stile, inside[1] - stile, inside[2] + bottom, inside[3] - stile)
        leaf = extrude_xz(rect(*inside) - glass_hole, leaf_d)
        parts = {
            "frame": ("fixed-border", frame),
            "leaf": ("fixed-border", leaf),
            "glass": ("scale", extrude_xz(glass_hole, 0.02)),
        }
        border = Border(((bar + stile, bar + stile), (0, 0), (bottom, bar + stile)))
    elif kind == "roller":
        housing_h = 0.3
        shutter = box(
            (inside[1] - inside[0], leaf_d, inside[3] - inside[2] - housing_h),
            (0, 0, (inside[2] + inside[3] - housing_h) / 2),
        )
        parts = {
            "frame": ("fixed-border", frame),
            "shutter": ("scale", shutter),
            "slats": (
                "tile",
                TileSpec(
                    "grid",
                    axes="z",
                    pitch=(0.08, 0.12),
                    bar=(0.015, 0.012),
                    y=on_leaf - 0.004,
                    margins=(bar, bar, 0.0, bar + housing_h),
                ),
            ),
            "housing": (
                "fixed-border",
                box((inside[1] - inside[0], d * 0.9, housing_h), (0, 0, inside[3] - housing_h / 2)),
            ),
        }
        border = Border(((bar, bar), (0, 0), (0, bar + housing_h)))
    elif kind == "arched":
        parts = {
            "frame": ("fixed-border", frame),
            "leaf": ("profile", ProfileSpec("arch", "leaf", bar, 0.0, leaf_d)),
            "tympanum": ("profile", ProfileSpec("arch", "tympanum", bar, 0.0, d / 2)),
        }
    elif kind == "revolving":
        r = (inside[1] - inside[0]) / 2
        zc, height = (inside[2] + inside[3]) / 2, inside[3] - inside[2]
        slab = box((w, d, h))
        drum = (cylinder_z(r, height, (0, 0, zc)) - cylinder_z(r - 0.02, height + 0.1, (0, 0, zc))) ^ slab
        wings = (
            union(
                box((2 * r - 0.06, 0.03, height - 0.1), (0, 0, zc)), box((0.03, 2 * r - 0.06, height - 0.1), (0, 0, zc))
            )
            ^ slab
        )
        parts = {"frame": ("fixed-border", frame), "glass": ("scale", drum), "wings": ("scale", wings)}
    else:
        raise ValueError(f"unknown door kind {kind!r}")
    return AssetShape(parts=parts, border=border, stretch_axes="xz")


# --- walls ------------------------------------------------------------------------------------


def block(size) -> AssetShape:
    """One `body` that fills the box: the default for a hand-written style entry."""
    return AssetShape(parts={"body": ("scale", box(size))})


def wall(size, decor: str | None = None, spec: TileSpec | None = None) -> AssetShape:
    """The wall body, and optionally cladding tiled on its outer face. PCG carves both."""
    shape = block(size)
    if decor:
        shape.parts[decor] = ("tile", spec)
    return shape


# --- roofs --------------------------------------------------------------------------------------


def roof(size, kind: str) -> AssetShape:
    """Roof solids fill the roof box; the ridge runs along x (PCG turns x to the longer side)."""
    w, d, h = size
    x, y, z0, z1 = w / 2, d / 2, -h / 2, h / 2
    base = [(sx * x, sy * y, z0) for sx in (-1, 1) for sy in (-1, 1)]
    eave = 0.15  # the eaves' fascia: the slopes start this high above the box bottom
    eaves = [(sx * x, sy * y, z0 + eave) for sx in (-1, 1) for sy in (-1, 1)]
    border = Border()
    if kind == "gable":
        parts = {
            "roof": ("scale", hull(base + eaves + [(-x, 0, z1), (x, 0, z1)])),
            "ridge": ("scale", box((w, 0.12, 0.1), (0, 0, z1 - 0.05))),
        }
    elif kind == "hip":
        inset = min(d / 2, w / 2)
        parts = {
            "roof": ("scale", hull(base + eaves + [(-x + inset, 0, z1), (x - inset, 0, z1)])),
            "ridge": ("scale", box((max(w - 2 * inset, 0.1), 0.12, 0.1), (0, 0, z1 - 0.05))),
        }
    elif kind == "shed":
        parts = {
            "roof": (
                "scale",
                hull(base + [(sx * x, -y, z1) for sx in (-1, 1)] + [(sx * x, y, z0 + eave) for sx in (-1, 1)]),
            ),
            "fascia": ("scale", box((w, 0.06, eave * 2), (0, y - 0.03, z0 + eave))),
        }
    elif kind == "pyramid":
        parts = {"roof": ("scale", hull(base + eaves + [(0, 0, z1)]))}
    elif kind == "mansard":
        break_z = z0 + 0.6 * h
        step = 0.18 * min(w, d)
        upper = [(sx * (x - step), sy * (y - step), break_z) for sx in (-1, 1) for sy in (-1, 1)]
        parts = {
            "lower": ("scale", hull(base + upper)),
            "upper": ("scale", hull(upper + [(-x + step + 0.2 * d, 0, z1), (x - step - 0.2 * d, 0, z1)])),
        }
    elif kind == "dome":
        drum_h = 0.3 * h
        r = min(w, d) / 2
        sphere = Manifold.sphere(1.0, SEGMENTS).scale((w / 2 * 0.9, d / 2 * 0.9, h - drum_h))
        dome = sphere.translate((0, 0, z0 + drum_h)) ^ box((w, d, h - drum_h), (0, 0, z0 + drum_h + (h - drum_h) / 2))
        parts = {
            "drum": ("scale", cylinder_z(r, drum_h, (0, 0, z0 + drum_h / 2)).scale((w / (2 * r), d / (2 * r), 1))),
            "dome": ("scale", dome),
        }
    elif kind == "flat":
        parapet_t = 0.25
        deck = box((w, d, 0.3), (0, 0, z0 + 0.15))
        parapet = box((w, d, h), (0, 0, 0)) - box((w - 2 * parapet_t, d - 2 * parapet_t, h), (0, 0, 0.3))
        parts = {"deck": ("scale", deck), "parapet": ("fixed-border", parapet)}
        border = Border(((parapet_t, parapet_t), (parapet_t, parapet_t), (0.3, 0)))
    else:
        raise ValueError(f"unknown roof kind {kind!r}")
    return AssetShape(parts=parts, border=border)


# --- everything else ------------------------------------------------------------------------------


def slab(size, edge: str | None = None) -> AssetShape:
    """Floors and balconies: a slab, with an edge band that keeps its size (plinth moulding,
    balcony fascia, terrace kerb)."""
    w, d, h = size
    if edge is None:
        return AssetShape(parts={"slab": ("scale", box(size))})
    band = 0.1
    body = box((w, d, h - band), (0, 0, -band / 2))
    rim = box((w + 0.0, d, band), (0, 0, h / 2 - band / 2)) - box(
        (w - 2 * band, d - 2 * band, band + 0.01), (0, 0, h / 2 - band / 2)
    )
    return AssetShape(
        parts={"slab": ("scale", body), edge: ("fixed-border", rim)},
        border=Border(((band, band), (band, band), (0, band))),
    )


def railing(size, kind: str) -> AssetShape:
    w, d, h = size
    rail = 0.05
    parts: dict = {"posts": ("tile", TileSpec("posts", pitch=(1.0, 1.8), bar=(0.05, d), margins=(0, 0, 0, rail)))}
    top = box((w, d, rail), (0, 0, h / 2 - rail / 2))
    if kind == "bars":
        parts["handrail"] = ("fixed-border", top)
        parts["bottom_rail"] = ("fixed-border", box((w, d * 0.8, 0.04), (0, 0, -h / 2 + 0.1)))
        parts["balusters"] = (
            "tile",
            TileSpec("grid", axes="x", pitch=(0.1, 0.14), bar=(0.018, 0.018), margins=(0, 0, 0.12, rail)),
        )
        border = Border(((0, 0), (0, 0), (0.12, rail)))
    elif kind == "glass":
        parts["handrail"] = ("fixed-border", top)
        parts["glass"] = ("scale", box((w - 0.1, 0.015, h - rail - 0.05), (0, 0, -rail / 2 + 0.025)))
        border = Border(((0, 0), (0, 0), (0, rail)))
    elif kind == "solid":
        parts = {
            "body": ("scale", box((w, d, h - rail), (0, 0, -rail / 2))),
            "coping": ("fixed-border", box((w, d, rail), (0, 0, h / 2 - rail / 2))),
        }
        border = Border(((0, 0), (0, 0), (0, rail)))
    else:
        raise ValueError(f"unknown railing kind {kind!r}")
    return AssetShape(parts=parts, border=border)


def stair(size, cheeks: bool) -> AssetShape:
    w, d, h = size
    parts: dict = {
        "steps": ("tile", TileSpec("steps", rise=0.18, margins=(0.25 if cheeks else 0, 0.25 if cheeks else 0, 0, 0)))
    }
    if cheeks:
        cheek = extrude_yz(
            CrossSection([[(-d / 2, -h / 2), (d / 2, -h / 2), (d / 2, -h / 2 + 0.15), (-d / 2, h / 2)]]), 0.25
        )
        parts["cheeks"] = (
            "fixed-border",
            union(cheek.translate((-w / 2 + 0.125, 0, 0)), cheek.translate((w / 2 - 0.125, 0, 0))),
        )
    return AssetShape(parts=parts, border=Border(((0.25, 0.25), (0, 0), (0, 0))) if cheeks else Border())


def pillar(size, kind: str) -> AssetShape:
    w, d, h = size
    base_h, cap_h = 0.25, 0.3
    r = min(w, d) / 2
    z0, z1 = -h / 2, h / 2
    if kind == "square":
        base = box((w, d, base_h), (0, 0, z0 + base_h / 2))
        shaft = box((w * 0.8, d * 0.8, h - base_h - cap_h), (0, 0, (z0 + base_h + z1 - cap_h) / 2))
        capital = box((w, d, cap_h), (0, 0, z1 - cap_h / 2))
    else:
        base = union(
            box((w, d, base_h * 0.5), (0, 0, z0 + base_h * 0.25)),
            cylinder_z(r * 0.9, base_h * 0.5, (0, 0, z0 + base_h * 0.75)),
        )
        shaft = cylinder_z(r * 0.75, h - base_h - cap_h, (0, 0, (z0 + base_h + z1 - cap_h) / 2), top_radius=r * 0.65)
        echinus = cylinder_z(r * 0.65, cap_h * 0.5, (0, 0, z1 - cap_h * 0.75), top_radius=r * 0.9)
        capital = union(echinus, box((w, d, cap_h * 0.5), (0, 0, z1 - cap_h * 0.25)))
        if kind == "ionic":
            scroll = Manifold.cylinder(d * 0.9, cap_h * 0.3, cap_h * 0.3, SEGMENTS, True)
            scroll = scroll.rotate((90, 0, 0))
            capital = union(
                capital,
                scroll.translate((-w / 2 + cap_h * 0.3, 0, z1 - cap_h * 0.6)),
                scroll.translate((w / 2 - cap_h * 0.3, 0, z1 - cap_h * 0.6)),
            )
    return AssetShape(
        parts={"base": ("fixed-border", base), "shaft": ("scale", shaft), "capital": ("fixed-border", capital)},
        border=Border(((0, 0), (0, 0), (base_h, cap_h))),
    )


def chimney(size, kind: str) -> AssetShape:
    w, d, h = size
    cap_h = 0.15
    z1 = h / 2
    if kind == "metal_flue":
        flue = cylinder_z(min(w, d) / 2 * 0.6, h - cap_h, (0, 0, -cap_h / 2))
        cowl = cylinder_z(min(w, d) / 2 * 0.95, cap_h, (0, 0, z1 - cap_h / 2), top_radius=0.02)
        return AssetShape(
            parts={"flue": ("scale", flue), "cowl": ("fixed-border", cowl)}, border=Border(((0, 0), (0, 0), (0, cap_h)))
        )
    stack = box((w * 0.9, d * 0.9, h - cap_h), (0, 0, -cap_h / 2))
    cap = box((w, d, cap_h), (0, 0, z1 - cap_h / 2))
    parts: dict = {"stack": ("scale", stack), "cap": ("fixed-border", cap)}
    if kind == "brick_stack":
        pot = cylinder_z(0.09, cap_h, (0, 0, 0))
        parts["cap"] = (
            "fixed-border",
            union(
                box((w, d, cap_h / 2), (0, 0, z1 - cap_h * 0.75)),
                pot.translate((-w / 4, 0, z1 - cap_h / 2)),
                pot.translate((w / 4, 0, z1 - cap_h / 2)),
            ),
        )
    return AssetShape(parts=parts, border=Border(((0, 0), (0, 0), (0, cap_h))))


def awning(size, kind: str) -> AssetShape:
    """The canopy slopes down away from the wall (-y high, +y low)."""
    w, d, h = size
    t = 0.04 if kind != "metal" else 0.12
    x, y, z0, z1 = w / 2, d / 2, -h / 2, h / 2
    if kind == "metal":
        canopy = box((w, d, t), (0, 0, z1 - t / 2))
    else:
        canopy = hull(
            [(sx * x, -y, z) for sx in (-1, 1) for z in (z1 - t, z1)]
            + [(sx * x, y, z) for sx in (-1, 1) for z in (z0 + 0.2, z0 + 0.2 + t)]
        )
    parts: dict = {"canopy": ("scale", canopy)}
    if kind == "fabric":
        parts["valance"] = ("scale", box((w, 0.02, 0.2), (0, y - 0.01, z0 + 0.1)))
    else:
        parts["brackets"] = ("tile", TileSpec("posts", pitch=(0.8, 1.6), bar=(0.04, d), margins=(0.05, 0.05, 0.0, 0.0)))
    return AssetShape(parts=parts)


def _elbow(r: float, bend: float) -> Manifold:
    """A quarter-bend of a tube of radius r about a bend radius: from +z going to -y."""
    tube = CrossSection.circle(r, SEGMENTS // 2).translate((bend, 0))
    quarter = Manifold.revolve(tube, SEGMENTS, 90.0)  # in the xy plane, from +x to +y
    return quarter.rotate((0, -90, 0))


def pipe(size, kind: str) -> AssetShape:
    """A downpipe: the shaft, a bend at the top back to the wall (-y) and a shoe kicking out at
    the foot (+y); both bends keep their size (fixed-border in z)."""
    w, d, h = size
    r = min(w, d) / 2 * 0.8
    bend = 1.4 * r
    z0, z1 = -h / 2, h / 2
    end = bend + r
    if kind == "duct":
        shaft = box((w * 0.9, d * 0.9, h - 2 * end), (0, 0, 0))
        flange = TileSpec("grid", axes="z", pitch=(1.0, 1.6), bar=(0.05, d), margins=(0, 0, end, end))
        caps = union(box((w, d, end), (0, 0, z0 + end / 2)), box((w, d, end), (0, 0, z1 - end / 2)))
        return AssetShape(
            parts={"duct": ("scale", shaft), "ends": ("fixed-border", caps), "flanges": ("tile", flange)},
            border=Border(((0, 0), (0, 0), (end, end))),
        )
    shaft = cylinder_z(r, h - 2 * end, (0, 0, 0))
    parts: dict = {"pipe": ("scale", shaft)}
    if kind == "vent":
        cowl = cylinder_z(r * 1.6, end, (0, 0, z1 - end / 2), top_radius=r * 0.3)
        parts["cowl"] = ("fixed-border", union(cowl, cylinder_z(r, end, (0, 0, z0 + end / 2))))
    else:
        elbow = _elbow(r, bend)
        lo, hi = np.asarray(elbow.bounding_box()[:3]), np.asarray(elbow.bounding_box()[3:])
        top = elbow.translate((0, -lo[1] - (hi[1] - lo[1]) + r, z1 - end - lo[2]))
        shoe = elbow.mirror((0, 0, 1)).mirror((0, 1, 0))
        slo = np.asarray(shoe.bounding_box()[:3])
        shoe = shoe.translate((0, -slo[1] - r, z0 - slo[2]))
        parts["elbows"] = ("fixed-border", union(top, shoe) ^ box((w, d, h)))
    return AssetShape(parts=parts, border=Border(((0, 0), (0, 0), (end, end))))


def accessory(size, kind: str) -> AssetShape:
    w, d, h = size
    z0, z1 = -h / 2, h / 2
    if kind == "rooftop_unit":
        fan_h = 0.15
        return AssetShape(
            parts={
                "housing": ("scale", box((w, d, h - fan_h), (0, 0, -fan_h / 2))),
                "fan": ("fixed-border", cylinder_z(min(w, d) * 0.35, fan_h, (0, 0, z1 - fan_h / 2))),
            },
            border=Border(((0, 0), (0, 0), (0, fan_h))),
        )
    if kind == "antenna":
        return AssetShape(
            parts={
                "mast": ("scale", cylinder_z(0.025, h, (0, 0, 0))),
                "elements": (
                    "tile",
                    TileSpec("grid", axes="z", pitch=(0.3, 0.5), bar=(0.015, 0.015), margins=(0, 0, h * 0.3, 0)),
                ),
            }
        )
    if kind == "dormer":
        wall_h = 0.6 * h
        body = box((w, d, wall_h), (0, 0, z0 + wall_h / 2))
        gable = hull(
            [(sx * w / 2, sy * d / 2, z0 + wall_h) for sx in (-1, 1) for sy in (-1, 1)]
            + [(0, sy * d / 2, z1) for sy in (-1, 1)]
        )
        glass = box((w * 0.6, 0.02, wall_h * 0.6), (0, d / 2 - 0.01 + 0.002, z0 + wall_h * 0.5))
        return AssetShape(parts={"body": ("scale", body), "roof": ("scale", gable), "window": ("scale", glass)})
    if kind == "sign":
        rim = 0.05
        return AssetShape(
            parts={
                "board": ("scale", box((w - 2 * rim, d * 0.8, h - 2 * rim))),
                "frame": ("fixed-border", box((w, d, h)) - box((w - 2 * rim, d + 0.1, h - 2 * rim))),
            },
            border=Border(((rim, rim), (0, 0), (rim, rim))),
        )
    if kind == "lamp":
        bracket = box((0.04, d, 0.04), (0, 0, z1 - 0.1))
        lantern = box((w * 0.6, w * 0.6, h * 0.6), (0, d / 2 - w * 0.3, z1 - 0.12 - h * 0.3))
        return AssetShape(parts={"bracket": ("scale", bracket), "lantern": ("scale", lantern)})
    raise ValueError(f"unknown accessory kind {kind!r}")
