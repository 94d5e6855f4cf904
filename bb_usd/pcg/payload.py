"""Writes one component's geometry for one style variant as a small .usdc payload layer.

Layout of the layer: defaultPrim `/Geom` (an Xform), one Mesh per sub-component below it, in
the component's local frame, each with per-face normals, two indexed face-varying UV sets
(`primvars:st` in metres, `uvs.py`, and the asset's own 0..1 layout `primvars:st1`,
`asset_uvs.py`), an extent and MaterialBindingAPI applied. Bindings themselves are authored
by layout.usda's variants: a payload cannot target materials outside its own root prim. A wall
body's reveal faces are a GeomSubset (family `bb:provenance`) with no binding of its own, so
they take the wall's material and a user can bind another to them. A tile part that its size
leaves without elements (a one-pane window's muntins) is a Scope, not an empty Mesh:
the path stays, so opinions a user layered on it keep their target.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Tf, UsdGeom, Vt

from bb_usd.files import replacing
from bb_usd.pcg.parts import PartMesh
from bb_usd.pcg.uvs import metric_uvs
from bb_usd.usd.layers import set_layer_metadata

GEOM_PRIM = "Geom"
EMPTY_PART_TYPE = "Scope"  # a part its size leaves without faces


def face_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


INPUTS_HASH_KEY = "bb:inputsHash"
PROVENANCE_FAMILY = "bb:provenance"


def _attribute(prim: Sdf.PrimSpec, name: str, type_name, value, uniform: bool = False) -> Sdf.AttributeSpec:
    attr = Sdf.AttributeSpec(prim, name, type_name, Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying)
    attr.default = value
    return attr


def _define_uvs(mesh: Sdf.PrimSpec, name: str, uvs: np.ndarray) -> None:
    """A face-varying texCoord2f primvar, indexed: a planar face's shared corners store their
    value once."""
    values, indices = np.unique(uvs.astype(np.float32), axis=0, return_inverse=True)
    primvar = _attribute(mesh, name, Sdf.ValueTypeNames.TexCoord2fArray, Vt.Vec2fArray.FromNumpy(values))
    primvar.SetInfo("interpolation", UsdGeom.Tokens.faceVarying)
    _attribute(
        mesh,
        f"{name}:indices",
        Sdf.ValueTypeNames.IntArray,
        Vt.IntArray.FromNumpy(indices.reshape(-1).astype(np.int32)),
    )


def _define_mesh(geom: Sdf.PrimSpec, part: PartMesh) -> None:
    """One sub-component as a UsdGeom Mesh, authored as specs (what UsdGeom.Mesh would write,
    at about half the cost of going through a stage for each of a building's ~200 files)."""
    if len(part.triangles) == 0:
        # No empty Mesh: its extent would be a false point at the origin, and readers fail on it.
        # A Scope keeps the path (and the binding layout.usda authors on it); typed, since
        # validators fail a typeless prim.
        empty = Sdf.PrimSpec(geom, part.name, Sdf.SpecifierDef, EMPTY_PART_TYPE)
        empty.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["MaterialBindingAPI"]))
        return
    mesh = Sdf.PrimSpec(geom, part.name, Sdf.SpecifierDef, "Mesh")
    mesh.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["MaterialBindingAPI"]))
    vertices = part.vertices.astype(np.float32)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    _attribute(
        mesh,
        "extent",
        Sdf.ValueTypeNames.Float3Array,
        Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]),
    )
    _attribute(
        mesh,
        "faceVertexCounts",
        Sdf.ValueTypeNames.IntArray,
        Vt.IntArray.FromNumpy(np.full(len(part.triangles), 3, np.int32)),
    )
    _attribute(
        mesh,
        "faceVertexIndices",
        Sdf.ValueTypeNames.IntArray,
        Vt.IntArray.FromNumpy(part.triangles.reshape(-1).astype(np.int32)),
    )
    normals = _attribute(
        mesh,
        "normals",
        Sdf.ValueTypeNames.Normal3fArray,
        Vt.Vec3fArray.FromNumpy(face_normals(part.vertices, part.triangles).astype(np.float32)),
    )
    normals.SetInfo("interpolation", UsdGeom.Tokens.uniform)
    _attribute(mesh, "points", Sdf.ValueTypeNames.Point3fArray, Vt.Vec3fArray.FromNumpy(vertices))
    _define_uvs(mesh, "primvars:st", metric_uvs(part.vertices, part.triangles))
    if part.asset_uvs is not None:
        _define_uvs(mesh, "primvars:st1", part.asset_uvs)
    _attribute(mesh, "subdivisionScheme", Sdf.ValueTypeNames.Token, UsdGeom.Tokens.none, uniform=True)
    for name, faces in part.subsets.items():
        _attribute(
            mesh,
            f"subsetFamily:{PROVENANCE_FAMILY}:familyType",
            Sdf.ValueTypeNames.Token,
            UsdGeom.Tokens.nonOverlapping,
            uniform=True,
        )
        subset = Sdf.PrimSpec(mesh, name, Sdf.SpecifierDef, "GeomSubset")
        _attribute(subset, "elementType", Sdf.ValueTypeNames.Token, UsdGeom.Tokens.face, uniform=True)
        _attribute(subset, "familyName", Sdf.ValueTypeNames.Token, PROVENANCE_FAMILY, uniform=True)
        _attribute(subset, "indices", Sdf.ValueTypeNames.IntArray, Vt.IntArray.FromNumpy(faces))


@contextmanager
def _payload_layer(path: Path, custom: dict) -> Iterator[Sdf.PrimSpec]:
    """A new payload layer for `path`, its metadata set, yielding its empty `/Geom` to fill; it
    is saved and renamed over `path` when the block ends."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        layer = Sdf.Layer.CreateNew(str(tmp))
        set_layer_metadata(layer, GEOM_PRIM)
        layer.customLayerData = custom
        yield Sdf.PrimSpec(layer, GEOM_PRIM, Sdf.SpecifierDef, "Xform")
        layer.Save()


def write_geometry_payload(path: Path, parts: list[PartMesh], inputs_hash: str) -> Path:
    """Write `parts` to `path` (.usdc), replacing it atomically. The layer records the inputs
    hash it was built from, so a rebuild can tell a stale payload from the file alone."""
    with _payload_layer(path, {INPUTS_HASH_KEY: inputs_hash}) as geom:
        for part in parts:
            _define_mesh(geom, part)
    return path


BAKED_KEY = "bb:baked"


def write_placeholder_payload(path: Path) -> Path:
    """An empty `/Geom` standing in for a style variant that --no-bake did not build, so every
    payload arc resolves. It records no inputs hash: a rebuild treats it as stale once selected."""
    with _payload_layer(path, {BAKED_KEY: False}):
        pass
    return path


def is_placeholder(layer: Sdf.Layer) -> bool:
    return layer.customLayerData.get(BAKED_KEY, True) is False


def payload_header(path: Path) -> Sdf.Layer | None:
    """A payload file's layer, metadata only; None when it is missing or cannot be read (a file
    damaged on disk, or not a USD file at all)."""
    if not path.is_file():
        return None
    try:
        return Sdf.Layer.OpenAsAnonymous(str(path), metadataOnly=True)
    except Tf.ErrorException:
        return None


def payload_inputs_hash(path: Path) -> str | None:
    """The inputs hash a payload file was built from; None when it is missing or unreadable."""
    layer = payload_header(path)
    return None if layer is None else layer.customLayerData.get(INPUTS_HASH_KEY)
