"""A component's two purposes: its baked geometry (`Geom`, purpose render) and a light stand-in
beside it (`Proxy`, purpose proxy: its box as six quads, bound to the component's look and with
its display colour), so a viewport that draws proxies draws a district from boxes alone.

USD hands a non-default purpose down to every descendant, so the proxy is Geom's sibling, not
its child, and Geom's `proxyPrim` names it. The extentsHint of Geom and of the component then
holds one range per purpose, in UsdGeom's order (default, render, proxy): the default range is
empty, since no geometry of a component has the default purpose."""

from __future__ import annotations

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, Vt

from bb_usd.pcg.payload import GEOM_PRIM

PROXY_PRIM = "Proxy"
PROXY_REL = UsdGeom.Tokens.proxyPrim
# UsdGeom's empty extent: the range a purpose with no geometry reports.
EMPTY_RANGE = [Gf.Range3f().GetMin(), Gf.Range3f().GetMax()]
# The box's six faces as quads of its corners (corner k has bit 0 for x, 1 for y, 2 for z),
# each wound counter-clockwise seen from outside, and their normals (-z, +z, -y, +y, -x, +x).
BOX_QUADS = ((0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5))
BOX_NORMALS = ((0, 0, -1), (0, 0, 1), (0, -1, 0), (0, 1, 0), (-1, 0, 0), (1, 0, 0))


def _range(lo, hi) -> list[Gf.Vec3f]:
    return [Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))]


def extents_hint(render: tuple[np.ndarray, np.ndarray], proxy: tuple[np.ndarray, np.ndarray] | None = None) -> list:
    """An extentsHint value by purpose: default (empty), render and, where given, proxy."""
    return [*EMPTY_RANGE, *_range(*render), *(_range(*proxy) if proxy is not None else [])]


def set_proxy_box(prim: Usd.Prim, lo, hi) -> None:
    """The proxy Mesh's points and extent for the box lo..hi (component-local metres)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    corners = [[(hi if (k >> axis) & 1 else lo)[axis] for axis in range(3)] for k in range(8)]
    mesh = UsdGeom.Mesh(prim)
    mesh.CreatePointsAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, c)) for c in corners]))
    mesh.CreateExtentAttr(_range(lo, hi))


def define_proxy(stage: Usd.Stage, component: Sdf.Path, lo, hi) -> Usd.Prim:
    """Author `component`'s proxy box (lo..hi, local metres) and pair it with its Geom: Geom's
    purpose becomes render and its proxyPrim this prim."""
    mesh = UsdGeom.Mesh.Define(stage, component.AppendChild(PROXY_PRIM))
    mesh.CreatePurposeAttr(UsdGeom.Tokens.proxy)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4] * len(BOX_QUADS)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray([k for quad in BOX_QUADS for k in quad]))
    mesh.CreateNormalsAttr(Vt.Vec3fArray([Gf.Vec3f(*n) for n in BOX_NORMALS]))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.uniform)
    set_proxy_box(mesh.GetPrim(), lo, hi)
    geom = UsdGeom.Imageable(stage.GetPrimAtPath(component.AppendChild(GEOM_PRIM)))
    geom.CreatePurposeAttr(UsdGeom.Tokens.render)
    geom.CreateProxyPrimRel().SetTargets([mesh.GetPath()])
    return mesh.GetPrim()


def set_display_colour(prim: Usd.Prim, rgb) -> None:
    UsdGeom.Gprim(prim).CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, rgb))]))


def is_drawn(prim: Usd.Prim) -> bool:
    """Whether a renderer draws the prim: its computed purpose is default or render, not proxy or guide."""
    return UsdGeom.Imageable(prim).ComputePurpose() in (UsdGeom.Tokens.default_, UsdGeom.Tokens.render)
