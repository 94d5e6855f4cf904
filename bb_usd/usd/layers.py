"""New USD files with the metadata every bb-usd layer carries (ARCHITECTURE §3): metersPerUnit
= 1, upAxis = Z, a defaultPrim, and fallbackPrimTypes where the layer defines our types.

A foundation module like `usd/schemas.py`: it imports nothing of bb-usd beyond that, so every
stage that writes USD (PCG's payloads included) can use it.
"""

from __future__ import annotations

from pathlib import Path

from pxr import Sdf, Usd, UsdGeom

from bb_usd.usd.schemas import author_fallback_prim_types


def set_layer_metadata(layer: Sdf.Layer, default_prim: str) -> None:
    """metersPerUnit = 1, upAxis = Z and `default_prim` on `layer`."""
    layer.pseudoRoot.SetInfo(UsdGeom.Tokens.metersPerUnit, 1.0)
    layer.pseudoRoot.SetInfo(UsdGeom.Tokens.upAxis, UsdGeom.Tokens.z)
    layer.defaultPrim = default_prim


def create_stage(path: Path, default_prim: str, *, fallback_prim_types: bool = False) -> Usd.Stage:
    """A new stage whose root layer is a new file at `path` (replacing any file there), with the
    layer metadata set and, with `fallback_prim_types`, fallbackPrimTypes written. Payloads stay
    unloaded while authoring: selecting each variant in turn would otherwise open (or warn
    about) every variant's payload."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)
    stage = Usd.Stage.CreateNew(str(path), Usd.Stage.LoadNone)
    set_layer_metadata(stage.GetRootLayer(), default_prim)
    if fallback_prim_types:
        author_fallback_prim_types(stage)
    return stage
