"""Geometry of one component in one style, part by part, in the component's local frame.

    asset parts at natural size --stretch rules--> canonical box --quarter turns--> component frame

A railing box as deep as a balcony is built as several such runs (`railing_runs`); a door or
window fitted through its wall's thickness is set back toward the outer face, or a bay stood
out of it (`seat_opening`).
`scale` and `fixed-border` parts are the asset's own meshes moved by bb_usd.pcg.stretch; `tile`
parts are rebuilt at the new size by bb_usd.pcg.tiles, and `profile` parts (arches, round
windows) by bb_usd.pcg.profiles, so their curves stay circles. A wall's parts are then carved: one
`batch_boolean` per part subtracts every cutter and every ceded wall box at once. The faces a
cutter leaves behind (the reveals) keep their provenance through Manifold's original ids and
are recorded as a `reveals` face subset of the wall body, which takes the wall's material. The
slivers booleans leave are then removed, the mesh kept closed (bb_usd.pcg.clean).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from manifold3d import Manifold, Mesh, OpType

from bb_usd.assets.library import AssetStyle
from bb_usd.errors import InputError
from bb_usd.layout import OPENINGS
from bb_usd.pcg.asset_uvs import asset_uvs
from bb_usd.pcg.clean import drop_degenerate
from bb_usd.pcg.placement import CUTTER_OVERSHOOT_M, TURNS, ComponentInputs
from bb_usd.pcg.profiles import build_profile
from bb_usd.pcg.stretch import stretch_vertices, target_size
from bb_usd.pcg.tiles import build_tiles

REVEALS = "reveals"
# A roof rises at least this share of its asset's own pitch (natural height over its shorter plan
# side), so a gable squashed by the sampler still reads as pitched (0.26 of its span) while a flat
# roof's parapet keeps the box's height down to 0.06 of the span: one pitch for every style had
# raised a 10 m flat roof's parapet to 2.6 m.
ROOF_MIN_PITCH_SHARE = 0.6
# A flat roof is a deck inside a parapet, and a parapet has a height of its own, not a pitch: the
# grammar's flat roofs are 0.25 to 0.4 m boxes inside walls rising about a metre above them. The
# model often draws its roof box as tall as a pitched roof's (2 to 4 m) and the planner may still
# name it flat, which built a black box storeys tall; the parapet stops at this height.
FLAT_ROOF_MOST_M = 1.2
# A railing asset is one straight run, a few centimetres deep. A railing box deeper than this is
# a balcony's enclosure (every grammar railing takes its balcony's plan, and so does the
# attachment step's): stretched as one run it read as a dark plate lying on the balcony.
RAILING_RUN_DEEPEST_M = 0.4
FLUSH_M = 1e-6  # a ceded box within this of a face of its wall reaches that face


@dataclass(frozen=True)
class PartMesh:
    """A triangle mesh of one sub-component. `material` is None when it follows the component's
    material variant, else the fixed material it always takes. `subsets` names face groups."""

    name: str
    vertices: np.ndarray  # (n, 3) float64, metres, component-local
    triangles: np.ndarray  # (m, 3) int32
    material: str | None
    subsets: dict[str, np.ndarray] = field(default_factory=dict)
    asset_uvs: np.ndarray | None = None  # (3 * m, 2) face-varying `st1` (bb_usd.pcg.asset_uvs)


def box(lo, hi) -> Manifold:
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return Manifold.cube(tuple((hi - lo).tolist()), True).translate(tuple(((lo + hi) / 2).tolist()))


def to_manifold(vertices: np.ndarray, triangles: np.ndarray, where: str) -> Manifold:
    solid = Manifold(
        Mesh(
            vert_properties=np.ascontiguousarray(vertices, dtype=np.float32),
            tri_verts=np.ascontiguousarray(triangles, dtype=np.uint32),
        )
    )
    if solid.status().name != "NoError":
        raise InputError(f"{where}: not a closed manifold mesh ({solid.status().name})")
    return solid


def placed(solid: Manifold, inputs: ComponentInputs) -> Manifold:
    (a, b), (c, d) = TURNS[inputs.turns]
    ox, oy, oz = inputs.offset
    return solid.transform(np.array([[a, b, 0, ox], [c, d, 0, oy], [0, 0, 1, oz]], dtype=np.float64))


def stretched_parts(style: AssetStyle, size) -> dict[str, Manifold]:
    """Every sub-component of `style` filling a canonical box of `size`, in the asset's order."""
    natural = np.asarray(style.size_ratio, dtype=np.float64)
    target = target_size(natural, np.asarray(size, dtype=np.float64), style.stretch_axes)
    solids: dict[str, Manifold] = {}
    for name, (vertices, triangles) in style.part_meshes().items():
        moved = stretch_vertices(vertices, style.stretch[name], natural, target, style.border)
        solids[name] = to_manifold(moved, triangles, f"{style.path}: sub-component {name!r}")
    for name, profile in style.profiles.items():
        solids[name] = build_profile(profile, natural, target)
    for name, spec in style.tiles.items():
        solids[name] = build_tiles(spec, tuple(target), solids.get(spec.clip) if spec.clip else None)
    return {name: solids[name] for name in style.stretch}


def through_faces(lo, hi, inputs: ComponentInputs) -> tuple[np.ndarray, np.ndarray]:
    """A ceded box carried CUTTER_OVERSHOOT_M past each face of the component's own box that it
    reaches. Flush with a face, Manifold keeps the coplanar face and leaves a zero-thickness
    membrane of the ceded volume (co-located points a DCC's weld check flags). Only the body
    is carved so: it lies within its box, and the overshoot cuts nothing else of it."""
    centre, half = np.asarray(inputs.offset), np.asarray(inputs.framed_size) / 2
    own_lo, own_hi = centre - half, centre + half
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    lo = np.where(lo <= own_lo + FLUSH_M, np.minimum(lo, own_lo - CUTTER_OVERSHOOT_M), lo)
    hi = np.where(hi >= own_hi - FLUSH_M, np.maximum(hi, own_hi + CUTTER_OVERSHOOT_M), hi)
    return lo, hi


def carve(
    solid: Manifold, inputs: ComponentInputs, cladding: bool = False, covers: Sequence[Manifold] = ()
) -> tuple[Manifold, set[int]]:
    """`solid` minus every cutter and ceded wall box (and, for a cladding part, every abutting
    wall's box) and every covering roof's envelope, in one batch_boolean; also the cutters'
    original ids, which mark the reveal faces they leave. The body never loses an abutting
    wall's box: the two would both give up their shared volume and leave a hole."""
    cutters = [box(lo, hi).as_original() for lo, hi in inputs.cutters]
    if cladding:
        walls = [box(lo, hi) for lo, hi in (*inputs.ceded, *inputs.abutting)]
    else:
        walls = [box(*through_faces(lo, hi, inputs)) for lo, hi in inputs.ceded]
    tools = cutters + walls + list(covers)
    if not tools or solid.is_empty():
        return solid, set()
    return Manifold.batch_boolean([solid, *tools], OpType.Subtract), {c.original_id() for c in cutters}


def _arrays(solid: Manifold) -> tuple[np.ndarray, np.ndarray, Manifold]:
    mesh = solid.to_mesh()
    return (
        np.asarray(mesh.vert_properties[:, :3], dtype=np.float64),
        np.asarray(mesh.tri_verts, dtype=np.int32).reshape(-1, 3),
        mesh,
    )


def _faces_from(mesh, original_ids: set[int]) -> np.ndarray:
    """Faces of a boolean result that came from the solids with `original_ids`."""
    starts = np.asarray(mesh.run_index, dtype=np.int64) // 3
    ids = np.asarray(mesh.run_original_id, dtype=np.int64)
    faces = [np.arange(starts[i], starts[i + 1]) for i in range(len(ids)) if int(ids[i]) in original_ids]
    return np.concatenate(faces).astype(np.int32) if faces else np.zeros(0, np.int32)


def fitted_rise(inputs: ComponentInputs, style: AssetStyle) -> ComponentInputs:
    """A roof's inputs with their height, from the seat, at least ROOF_MIN_PITCH_SHARE of the
    style's own pitch times the shorter span, and a flat roof's at most FLAT_ROOF_MOST_M."""
    natural = np.asarray(style.size_ratio, dtype=np.float64)
    width, depth, height = inputs.size
    least = ROOF_MIN_PITCH_SHARE * natural[2] / float(np.min(natural[:2])) * min(width, depth)
    fitted = max(height, least)
    if style.name == "flat":
        fitted = min(fitted, max(least, FLAT_ROOF_MOST_M))
    if fitted == height:
        return inputs
    ox, oy, oz = inputs.offset
    return replace(inputs, size=(width, depth, fitted), offset=(ox, oy, oz + (fitted - height) / 2))


def stand_out(style: AssetStyle, thickness: float) -> float:
    """How far an opening of `style` stands out of the outer face of a wall `thickness` thick:
    a bay its projection, or more where the wall is thinner than the bay's back, which then
    sits flush with the wall's inner face instead of poking through it; other styles 0."""
    if style.projection_m <= 0:
        return 0.0
    back = float(style.size_ratio[1]) - style.projection_m
    return style.projection_m + max(0.0, back - thickness)


def seat_opening(inputs: ComponentInputs, style: AssetStyle) -> ComponentInputs:
    """An opening's inputs, fitted through its wall's thickness, moved to where its style sits:
    at its own depth, with its frame's outer face `style.setback_m` behind the wall's outer face
    (canonical +y), leaving a reveal outside it; centred, as fitted, where the wall is too thin
    for that. A bay instead stands `style.projection_m` out of the outer face at its full
    depth, the rest of it in the wall's hole."""
    width, thickness, height = inputs.size
    if style.projection_m > 0:
        depth = float(style.size_ratio[1])
        shift = thickness / 2 + stand_out(style, thickness) - depth / 2
    else:
        depth = min(float(style.size_ratio[1]), thickness)
        shift = (thickness - depth) / 2 - style.setback_m
        if shift <= 0:
            return inputs
    (_, b), (_, d) = TURNS[inputs.turns]
    ox, oy, oz = inputs.offset
    return replace(inputs, size=(width, depth, height), offset=(ox + b * shift, oy + d * shift, oz))


def railing_runs(inputs: ComponentInputs, style: AssetStyle) -> list[ComponentInputs]:
    """The straight runs a railing is built from: itself, or, deeper than RAILING_RUN_DEEPEST_M,
    one run of the asset's own depth along its front (canonical +y) and one along each side,
    each facing out, leaving the back (the wall's side) open."""
    width, depth, height = inputs.size
    if inputs.category != "railing" or depth <= RAILING_RUN_DEEPEST_M:
        return [inputs]
    thick = min(float(style.size_ratio[1]), depth / 2)
    (a, b), (c, d) = TURNS[inputs.turns]
    ox, oy, oz = inputs.offset

    def run(turn: int, length: float, x: float, y: float) -> ComponentInputs:
        return replace(
            inputs,
            turns=(inputs.turns + turn) % 4,
            size=(length, thick, height),
            offset=(ox + a * x + b * y, oy + c * x + d * y, oz),
        )

    # A quarter turn takes a run's outward +y to -x (turn 1) or +x (turn 3).
    return [
        run(0, width, 0.0, (depth - thick) / 2),
        run(1, depth, -(width - thick) / 2, 0.0),
        run(3, depth, (width - thick) / 2, 0.0),
    ]


def roof_envelope(style: AssetStyle, inputs: ComponentInputs) -> Manifold:
    """The space a roof in `style` takes, in its own frame, for the roofs it covers to cede: its
    solid, or a flat roof's whole box, since the space its parapet encloses is roof too (a
    neighbour's parapet standing on its deck is what trimming it must remove)."""
    fitted = fitted_rise(inputs, style)
    if style.name == "flat":
        centre, half = np.asarray(fitted.offset), np.asarray(fitted.framed_size) / 2
        return box(centre - half, centre + half)
    return Manifold.batch_boolean([placed(s, fitted) for s in stretched_parts(style, fitted.size).values()], OpType.Add)


def build_parts(style: AssetStyle, inputs: ComponentInputs, covers: Sequence[Manifold] = ()) -> list[PartMesh]:
    """Every sub-component mesh of a component in the style `style`; a roof less the envelopes
    of the roofs covering it (`roof_envelope`, moved into its frame)."""
    if inputs.category == "roof":
        inputs = fitted_rise(inputs, style)
    elif inputs.category in OPENINGS:
        inputs = seat_opening(inputs, style)
    runs = [(run, stretched_parts(style, run.size)) for run in railing_runs(inputs, style)]
    parts = []
    for name in style.stretch:
        pieces = [placed(solids[name], run).as_original() for run, solids in runs]
        solid = pieces[0] if len(pieces) == 1 else Manifold.batch_boolean(pieces, OpType.Add)
        solid, cutter_ids = carve(solid, inputs, cladding=name != "body", covers=covers)
        vertices, triangles, mesh = _arrays(solid)
        # Which run placed each face; a cutter's or a cover's face lies in the first run's frame.
        run_of = np.zeros(len(triangles), np.int64)
        for index, piece in enumerate(pieces):
            run_of[_faces_from(mesh, {piece.original_id()})] = index
        vertices, triangles, origin = drop_degenerate(vertices, triangles)
        cut = _faces_from(mesh, cutter_ids) if name == "body" else np.zeros(0, np.int32)
        reveals = np.flatnonzero(np.isin(origin, cut)).astype(np.int32)
        layout_uvs = asset_uvs(style, name, vertices, triangles, [run for run, _ in runs], run_of[origin])
        # A cutter that ends up cutting nothing (it lies in a corner the wall ceded) leaves no
        # reveal, and an empty subset family is invalid USD: author the subset only with faces.
        subsets = {REVEALS: reveals} if len(reveals) else {}
        parts.append(
            PartMesh(
                name=name,
                vertices=vertices,
                triangles=triangles,
                material=style.fixed_materials.get(name),
                subsets=subsets,
                asset_uvs=layout_uvs,
            )
        )
    return parts
