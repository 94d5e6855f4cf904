"""Exports a building folder's composed stage to one interchange file (`bb-usd export`).

What is exported is what a USD client shows: payloads loaded, the selected `style` and
`material` variants, the composed transforms; inactive (removed) prims are left out.

- gltf: a binary glTF, `DIR/export/building.glb` by default. One mesh per drawn USD Mesh prim
  (render or default purpose: the proxies stay out), named by its prim path, world transform
  baked into the vertices; one PBR material per bound
  UsdPreviewSurface (baseColorFactor = diffuseColor + opacity, roughness, metallic; alphaMode
  BLEND where opacity < 1). No normals are written, so viewers shade flat, as USD's uniform
  normals do. A mesh's `st` primvar becomes TEXCOORD_0 (OBJ: vt), one vertex per triangle
  corner, so face-varying UVs survive.
- obj: `DIR/export/building.obj` with `building.mtl` beside it (Kd from diffuseColor, Ns from
  roughness: trimesh's MTL has no opacity or metallic).
- Both mesh formats are Y-up, glTF's convention and most OBJ readers': the stage is Z-up, so
  vertices turn -90 degrees about X, (x, y, z) -> (x, z, -y), and the model stands upright.
- usdz: the stage flattened (variant selections resolved, payloads inlined) into one .usdc,
  packaged. It stays as the stage is: Z-up, metres, defaultPrim Building, with two differences:
  the components' proxy boxes are left out (viewers draw every purpose), and so are the walls'
  `reveals` subsets (family bb:provenance, no material of their own).
  A usdz goes to viewers, and viewers read every GeomSubset as a material subset: three.js
  (r187) then draws only a wall's reveal faces and none of the rest.

Every file is written to a temporary sibling and then moved into place, so a failed export
leaves no partial file.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Callable

import numpy as np
import trimesh
from pxr import Sdf, Tf, Usd, UsdGeom, UsdUtils

from bb_usd.errors import InputError
from bb_usd.files import replacing
from bb_usd.pcg.payload import GEOM_PRIM, PROVENANCE_FAMILY
from bb_usd.usd.preview import Surface, fan_corners, meshes_with_surfaces
from bb_usd.usd.purposes import PROXY_PRIM, PROXY_REL
from bb_usd.usd.read_stage import open_building

SUFFIXES = {"gltf": ".glb", "obj": ".obj", "usdz": ".usdz"}
EXPORT_DIR = "export"
EXPORT_STEM = "building"
# Row vectors times this: (x, y, z) -> (x, z, -y), the stage's +Z up becomes glTF's +Y up.
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def export_building(folder: Path, fmt: str, out_path: Path | None = None) -> Path:
    """Write the building in `folder` as `fmt` (gltf, obj or usdz); returns the file written."""
    if fmt not in SUFFIXES:
        raise InputError(f"--format: {fmt!r} is not an export format (one of {', '.join(SUFFIXES)})")
    if out_path is not None:
        check_out_path(Path(out_path), fmt)
    stage = open_building(Path(folder)).stage
    # open_building composes without payloads; an export needs the geometry, all of it: USD
    # would skip a payload file that is missing (with a warning) and export the rest.
    with Tf.DiagnosticTrap() as trap:
        stage.Load()
        trap.Clear()
    errors = stage.GetCompositionErrors()
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise InputError(
            f"{folder}: {' '.join(str(errors[0]).split())}{more}; `bb-usd rebuild {folder}` "
            "rebuilds missing payload files"
        )
    if out_path is None:
        out_path = Path(folder) / EXPORT_DIR / f"{EXPORT_STEM}{SUFFIXES[fmt]}"
    {"gltf": write_glb, "obj": write_obj, "usdz": write_usdz}[fmt](stage, Path(out_path))
    return Path(out_path)


def check_out_path(out_path: Path, fmt: str) -> None:
    if out_path.is_dir():
        raise InputError(f"--out: {out_path} is a folder; give a file name")
    if not out_path.parent.is_dir():
        raise InputError(f"--out: {out_path.parent} is not an existing folder")
    if out_path.suffix.lower() != SUFFIXES[fmt]:
        raise InputError(f"--out: a {fmt} export is a {SUFFIXES[fmt]} file, got {out_path.name!r}")


def y_up_scene(stage: Usd.Stage) -> trimesh.Scene:
    meshes = meshes_with_surfaces(stage)
    if not meshes:
        raise InputError(f"{stage.GetRootLayer().identifier}: the stage has no meshes to export")
    materials: dict[Surface, trimesh.visual.material.PBRMaterial] = {}
    scene = trimesh.Scene()
    for mesh, surface in meshes:
        if surface not in materials:
            materials[surface] = pbr_material(surface)
        vertices, faces = mesh.vertices @ Z_UP_TO_Y_UP, mesh.faces
        uvs = corner_uvs(UsdGeom.Mesh(stage.GetPrimAtPath(mesh.name)))
        if uvs is not None:  # one vertex per triangle corner, so each corner keeps its own UV
            vertices, faces = vertices[faces].reshape(-1, 3), np.arange(3 * len(faces)).reshape(-1, 3)
        geometry = trimesh.Trimesh(
            vertices=vertices,
            faces=faces,
            process=False,
            visual=trimesh.visual.TextureVisuals(uv=uvs, material=materials[surface]),
        )
        scene.add_geometry(geometry, node_name=mesh.name, geom_name=mesh.name)
    return scene


def corner_uvs(mesh: UsdGeom.Mesh) -> np.ndarray | None:
    """The mesh's `st` at each triangle corner of its fan triangulation, (3 * triangles, 2); None
    where it has none (a user's mesh) or `st` is neither face-varying nor per vertex."""
    primvar = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("st")
    values = primvar.ComputeFlattened() if primvar and primvar.HasValue() else None
    if values is None:
        return None
    st = np.asarray(values, dtype=np.float64).reshape(-1, 2)
    corners = fan_corners(np.asarray(mesh.GetFaceVertexCountsAttr().Get())).reshape(-1)
    if primvar.GetInterpolation() == UsdGeom.Tokens.faceVarying and len(st) > corners.max(initial=-1):
        return st[corners]
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(), dtype=np.int64)
    if primvar.GetInterpolation() == UsdGeom.Tokens.vertex and len(st) > indices.max(initial=-1):
        return st[indices[corners]]
    return None


def pbr_material(surface: Surface) -> trimesh.visual.material.PBRMaterial:
    # UsdPreviewSurface's diffuseColor and glTF's baseColorFactor are both linear: no conversion.
    return trimesh.visual.material.PBRMaterial(
        name=surface.name,
        baseColorFactor=[*surface.diffuse, surface.opacity],
        roughnessFactor=surface.roughness,
        metallicFactor=surface.metallic,
        alphaMode="BLEND" if surface.opacity < 1.0 else "OPAQUE",
    )


def write_glb(stage: Usd.Stage, target: Path) -> None:
    glb = trimesh.exchange.gltf.export_glb(y_up_scene(stage), include_normals=False)
    write_export(target, lambda tmp: tmp.write_bytes(glb))


def write_obj(stage: Usd.Stage, target: Path) -> None:
    mtl = target.with_suffix(".mtl")
    text, files = trimesh.exchange.obj.export_obj(
        y_up_scene(stage),
        include_normals=False,
        include_color=False,
        include_texture=True,
        return_texture=True,
        write_texture=False,
        mtl_name=mtl.name,
    )
    # The .mtl lands first, so the .obj never names a library that is not there yet.
    write_export(mtl, lambda tmp: tmp.write_bytes(files[mtl.name]))
    write_export(target, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def remove_proxies(layer: Sdf.Layer) -> None:
    """Every component's proxy box, and Geom's proxyPrim naming it, out of the flattened layer:
    viewers (three.js r187 among them) draw every Mesh whatever its purpose, over the geometry
    it stands in for."""
    doomed: list[Sdf.Path] = []

    def visit(path: Sdf.Path) -> None:
        spec = layer.GetPrimAtPath(path)
        if spec and spec.name == PROXY_PRIM and spec.typeName == "Mesh":
            doomed.append(path)

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    for path in doomed:
        parent = layer.GetPrimAtPath(path.GetParentPath())
        del parent.nameChildren[path.name]
        geom = parent.nameChildren.get(GEOM_PRIM)
        if geom is not None and PROXY_REL in geom.relationships:
            geom.RemoveProperty(geom.relationships[PROXY_REL])  # it would name a prim that is gone


def remove_provenance_subsets(layer: Sdf.Layer) -> None:
    """Remove every GeomSubset of family bb:provenance, and its family's type, from `layer`."""
    subsets: list[Sdf.PrimSpec] = []

    def visit(path: Sdf.Path) -> None:
        spec = layer.GetPrimAtPath(path) if path.IsPrimPath() else None
        family = spec.attributes.get("familyName") if spec and spec.typeName == "GeomSubset" else None
        if family is not None and family.default == PROVENANCE_FAMILY:
            subsets.append(spec)

    layer.Traverse(Sdf.Path.absoluteRootPath, visit)
    for subset in subsets:
        mesh = subset.nameParent
        del mesh.nameChildren[subset.name]
        family_type = mesh.attributes.get(f"subsetFamily:{PROVENANCE_FAMILY}:familyType")
        if family_type is not None:
            mesh.RemoveProperty(family_type)


def write_usdz(stage: Usd.Stage, target: Path) -> None:
    flattened = stage.Flatten()
    remove_provenance_subsets(flattened)
    remove_proxies(flattened)
    with tempfile.TemporaryDirectory() as scratch:
        # The package's root layer keeps this name inside the .usdz.
        layer = Path(scratch) / f"{EXPORT_STEM}.usdc"
        if not flattened.Export(str(layer)):
            raise InputError(f"{target}: cannot write the flattened stage")

        def package(tmp: Path) -> None:
            if not UsdUtils.CreateNewUsdzPackage(str(layer), str(tmp)):
                raise InputError(f"{target}: cannot write the usdz package")

        write_export(target, package)


def write_export(target: Path, write: Callable[[Path], object]) -> None:
    """`write(tmp)` makes the file, which then replaces `target` (bb_usd.files.replacing)."""
    try:
        # Only the default DIR/export/ can be missing (check_out_path vets --out's folder): it is
        # created once there is something to write, so a failed export leaves no empty folder.
        target.parent.mkdir(exist_ok=True)
        with replacing(target) as tmp:
            write(tmp)
    except OSError as exc:
        raise InputError(f"{target}: cannot write ({exc.strerror or exc})") from None
