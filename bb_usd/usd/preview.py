"""Reads the composed stage back into preview meshes, so preview.png shows exactly what a USD
client shows: the selected variants, the bound materials, the composed transforms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom, UsdShade

from bb_usd.errors import InputError
from bb_usd.render import PreviewMesh, save_preview_png

FALLBACK_RGB = (0.8, 0.8, 0.8)


def _diffuse(prim: Usd.Prim) -> tuple[float, float, float]:
    material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    if not material:
        return FALLBACK_RGB
    shader = material.ComputeSurfaceSource()[0]
    colour = shader.GetInput("diffuseColor").Get() if shader else None
    return tuple(float(c) for c in colour) if colour is not None else FALLBACK_RGB


def _triangulate(counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    triangles, start = [], 0
    for n in counts:
        face = indices[start:start + n]
        triangles.extend((face[0], face[k], face[k + 1]) for k in range(1, n - 1))
        start += n
    return np.asarray(triangles, dtype=np.int64).reshape(-1, 3)


def stage_meshes(stage: Usd.Stage) -> list[PreviewMesh]:
    cache = UsdGeom.XformCache()
    meshes = []
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = UsdGeom.Mesh(prim)
        points = mesh.GetPointsAttr().Get()
        if points is None or len(points) == 0:
            continue
        local = np.asarray(points, dtype=np.float64)
        matrix = np.asarray(cache.GetLocalToWorldTransform(prim), dtype=np.float64)
        world = local @ matrix[:3, :3] + matrix[3, :3]
        faces = _triangulate(np.asarray(mesh.GetFaceVertexCountsAttr().Get()),
                             np.asarray(mesh.GetFaceVertexIndicesAttr().Get()))
        meshes.append(PreviewMesh(vertices=world, faces=faces, rgb=_diffuse(prim), name=str(prim.GetPath())))
    return meshes


def write_preview(root_layer: Path, png: Path, size: int = 768) -> Path:
    stage = Usd.Stage.Open(str(root_layer))
    if stage is None:
        raise InputError(f"{root_layer}: cannot open the stage")
    meshes = stage_meshes(stage)
    if not meshes:
        raise InputError(f"{root_layer}: the stage has no meshes to preview")
    return save_preview_png(meshes, png, size)
