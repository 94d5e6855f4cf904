"""The geometry section of `bb-usd validate`: checks on every baked payload file.

Each payload file (geometry/<Component>/<style>.usdc) is checked on its own, so every style
variant is checked, not only the selected ones, without composing a stage per combination.
What a file should hold comes from the composed stage: the component's box, its wall, its
openings and its asset style, put through the same placement PCG uses. Each rule is a small
class with its own name and description. Bound materials are checked on the composed stage by
`bb:materialBound` in the main section, for every variant combination validated.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
from pxr import Tf, Usd, UsdGeom

from bb_usd.assets.library import AssetLibrary, AssetStyle, load_library
from bb_usd.layout import OPENINGS, Component, RuleLayout
from bb_usd.pcg.build import all_inputs, geometry_path, inputs_hash
from bb_usd.pcg.parts import stand_out
from bb_usd.pcg.payload import EMPTY_PART_TYPE, GEOM_PRIM, is_placeholder, payload_header, payload_inputs_hash
from bb_usd.pcg.placement import TURNS, ComponentInputs, bounds, centre_of, size_of, thin_axis

VOLUME_TOLERANCE = 0.01  # wall volume identity, relative
PIERCE_TOLERANCE_M = 0.01  # how far an opening's part may stand out of its wall's face


@dataclass(frozen=True)
class Payload:
    """One baked payload file and what it should be."""

    path: Path
    relative: str
    component: Component
    style: AssetStyle
    inputs: ComponentInputs
    wall: Component | None
    meshes: dict[str, tuple[np.ndarray, np.ndarray]]  # sub-component -> (points, triangles)


@dataclass(frozen=True)
class GeometryFinding:
    path: str
    rule: str
    message: str


def mesh_volume(points: np.ndarray, triangles: np.ndarray) -> float:
    """Enclosed volume by the divergence theorem (exact for a closed, outward-facing mesh)."""
    if len(triangles) == 0:
        return 0.0
    a, b, c = (points[triangles[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def open_edges(triangles: np.ndarray) -> int:
    """Directed edges without exactly one opposite twin: zero for a closed, consistently wound mesh."""
    if len(triangles) == 0:
        return 0
    edges = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    forward, counts = np.unique(edges, axis=0, return_counts=True)
    seen = {tuple(e): n for e, n in zip(forward.tolist(), counts.tolist())}
    return sum(1 for (u, v), n in seen.items() if n != 1 or seen.get((v, u)) != 1)


def union_volume(boxes: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """Exact volume of a union of axis-aligned boxes, by coordinate compression."""
    boxes = [(lo, hi) for lo, hi in boxes if np.all(hi > lo)]
    if not boxes:
        return 0.0
    lows, highs = np.array([b[0] for b in boxes]), np.array([b[1] for b in boxes])
    grids = [np.unique(np.concatenate([lows[:, a], highs[:, a]])) for a in range(3)]
    mids = [(g[1:] + g[:-1]) / 2 for g in grids]
    widths = [np.diff(g) for g in grids]
    centres = np.stack(np.meshgrid(*mids, indexing="ij"), axis=-1).reshape(-1, 3)
    cells = np.einsum("i,j,k->ijk", *widths).reshape(-1)
    inside = np.all((centres[:, None, :] > lows[None]) & (centres[:, None, :] < highs[None]), axis=2).any(axis=1)
    return float(cells[inside].sum())


def expected_wall_volume(inputs: ComponentInputs, size) -> float:
    """The wall's box less its openings and the overlaps it cedes (all in the wall's frame)."""
    half = np.asarray(size, dtype=np.float64) / 2
    clipped = [
        (np.maximum(np.asarray(lo), -half), np.minimum(np.asarray(hi), half))
        for lo, hi in (*inputs.cutters, *inputs.ceded)
    ]
    return float(np.prod(2 * half)) - union_volume(clipped)


class GeometryRule(ABC):
    name: ClassVar[str]
    description: ClassVar[str]

    @abstractmethod
    def check(self, payload: Payload) -> Iterator[str]:
        """One message per problem this rule finds in the payload."""


class SubComponentsRule(GeometryRule):
    name = "bb:geom:subComponents"
    description = (
        "The payload holds one prim for each sub-component of its asset style, and no other: a Mesh, or a "
        "Scope where its size leaves the part empty."
    )

    def check(self, payload):
        want, have = set(payload.style.subcomponents), set(payload.meshes)
        if want != have:
            yield f"sub-components {sorted(have)} differ from the asset's {sorted(want)}"


class WatertightRule(GeometryRule):
    name = "bb:geom:watertight"
    description = "Every sub-component mesh is closed: each edge is shared by exactly two faces, wound oppositely."

    def check(self, payload):
        for name, (_, triangles) in payload.meshes.items():
            if n := open_edges(triangles):
                yield f"{name}: {n} open or non-manifold edges"


class WallVolumeRule(GeometryRule):
    name = "bb:geom:wallVolume"
    description = (
        f"A wall body's volume is its box less its openings and ceded overlaps, within {VOLUME_TOLERANCE:.0%}."
    )

    def check(self, payload):
        if payload.component.category != "wall" or "body" not in payload.meshes:
            return
        size = size_of(payload.component)
        want = expected_wall_volume(payload.inputs, size)
        have = mesh_volume(*payload.meshes["body"])
        if abs(have - want) > VOLUME_TOLERANCE * max(want, 1e-9):
            yield f"body volume {have:.4f} m3, expected {want:.4f} m3 (box less openings)"


class OpeningInsideWallRule(GeometryRule):
    name = "bb:geom:openingInsideWall"
    description = (
        f"No sub-component of an opening stands out of its wall's faces by more than "
        f"{PIERCE_TOLERANCE_M * 100:.0f} cm, beyond the projection its style declares on the outer face (a bay's)."
    )

    def check(self, payload):
        if payload.component.category not in OPENINGS or payload.wall is None:
            return
        normal = thin_axis(payload.wall)
        centre = centre_of(payload.component)
        wlo, whi = (b - centre for b in bounds(payload.wall))
        (_, b), (_, d) = TURNS[payload.inputs.turns]  # where canonical +y, the outer face, points
        outward = b if normal == 0 else d
        projection = stand_out(payload.style, float(whi[normal] - wlo[normal]))
        allowed_lo = PIERCE_TOLERANCE_M + (projection if outward < 0 else 0.0)
        allowed_hi = PIERCE_TOLERANCE_M + (projection if outward > 0 else 0.0)
        for name, (points, _) in payload.meshes.items():
            if len(points) == 0:
                continue
            below, above = wlo[normal] - points[:, normal].min(), points[:, normal].max() - whi[normal]
            for out, allowed in ((below, allowed_lo), (above, allowed_hi)):
                if out > allowed:
                    yield f"{name} stands {out * 100:.1f} cm out of its wall's face"


GEOMETRY_RULES: tuple[GeometryRule, ...] = (
    SubComponentsRule(),
    WatertightRule(),
    WallVolumeRule(),
    OpeningInsideWallRule(),
)
GEOMETRY_RULE_NAMES = tuple(r.name for r in GEOMETRY_RULES)
STALE_RULE = "bb:geom:current"
READABLE_RULE = "bb:geom:readable"
UNREADABLE = "payload file cannot be read (damaged, or not a USD file); run `bb-usd rebuild`"


def read_payload_meshes(path: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    stage = Usd.Stage.Open(str(path))
    meshes = {}
    for prim in stage.GetPrimAtPath(f"/{GEOM_PRIM}").GetChildren():
        mesh = UsdGeom.Mesh(prim)
        if not mesh:
            if prim.GetTypeName() == EMPTY_PART_TYPE:  # a part its size leaves empty: present, no faces
                meshes[prim.GetName()] = (np.empty((0, 3)), np.empty((0, 3), dtype=np.int64))
            continue
        points = np.asarray(mesh.GetPointsAttr().Get() or [], dtype=np.float64).reshape(-1, 3)
        triangles = np.asarray(mesh.GetFaceVertexIndicesAttr().Get() or [], dtype=np.int64).reshape(-1, 3)
        meshes[prim.GetName()] = (points, triangles)
    return meshes


def baked_payloads(folder: Path, layout: RuleLayout, library: AssetLibrary) -> Iterator[Payload | GeometryFinding]:
    inputs = all_inputs(layout)
    for comp in layout.components:
        want = inputs_hash(inputs[comp.id], library)
        wall = layout.component(comp.parent) if comp.parent and comp.category in OPENINGS else None
        for style in library.styles(comp.category):
            relative = geometry_path(comp.id, style.name)
            path = folder / relative
            if not path.is_file():
                continue  # bb:payloadResolves reports it
            header = payload_header(path)
            if header is None:
                yield GeometryFinding(relative, READABLE_RULE, UNREADABLE)
                continue
            if is_placeholder(header):
                continue  # not baked (--no-bake)
            if payload_inputs_hash(path) != want:
                yield GeometryFinding(
                    relative,
                    STALE_RULE,
                    "payload was built from other inputs than the stage says; run `bb-usd rebuild`",
                )
                continue
            try:
                meshes = read_payload_meshes(path)
            except Tf.ErrorException:  # a header that reads, over a damaged body
                yield GeometryFinding(relative, READABLE_RULE, UNREADABLE)
                continue
            yield Payload(
                path,
                relative,
                comp,
                style,
                inputs[comp.id],
                wall if wall is not None and wall.category == "wall" else None,
                meshes,
            )


def check_geometry(folder: Path, layout: RuleLayout) -> tuple[int, list[GeometryFinding]]:
    """(payload files checked, findings) for a building folder and its composed layout."""
    findings, checked = [], 0
    for item in baked_payloads(folder, layout, load_library()):
        if isinstance(item, GeometryFinding):
            findings.append(item)
            continue
        checked += 1
        findings += [
            GeometryFinding(item.relative, rule.name, message)
            for rule in GEOMETRY_RULES
            for message in rule.check(item)
        ]
    return checked, findings
