"""Reads the composed stage back into preview meshes, so preview.png shows exactly what a USD
client shows: the selected variants, the bound materials, the composed transforms. Exports
(bb_usd.usd.export) read the same meshes, with the bound material's surface inputs."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pxr import Usd, UsdGeom, UsdShade

from bb_usd.errors import InputError
from bb_usd.render import PreviewMesh, save_preview_png
from bb_usd.usd.purposes import is_drawn
from bb_usd.vectors import vec3


@dataclass(frozen=True)
class Surface:
    """The UsdPreviewSurface inputs a mesh's bound material gives it (linear colour, 0..1)."""

    name: str  # the Material prim's name
    diffuse: tuple[float, float, float]
    roughness: float
    metallic: float
    opacity: float


# For a mesh with no bound material, and for inputs a material leaves unauthored.
FALLBACK_SURFACE = Surface(name="default", diffuse=(0.8, 0.8, 0.8), roughness=0.5, metallic=0.0, opacity=1.0)


def bound_surface(prim: Usd.Prim) -> Surface:
    material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    shader = material.ComputeSurfaceSource()[0] if material else None
    if not shader:
        return FALLBACK_SURFACE

    def authored(name: str, default):
        shader_input = shader.GetInput(name)
        value = shader_input.Get() if shader_input else None
        return default if value is None else value

    return Surface(
        name=material.GetPrim().GetName(),
        diffuse=vec3(authored("diffuseColor", FALLBACK_SURFACE.diffuse)),
        roughness=float(authored("roughness", FALLBACK_SURFACE.roughness)),
        metallic=float(authored("metallic", FALLBACK_SURFACE.metallic)),
        opacity=float(authored("opacity", FALLBACK_SURFACE.opacity)),
    )


def fan_corners(counts: np.ndarray) -> np.ndarray:
    """(triangles, 3) positions in a mesh's face-vertex list: each polygon cut into a fan from its
    first corner. Indexing faceVertexIndices with it gives the triangles, a face-varying primvar
    the values at their corners."""
    corners: list[tuple[int, int, int]] = []
    start = 0
    for n in counts:
        corners.extend((start, start + k, start + k + 1) for k in range(1, n - 1))
        start += n
    return np.asarray(corners, dtype=np.int64).reshape(-1, 3)


def _triangulate(counts: np.ndarray, indices: np.ndarray) -> np.ndarray:
    return np.asarray(indices, dtype=np.int64)[fan_corners(counts)].reshape(-1, 3)


def meshes_with_surfaces(stage: Usd.Stage) -> list[tuple[PreviewMesh, Surface]]:
    """Every active, loaded Mesh prim with points: world-space triangles named by its prim path."""
    cache = UsdGeom.XformCache()
    meshes = []
    for prim in stage.Traverse():
        if not prim.IsA(UsdGeom.Mesh) or not is_drawn(prim):  # a proxy stands in; it is not drawn
            continue
        mesh = UsdGeom.Mesh(prim)
        points = mesh.GetPointsAttr().Get()
        if points is None or len(points) == 0:
            continue
        local = np.asarray(points, dtype=np.float64)
        matrix = np.asarray(cache.GetLocalToWorldTransform(prim), dtype=np.float64)
        world = local @ matrix[:3, :3] + matrix[3, :3]
        faces = _triangulate(
            np.asarray(mesh.GetFaceVertexCountsAttr().Get()), np.asarray(mesh.GetFaceVertexIndicesAttr().Get())
        )
        surface = bound_surface(prim)
        meshes.append(
            (PreviewMesh(vertices=world, faces=faces, rgb=surface.diffuse, name=str(prim.GetPath())), surface)
        )
    return meshes


def stage_meshes(stage: Usd.Stage) -> list[PreviewMesh]:
    return [mesh for mesh, _ in meshes_with_surfaces(stage)]


def write_preview(root_layer: Path, png: Path, size: int = 768) -> Path:
    stage = Usd.Stage.Open(str(root_layer))
    if stage is None:
        raise InputError(f"{root_layer}: cannot open the stage")
    meshes = stage_meshes(stage)
    if not meshes:
        raise InputError(f"{root_layer}: the stage has no meshes to preview")
    return save_preview_png(meshes, png, size)
