"""Every baked mesh carries face-varying UVs in metres: one UV unit is one metre on every face,
and coplanar triangles share one projection (bb_usd/pcg/uvs.py)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from pxr import Usd, UsdGeom

from bb_usd.pcg.uvs import metric_uvs

TOLERANCE = 1e-3  # float32 coordinates of up to ~30 m


def areas(corners: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1) / 2


def uv_over_3d_area(vertices: np.ndarray, triangles: np.ndarray, uvs: np.ndarray) -> np.ndarray:
    area = areas(vertices[triangles])
    uv = uvs.reshape(-1, 3, 2)
    e1, e2 = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    uv_area = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) / 2
    return uv_area / area


def test_a_wall_face_reads_along_and_up_in_metres():
    vertices = np.array([[0.0, 0, 0], [4, 0, 0], [4, 0, 3], [0, 0, 3]])  # a 4 x 3 m face looking -y
    uvs = metric_uvs(vertices, np.array([[0, 1, 2], [0, 2, 3]])).reshape(2, 3, 2)
    assert np.allclose(uvs[0], [[0, 0], [4, 0], [4, 3]]) and np.allclose(uvs[1], [[0, 0], [4, 3], [0, 3]])


def test_coplanar_triangles_share_their_corners_uvs_and_a_slope_keeps_metre_scale():
    # A roof pitch at 35 degrees, 6 m along and 3 m up the slope, as two triangles.
    up_slope = np.array([0.0, np.cos(np.radians(35)), np.sin(np.radians(35))]) * 3
    vertices = np.array([[0.0, 0, 0], [0, 0, 0], [6, 0, 0], [6, 0, 0]]) + np.array(
        [[0, 0, 0], up_slope, up_slope, [0, 0, 0]]
    )
    triangles = np.array([[0, 3, 2], [0, 2, 1]])
    uvs = metric_uvs(vertices, triangles).reshape(2, 3, 2)
    assert np.allclose(uvs[0][0], uvs[1][0]) and np.allclose(uvs[0][2], uvs[1][1])  # shared corners 0 and 2
    assert np.allclose(uv_over_3d_area(vertices, triangles, uvs), 1.0)
    assert np.isclose(np.ptp(uvs[..., 1]), 3.0) and np.isclose(np.ptp(uvs[..., 0]), 6.0)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-30, 30), min_size=9, max_size=9))
def test_any_triangle_keeps_its_area_in_uv_space(coordinates):
    vertices = np.array(coordinates).reshape(3, 3)
    triangles = np.array([[0, 1, 2]])
    corners = vertices[triangles[0]]
    if np.linalg.norm(np.cross(corners[1] - corners[0], corners[2] - corners[0])) < 1e-3:
        return  # degenerate: no plane, no area to keep
    assert np.allclose(uv_over_3d_area(vertices, triangles, metric_uvs(vertices, triangles)), 1.0, atol=1e-6)


def test_every_baked_mesh_of_a_house_has_metre_uvs_on_every_face_and_the_assets_own(small_house):
    meshes = 0
    for path in sorted((small_house / "geometry").rglob("*.usdc")):
        stage = Usd.Stage.Open(str(path))
        for prim in stage.Traverse():
            mesh = UsdGeom.Mesh(prim)
            if not mesh or not mesh.GetPointsAttr().Get():
                continue
            meshes += 1
            primvar = UsdGeom.PrimvarsAPI(prim).GetPrimvar("st")
            assert primvar and primvar.GetInterpolation() == UsdGeom.Tokens.faceVarying, prim.GetPath()
            assert primvar.GetTypeName().role == "TextureCoordinate"
            points = np.asarray(mesh.GetPointsAttr().Get(), dtype=np.float64)
            triangles = np.asarray(mesh.GetFaceVertexIndicesAttr().Get()).reshape(-1, 3)
            assert primvar.IsIndexed() and len(primvar.Get()) < 3 * len(triangles)  # shared values stored once
            uvs = np.asarray(primvar.ComputeFlattened(), dtype=np.float64)
            assert len(uvs) == 3 * len(triangles), prim.GetPath()
            corners = points[triangles]
            faces = (
                np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1) > 2e-6
            )
            ratio = uv_over_3d_area(points, triangles[faces], uvs.reshape(-1, 3, 2)[faces].reshape(-1, 2))
            assert np.all(np.abs(ratio - 1) < TOLERANCE), (path.name, prim.GetName(), ratio.min(), ratio.max())
            asset = UsdGeom.PrimvarsAPI(prim).GetPrimvar("st1")  # the asset's own layout (test_asset_uvs.py)
            assert asset and asset.IsIndexed() and asset.GetInterpolation() == UsdGeom.Tokens.faceVarying
            assert len(asset.ComputeFlattened()) == 3 * len(triangles), prim.GetPath()
    assert meshes > 100
