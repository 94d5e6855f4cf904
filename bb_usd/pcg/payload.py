"""Writes one component's geometry for one style variant as a small .usdc payload layer.

Layout of the layer: defaultPrim `/Geom` (an Xform), one Mesh per sub-component below it, in
the component's local frame, each with per-face normals, an extent and MaterialBindingAPI
applied. Bindings themselves are authored by layout.usda's variants: a payload cannot target
materials outside its own root prim. A wall body's reveal faces are a GeomSubset (family
`bb:provenance`) with no binding of its own, so they take the wall's material and a user can
bind another to them. A tile part that its size leaves without elements (a one-pane window's
muntins) is an empty Mesh: the prim stays, so opinions a user layered on it keep their target.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

from bb_usd.pcg.parts import PartMesh

GEOM_PRIM = "Geom"


def face_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


INPUTS_HASH_KEY = "bb:inputsHash"
PROVENANCE_FAMILY = "bb:provenance"


def write_geometry_payload(path: Path, parts: list[PartMesh], inputs_hash: str) -> Path:
    """Write `parts` to `path` (.usdc), replacing it atomically. The layer records the inputs
    hash it was built from, so a rebuild can tell a stale payload from the file alone."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.usdc")
    stage = Usd.Stage.CreateNew(str(tmp))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    root = UsdGeom.Xform.Define(stage, f"/{GEOM_PRIM}")
    stage.SetDefaultPrim(root.GetPrim())
    stage.GetRootLayer().customLayerData = {INPUTS_HASH_KEY: inputs_hash}
    for part in parts:
        mesh = UsdGeom.Mesh.Define(stage, f"/{GEOM_PRIM}/{part.name}")
        vertices = part.vertices.astype(np.float32)
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(vertices))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(part.triangles), 3, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(part.triangles.reshape(-1).astype(np.int32)))
        mesh.CreateNormalsAttr(Vt.Vec3fArray.FromNumpy(
            face_normals(part.vertices, part.triangles).astype(np.float32)))
        mesh.SetNormalsInterpolation(UsdGeom.Tokens.uniform)
        lo, hi = (vertices.min(axis=0), vertices.max(axis=0)) if len(vertices) else (np.zeros(3), np.zeros(3))
        mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim())
        for name, faces in part.subsets.items():
            UsdGeom.Subset.CreateGeomSubset(mesh, name, UsdGeom.Tokens.face, Vt.IntArray.FromNumpy(faces),
                                            PROVENANCE_FAMILY, UsdGeom.Tokens.nonOverlapping)
    stage.GetRootLayer().Save()
    del stage
    os.replace(tmp, path)
    return path


BAKED_KEY = "bb:baked"


def write_placeholder_payload(path: Path) -> Path:
    """An empty `/Geom` standing in for a style variant that --no-bake did not build, so every
    payload arc resolves. It records no inputs hash: a rebuild treats it as stale once selected."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{os.getpid()}.usdc")
    stage = Usd.Stage.CreateNew(str(tmp))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, f"/{GEOM_PRIM}").GetPrim())
    stage.GetRootLayer().customLayerData = {BAKED_KEY: False}
    stage.GetRootLayer().Save()
    del stage
    os.replace(tmp, path)
    return path


def is_placeholder(layer: Sdf.Layer) -> bool:
    return layer.customLayerData.get(BAKED_KEY, True) is False


def payload_inputs_hash(path: Path) -> str | None:
    """The inputs hash a payload file was built from; None when it is missing or unreadable."""
    if not path.is_file():
        return None
    layer = Sdf.Layer.OpenAsAnonymous(str(path), metadataOnly=True)
    return None if layer is None else layer.customLayerData.get(INPUTS_HASH_KEY)
