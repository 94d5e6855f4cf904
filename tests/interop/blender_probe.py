"""Run by the bpy venv's python: import a USD file into an empty Blender scene and write, as JSON,
what Blender made of it.

    python blender_probe.py STAGE.usda OUT.json

Blender keeps no USD prim path on what it imports, but with `merge_parent_xform` off every prim
becomes one object named after it, parented as in USD; names that collide get Blender's `.001`
suffixes, and since a USD name can hold no '.', stripping them gives the prim path back.
"""

import json
import os
import re
import sys

import bpy
import numpy as np

STAGE, OUT = sys.argv[1], sys.argv[2]

# The wheel starts from the default scene (a cube, a camera, a light and their material).
bpy.ops.wm.read_factory_settings(use_empty=True)
result = bpy.ops.wm.usd_import(
    filepath=STAGE,
    import_all_materials=True,  # all of /Building/Looks, so a variant switch finds its material
    merge_parent_xform=False,  # one object per prim, so the hierarchy maps back to prim paths
)
if result != {"FINISHED"}:
    sys.exit(f"usd_import returned {result}")

# Blender's own pxr modules (bundled with the wheel, not on sys.path) share its USD library and
# so its plugin registry: they tell whether our schema plugin was seen.
sys.path.append(
    os.path.join(
        bpy.utils.resource_path("LOCAL"),
        "python",
        "lib",
        f"python{sys.version_info.major}.{sys.version_info.minor}",
        "site-packages",
    )
)
from pxr import Plug, Usd  # noqa: E402 (Blender's own pxr, found only through the path above)

stage = Usd.Stage.Open(STAGE, Usd.Stage.LoadNone)


def prim_path(obj) -> str:
    names = []
    while obj is not None:
        names.append(re.sub(r"\.\d+$", "", obj.name))
        obj = obj.parent
    return "/" + "/".join(reversed(names))


def base_color(material) -> list[float] | None:
    for node in material.node_tree.nodes if material.node_tree else ():
        if node.type == "BSDF_PRINCIPLED":
            return list(node.inputs["Base Color"].default_value)[:3]
    return None


def uv_over_area(mesh, points: np.ndarray) -> float | None:
    """The mesh's total area in its `st` UV map over its total area in object space."""
    if "st" not in mesh.uv_layers:
        return None
    mesh.calc_loop_triangles()
    count = len(mesh.loop_triangles)
    loops, vertices = np.empty(3 * count, dtype=np.int32), np.empty(3 * count, dtype=np.int32)
    mesh.loop_triangles.foreach_get("loops", loops)
    mesh.loop_triangles.foreach_get("vertices", vertices)
    uv = np.empty(2 * len(mesh.loops))
    mesh.uv_layers["st"].data.foreach_get("uv", uv)
    corners, uvs = points[vertices].reshape(-1, 3, 3), uv.reshape(-1, 2)[loops].reshape(-1, 3, 2)
    area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1).sum()
    e1, e2 = uvs[:, 1] - uvs[:, 0], uvs[:, 2] - uvs[:, 0]
    return float(np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum() / area) if area else None


depsgraph = bpy.context.evaluated_depsgraph_get()
meshes = []
for obj in bpy.data.objects:
    if obj.type != "MESH":
        continue
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    local = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", local)
    matrix = np.array(evaluated.matrix_world)
    world = local.reshape(-1, 3) @ matrix[:3, :3].T + matrix[:3, 3]
    meshes.append(
        {
            "name": obj.name,
            "path": prim_path(obj),
            "vertices": len(mesh.vertices),
            "uv_layers": [layer.name for layer in mesh.uv_layers],
            "uv_over_area": uv_over_area(mesh, local.reshape(-1, 3)),
            "bbox": [world.min(axis=0).tolist(), world.max(axis=0).tolist()] if len(world) else None,
            "materials": sorted({slot.material.name for slot in obj.material_slots if slot.material}),
        }
    )
    evaluated.to_mesh_clear()

scene = {
    "blender": bpy.app.version_string,
    "plugin_registered": any(p.name == "bbSchemas" for p in Plug.Registry().GetAllPlugins()),
    "building_type": str(stage.GetDefaultPrim().GetPrimTypeInfo().GetSchemaTypeName()),
    "meshes": meshes,
    "materials": {m.name: {"base_color": base_color(m)} for m in bpy.data.materials},
}
with open(OUT, "w") as out:
    json.dump(scene, out, indent=1)
