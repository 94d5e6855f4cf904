"""A client without our plugin still sees Xforms, and keeps every transform.

The stage is written here (bb_usd imported, plugin registered); it is read in a fresh
subprocess that imports only pxr, with no plugin path that could find schemas_usd/.
"""

import json
import os
import subprocess
import sys
import textwrap

import pytest
from pxr import Gf, Sdf, Usd, UsdGeom

import bb_usd  # noqa: F401  (registers the schema plugin before any USD use)
from bb_usd.usd import schemas as S

PATHS = ["/Building", "/Building/Wall_0000", "/Building/Wall_0000/Window_0000"]

_CLIENT = textwrap.dedent(
    """
    import json, sys
    from pxr import Tf, Usd, UsdGeom
    assert not any(m == "bb_usd" or m.startswith("bb_usd.") for m in sys.modules)
    path, prim_paths, tf_name = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
    out = {"plugin_known": not Tf.Type.FindByName(tf_name).isUnknown, "prims": {}}
    stage = Usd.Stage.Open(path)
    for p in prim_paths:
        prim = stage.GetPrimAtPath(p)
        xf = UsdGeom.Xform(prim)
        m = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
        out["prims"][p] = {
            "typeName": str(prim.GetTypeName()),
            "schemaTypeName": str(prim.GetPrimTypeInfo().GetSchemaTypeName()),
            "isXform": bool(xf) and prim.IsA(UsdGeom.Xform),
            "isXformable": prim.IsA(UsdGeom.Xformable),
            "world": [list(row) for row in m],
        }
    print(json.dumps(out))
    """
)


def _read_without_plugin(path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PXR_")}
    run = subprocess.run(
        [sys.executable, "-c", _CLIENT, str(path), json.dumps(PATHS), S.COMPONENT_TFTYPE],
        capture_output=True,
        text=True,
        env=env,
        cwd=path.parent,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout.strip().splitlines()[-1])
    assert out["plugin_known"] is False, "the client subprocess must not see our plugin"
    return out["prims"]


def _write_building(stage: Usd.Stage) -> dict:
    """Our hierarchy with a transform at every level; returns the world matrices."""
    building = UsdGeom.Xformable(stage.DefinePrim("/Building", S.BUILDING_TYPE))
    building.AddTranslateOp().Set(Gf.Vec3d(10, 20, 0))
    building.AddRotateZOp().Set(30.0)
    wall = UsdGeom.Xformable(stage.DefinePrim("/Building/Wall_0000", S.COMPONENT_TYPE))
    wall.AddTranslateOp().Set(Gf.Vec3d(2, 0, 1.5))
    wall.AddScaleOp().Set(Gf.Vec3f(4, 0.2, 3))
    window = stage.DefinePrim("/Building/Wall_0000/Window_0000", S.COMPONENT_TYPE)
    window.ApplyAPI(S.ATTACHMENT_API)
    window.GetRelationship(S.REL_ATTACHMENT_TARGET).SetTargets(["/Building/Wall_0000"])
    UsdGeom.Xformable(window).AddTransformOp().Set(
        Gf.Matrix4d().SetRotate(Gf.Rotation(Gf.Vec3d(1, 0, 0), 90))
        * Gf.Matrix4d().SetTranslate(Gf.Vec3d(0.1, -0.5, 0.3))
    )
    stage.SetDefaultPrim(stage.GetPrimAtPath("/Building"))
    for p in PATHS:
        assert stage.GetPrimAtPath(p).IsA(UsdGeom.Xformable)
    return {
        p: UsdGeom.Xformable(stage.GetPrimAtPath(p)).ComputeLocalToWorldTransform(Usd.TimeCode.Default()) for p in PATHS
    }


def _assert_same_transforms(seen: dict, expected: dict) -> None:
    for p, m in expected.items():
        assert Gf.IsClose(Gf.Matrix4d(seen[p]["world"]), m, 1e-9), p
        assert m != Gf.Matrix4d(1), p  # every level really moves something


def test_client_without_plugin_sees_xforms_and_keeps_transforms(tmp_path):
    path = tmp_path / "building.usda"
    stage = Usd.Stage.CreateNew(str(path))
    expected = _write_building(stage)
    S.author_fallback_prim_types(stage)
    stage.Save()
    assert "fallbackPrimTypes" in path.read_text()

    seen = _read_without_plugin(path)
    for p in PATHS:
        want_type = S.BUILDING_TYPE if p == "/Building" else S.COMPONENT_TYPE
        assert seen[p]["typeName"] == want_type, p  # the authored type is kept ...
        assert seen[p]["schemaTypeName"] == "Xform", p  # ... and the fallback is used
        assert seen[p]["isXform"] and seen[p]["isXformable"], p
    _assert_same_transforms(seen, expected)


def test_without_fallback_prim_types_the_client_loses_the_xforms(tmp_path):
    # The control: the same stage without the metadata has untyped prims over there,
    # so the test above really measures fallbackPrimTypes.
    path = tmp_path / "building.usda"
    stage = Usd.Stage.CreateNew(str(path))
    _write_building(stage)
    stage.Save()
    assert "fallbackPrimTypes" not in path.read_text()
    seen = _read_without_plugin(path)
    for p in PATHS:
        assert seen[p]["schemaTypeName"] == "", p
        assert not seen[p]["isXformable"], p


@pytest.mark.parametrize("author_root", [True, False])
def test_only_the_root_layer_fallbacks_count(tmp_path, author_root):
    """building.usda sublayers layout.usda (ARCHITECTURE §3): a client reads fallbackPrimTypes from
    the stage's root layer only, so the root must carry it too, not just the sublayer."""
    layout = Usd.Stage.CreateNew(str(tmp_path / "layout.usda"))
    expected = _write_building(layout)
    S.author_fallback_prim_types(layout.GetRootLayer())
    layout.Save()
    root = Sdf.Layer.CreateNew(str(tmp_path / "building.usda"))
    root.subLayerPaths.append("layout.usda")
    if author_root:
        S.author_fallback_prim_types(root)
    root.Save()

    seen = _read_without_plugin(tmp_path / "layout.usda")
    assert all(seen[p]["isXformable"] for p in PATHS)
    seen = _read_without_plugin(tmp_path / "building.usda")
    assert all(seen[p]["isXformable"] for p in PATHS) is author_root
    if author_root:
        _assert_same_transforms(seen, expected)
