"""`city.usda`: the finished buildings of a city on a square street grid, one typed prim per
building bringing in its `building.usda` by payload (the default) or reference, with its kind
and extents hint. The folder names it writes into are here too, so the writer and the run that
fills the folders agree on them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, Vt

from bb_usd.errors import InputError
from bb_usd.files import replacing
from bb_usd.layout import RuleLayout
from bb_usd.usd.layers import create_stage
from bb_usd.usd.purposes import extents_hint
from bb_usd.usd.schemas import BUILDING_TYPE

CITY_FILE = "city.usda"
BUILDINGS_DIR = "buildings"
CITY_PRIM = "City"
ARCS = ("reference", "payload")  # how city.usda brings in each building (write_city_stage)
STREET_M = 12.0  # the gap between plots: a street with its pavements


def _footprint(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    layout = RuleLayout.model_validate_json((folder / "layout.json").read_text(encoding="utf-8"))
    lo = np.min([np.asarray(c.center_m) - np.asarray(c.size_m) / 2 for c in layout.components], axis=0)
    hi = np.max([np.asarray(c.center_m) + np.asarray(c.size_m) / 2 for c in layout.components], axis=0)
    return lo, hi


def _define_attribute(
    spec: Sdf.PrimSpec,
    name: str,
    type_name: Sdf.ValueTypeName,
    value,
    variability: Sdf.Variability = Sdf.VariabilityVarying,
) -> None:
    Sdf.AttributeSpec(spec, name, type_name, variability).default = value


def write_city_stage(out_dir: Path, names: list[str], arc: str = "payload") -> Path:
    """city.usda: the finished buildings on a square street grid, each plot as wide as the
    widest footprint plus STREET_M, each building centred on its plot. Written by rename.

    `arc` is how each building comes in. A payload (the default) defers the building's layer
    stack until it is loaded, so the city opens in milliseconds with nothing loaded; each
    building prim carries its type (BBBuilding, with the layer's fallbackPrimTypes for tools
    without our plugin), kind and extentsHint, so tools see what and where it is while
    unloaded. A reference composes every building's layers when the city opens: its prims,
    variants and bounds are all there at once, but opening costs about 13 ms a building here,
    85 % of it parsing the text layers (BENCHMARKS.md)."""
    if arc not in ARCS:
        raise InputError(f"--arcs: {arc!r} is not one of {', '.join(ARCS)}")
    footprints = {name: _footprint(out_dir / BUILDINGS_DIR / name) for name in names}
    target = out_dir / CITY_FILE
    with replacing(target) as tmp:
        _write_city_layer(tmp, names, footprints, arc)
    return target


def _write_city_layer(
    path: Path, names: list[str], footprints: dict[str, tuple[np.ndarray, np.ndarray]], arc: str
) -> None:
    plot = max((float(np.max(hi[:2] - lo[:2])) for lo, hi in footprints.values()), default=0.0) + STREET_M
    columns = max(1, math.ceil(math.sqrt(len(names))))
    stage = create_stage(path, CITY_PRIM, fallback_prim_types=arc == "payload")
    city = UsdGeom.Xform.Define(stage, f"/{CITY_PRIM}").GetPrim()
    Usd.ModelAPI(city).SetKind(Kind.Tokens.assembly)
    layer = stage.GetRootLayer()
    city_spec = layer.GetPrimAtPath(city.GetPath())
    # Authored as specs in one change block: through the Usd API every prim would recompose the
    # open stage, 2 ms a building (16 s of a 10,000-building city).
    with Sdf.ChangeBlock():
        for slot, name in enumerate(names):
            lo, hi = footprints[name]
            row, column = divmod(slot, columns)
            centre = np.array([column * plot, row * plot, 0.0]) - np.array(
                [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.0]
            )
            asset = f"./{BUILDINGS_DIR}/{name}/building.usda"
            if arc == "payload":
                spec = Sdf.PrimSpec(city_spec, name, Sdf.SpecifierDef, BUILDING_TYPE)
                spec.payloadList.Prepend(Sdf.Payload(asset))
                spec.kind = Kind.Tokens.assembly
                spec.SetInfo("apiSchemas", Sdf.TokenListOp.Create(prependedItems=["GeomModelAPI"]))
                _define_attribute(
                    spec,
                    UsdGeom.Tokens.extentsHint,
                    Sdf.ValueTypeNames.Float3Array,
                    Vt.Vec3fArray(extents_hint(render=(lo, hi), proxy=(lo, hi))),
                )
            else:
                # Typeless here, so the prim keeps the BBBuilding type (and its fallback) it references.
                spec = Sdf.PrimSpec(city_spec, name, Sdf.SpecifierDef)
                spec.referenceList.Prepend(Sdf.Reference(asset))
            _define_attribute(spec, "xformOp:translate", Sdf.ValueTypeNames.Double3, Gf.Vec3d(*centre.tolist()))
            _define_attribute(
                spec,
                UsdGeom.Tokens.xformOpOrder,
                Sdf.ValueTypeNames.TokenArray,
                Vt.TokenArray(["xformOp:translate"]),
                Sdf.VariabilityUniform,
            )
    stage.GetRootLayer().Save()
