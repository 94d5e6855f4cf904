"""Writes the component asset library into asset_prims/ (run: python -m bb_usd.authoring).

The written USD files are checked in and are the source of truth at run time: the library
reader (`bb_usd.assets.library`) and every planner take their allowed styles and materials from
them, never from this script. This script only exists so the library can be regenerated
consistently; adding a style means adding an entry here (or writing a USD file by hand) and
re-running it.

Why one file past 450 lines: two thirds of it is `LIBRARY`, the style table (one `StyleEntry`
per style of every category), which reads best whole, beside the writer that turns it into
USD; split by category, a reader would lose the one place that lists every style.

Each style is one file, asset_prims/<category>/<style>.usda, holding:
- a root Xform (kind = component) with assetInfo and customData `bb` = {category, styleTags,
  description, sizeRatio, materials, defaultMaterial, stretch (per sub-component), mounts (what
  the style stands on: a category, "roof", or a category's style, "roof:gable"; empty: whatever
  the rules attach its category to)};
- one Mesh per sub-component at the asset's natural size, centred at the origin.
asset_prims/materials.usda holds one UsdPreviewSurface material per material name.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial as build
from pathlib import Path

import numpy as np
from manifold3d import Manifold
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdShade, Vt

import bb_usd  # noqa: F401  (registers the schema plugin before any stage use)
from bb_usd.assets.library import DEFAULT_SETBACK_M
from bb_usd.assets.specs import ProfileSpec, TileSpec
from bb_usd.authoring import shapes
from bb_usd.authoring.shapes import AssetShape
from bb_usd.layout import OPENINGS
from bb_usd.pcg.profiles import build_profile
from bb_usd.pcg.tiles import build_tiles
from bb_usd.usd.layers import create_stage

LIBRARY_VERSION = "1"


@dataclass(frozen=True)
class StyleEntry:
    name: str
    description: str
    tags: tuple[str, ...]
    size_ratio: tuple[float, float, float]  # natural width, depth, height (metres)
    # Models the style's sub-components at a given natural size (bb_usd.authoring.shapes).
    shape: Callable[[tuple[float, float, float]], AssetShape] = shapes.block
    # Sub-components whose material never follows the component's `material` variant.
    fixed_materials: dict[str, str] = field(default_factory=dict)
    # The material this style is usually built in; None takes the category's default.
    default_material: str | None = None
    # The categories of box this style stands on, where its category attaches to several (the
    # grammar puts signs and lamps on facades, rooftop units, antennas and dormers on roofs);
    # empty: any the rules attach the category to.
    mounts: tuple[str, ...] = ()
    # Doors and windows: how far the frame's outer face sits behind the wall's outer face.
    setback_m: float = DEFAULT_SETBACK_M
    # A bay: how far it stands out of the wall's outer face (0: it sits within the wall).
    projection_m: float = 0.0


# Materials: name -> (diffuse RGB, roughness, metallic, opacity, description). The description is
# what the embedding planner reads, so it says how the material looks in plain words.
MATERIALS: dict[str, tuple[tuple[float, float, float], float, float, float, str]] = {
    "brick_red": ((0.55, 0.22, 0.16), 0.85, 0.0, 1.0, "red clay brick laid in courses"),
    "brick_yellow": ((0.80, 0.68, 0.42), 0.85, 0.0, 1.0, "yellow or buff London stock brick"),
    "stone": ((0.62, 0.60, 0.55), 0.9, 0.0, 1.0, "grey natural stone blocks"),
    "concrete": ((0.66, 0.66, 0.64), 0.9, 0.0, 1.0, "grey cast or precast concrete"),
    "stucco": ((0.92, 0.89, 0.82), 0.9, 0.0, 1.0, "smooth white or cream rendered plaster"),
    "timber": ((0.52, 0.36, 0.22), 0.7, 0.0, 1.0, "natural wood, painted or stained"),
    "glass": ((0.55, 0.70, 0.80), 0.05, 0.0, 0.35, "clear reflective glazing"),
    "metal_panel": ((0.55, 0.58, 0.62), 0.4, 0.8, 1.0, "grey metal cladding panels"),
    "aluminium": ((0.78, 0.79, 0.80), 0.3, 0.9, 1.0, "light silvery anodised aluminium metal"),
    "steel": ((0.35, 0.36, 0.38), 0.35, 0.9, 1.0, "dark grey painted steel metal"),
    "pvc": ((0.95, 0.95, 0.95), 0.5, 0.0, 1.0, "white plastic uPVC"),
    "clay_tile": ((0.66, 0.30, 0.18), 0.8, 0.0, 1.0, "red-orange terracotta clay tiles"),
    "slate": ((0.25, 0.27, 0.30), 0.7, 0.0, 1.0, "dark grey slate tiles"),
    "metal": ((0.50, 0.52, 0.55), 0.4, 0.9, 1.0, "standing-seam sheet metal"),
    "copper": ((0.36, 0.60, 0.52), 0.5, 0.7, 1.0, "green patinated copper"),
    "bitumen": ((0.15, 0.15, 0.16), 0.9, 0.0, 1.0, "black bitumen roofing felt"),
    "marble": ((0.93, 0.92, 0.90), 0.3, 0.0, 1.0, "polished white marble"),
    "wrought_iron": ((0.12, 0.12, 0.13), 0.6, 0.8, 1.0, "black ornamental wrought iron"),
    "canvas": ((0.72, 0.20, 0.18), 0.9, 0.0, 1.0, "coloured striped canvas fabric"),
    "zinc": ((0.60, 0.62, 0.64), 0.5, 0.8, 1.0, "grey zinc sheet metal"),
    "plastic": ((0.85, 0.85, 0.82), 0.6, 0.0, 1.0, "coloured plastic"),
}

GLASS = {"glass": "glass"}
# A dormer breaks out of a sloping roof face: on a flat roof or a dome it would be a hut.
PITCHED_ROOFS = ("roof:gable", "roof:hip", "roof:mansard", "roof:pyramid", "roof:shed")


def _decor(mode_axes: str, pitch, bar) -> TileSpec:
    """Wall cladding elements on the wall's outer face, tiled over the whole face."""
    return TileSpec("grid", axes=mode_axes, pitch=pitch, bar=bar, outer=True)


# category -> (materials, default material, styles)
LIBRARY: dict[str, tuple[tuple[str, ...], str, tuple[StyleEntry, ...]]] = {
    "wall": (
        ("brick_red", "brick_yellow", "stone", "concrete", "stucco", "timber", "glass", "metal_panel"),
        "stucco",
        (
            StyleEntry(
                "plain",
                "a plain rendered or brick wall with a flat face",
                ("residential", "traditional"),
                (6.0, 0.3, 3.0),
            ),
            StyleEntry(
                "panelled",
                "a wall clad in regular rectangular panels, modern and tidy",
                ("modern", "office"),
                (6.0, 0.3, 3.0),
                build(shapes.wall, decor="battens", spec=_decor("xz", (1.2, 2.0), (0.04, 0.025))),
                default_material="concrete",
            ),
            StyleEntry(
                "curtain",
                "a glass curtain wall with thin metal mullions, for offices and towers",
                ("modern", "office", "glass"),
                (6.0, 0.15, 3.5),
                build(shapes.wall, decor="mullions", spec=_decor("xz", (1.2, 1.8), (0.06, 0.1))),
                {"mullions": "aluminium"},
                default_material="glass",
            ),
            StyleEntry(
                "rusticated",
                "a heavy stone wall with deep rusticated joints, classical and monumental",
                ("classical", "civic"),
                (6.0, 0.45, 3.5),
                build(shapes.wall, decor="courses", spec=_decor("z", (0.35, 0.5), (0.04, 0.03))),
                default_material="stone",
            ),
            StyleEntry(
                "timber_frame",
                "a half-timbered wall with exposed wooden beams and infill",
                ("traditional", "rural", "north_european"),
                (6.0, 0.25, 2.8),
                build(shapes.wall, decor="beams", spec=_decor("xz", (0.8, 1.3), (0.16, 0.04))),
                {"beams": "timber"},
                default_material="stucco",
            ),
            StyleEntry(
                "industrial",
                "a corrugated metal or blockwork wall of a factory or warehouse",
                ("industrial",),
                (8.0, 0.25, 6.0),
                build(shapes.wall, decor="ribs", spec=_decor("x", (0.25, 0.4), (0.04, 0.03))),
                default_material="metal_panel",
            ),
        ),
    ),
    "window": (
        ("timber", "aluminium", "steel", "pvc"),
        "timber",
        (
            StyleEntry(
                "casement",
                "a casement window with side-hinged sashes and a painted frame",
                ("residential", "traditional"),
                (1.0, 0.12, 1.4),
                build(shapes.window),
                GLASS,
            ),
            StyleEntry(
                "sliding",
                "a horizontal sliding window with a slim frame",
                ("modern", "residential"),
                (1.6, 0.12, 1.2),
                build(shapes.window, bar=0.05, axes="x", pitch=(0.6, 1.2), muntin=(0.05, 0.08)),
                GLASS,
                default_material="aluminium",
            ),
            StyleEntry(
                "double_hung",
                "a tall double-hung sash window of Victorian and colonial houses",
                ("victorian", "colonial"),
                (0.9, 0.12, 1.6),
                build(shapes.window, sill=0.1, pitch=(0.4, 0.8)),
                GLASS,
            ),
            StyleEntry(
                "arched",
                "an arched window with a round head, classical and religious",
                ("classical", "church"),
                (1.0, 0.12, 1.8),
                build(shapes.window, head="arch"),
                GLASS,
            ),
            StyleEntry(
                "bay",
                "a projecting bay window, glazed on three faces under its own little roof, of Victorian and "
                "Edwardian houses",
                ("victorian", "residential"),
                (1.8, 0.7, 1.8),
                build(shapes.bay, projection=0.6),
                GLASS,
                projection_m=0.6,
            ),
            StyleEntry(
                "round",
                "a round oculus window",
                ("classical", "church"),
                (0.9, 0.12, 0.9),
                build(shapes.window, head="round", pitch=(0.3, 0.6)),
                GLASS,
            ),
            StyleEntry(
                "curtain",
                "a floor-to-ceiling band of reflective glass in metal frames",
                ("modern", "office", "glass"),
                (6.0, 0.15, 3.0),
                build(shapes.window, bar=0.05, pitch=(0.9, 1.8), muntin=(0.05, 0.1)),
                GLASS,
                default_material="aluminium",
            ),
        ),
    ),
    "door": (
        ("timber", "aluminium", "steel", "glass"),
        "timber",
        (
            StyleEntry(
                "panel",
                "a solid panelled front door",
                ("residential", "traditional"),
                (1.0, 0.1, 2.1),
                build(shapes.door, kind="panel"),
            ),
            StyleEntry(
                "glazed",
                "a glazed door with a large glass panel, for shops and offices",
                ("modern", "shop", "office"),
                (1.0, 0.1, 2.2),
                build(shapes.door, kind="glazed"),
                GLASS,
                default_material="aluminium",
            ),
            StyleEntry(
                "double",
                "a wide double door for entrances of public buildings",
                ("civic", "school", "church"),
                (1.8, 0.1, 2.2),
                build(shapes.door, kind="double"),
            ),
            StyleEntry(
                "roller",
                "a wide roller shutter door for garages and warehouses",
                ("industrial",),
                (4.0, 0.15, 4.0),
                build(shapes.door, kind="roller"),
                default_material="steel",
            ),
            StyleEntry(
                "arched",
                "an arched doorway with a rounded head",
                ("classical", "church", "mediterranean"),
                (1.2, 0.1, 2.6),
                build(shapes.door, kind="arched"),
            ),
            StyleEntry(
                "revolving",
                "a glass revolving door of an office lobby",
                ("modern", "office"),
                (2.2, 0.3, 2.4),
                build(shapes.door, kind="revolving"),
                GLASS,
                default_material="aluminium",
            ),
        ),
    ),
    "roof": (
        ("clay_tile", "slate", "metal", "concrete", "copper", "bitumen"),
        "clay_tile",
        (
            StyleEntry(
                "flat",
                "a flat roof with a low parapet",
                ("modern", "office", "industrial"),
                (10.0, 10.0, 1.0),
                build(shapes.roof, kind="flat"),
                default_material="bitumen",
            ),
            StyleEntry(
                "gable",
                "a pitched gable roof with two sloping sides",
                ("residential", "traditional"),
                (10.0, 8.0, 3.5),
                build(shapes.roof, kind="gable"),
            ),
            StyleEntry(
                "hip",
                "a hipped roof sloping down on all four sides",
                ("residential", "villa"),
                (10.0, 8.0, 3.0),
                build(shapes.roof, kind="hip"),
            ),
            StyleEntry(
                "shed",
                "a single-pitch shed roof",
                ("modern", "industrial"),
                (10.0, 8.0, 2.0),
                build(shapes.roof, kind="shed"),
                default_material="metal",
            ),
            StyleEntry(
                "pyramid",
                "a pyramid roof rising to a single point",
                ("pavilion", "tower"),
                (8.0, 8.0, 4.0),
                build(shapes.roof, kind="pyramid"),
                default_material="slate",
            ),
            StyleEntry(
                "mansard",
                "a mansard roof with steep lower slopes, Parisian style",
                ("classical", "victorian"),
                (10.0, 8.0, 3.5),
                build(shapes.roof, kind="mansard"),
                default_material="slate",
            ),
            StyleEntry(
                "dome",
                "a rounded dome roof of temples and civic buildings",
                ("classical", "church", "civic"),
                (8.0, 8.0, 4.0),
                build(shapes.roof, kind="dome"),
                default_material="copper",
            ),
        ),
    ),
    "floor": (
        ("concrete", "stone", "timber", "marble"),
        "concrete",
        (
            StyleEntry(
                "slab", "a plain floor slab between storeys", ("modern",), (10.0, 10.0, 0.25), build(shapes.slab)
            ),
            StyleEntry(
                "plinth",
                "a raised stone plinth the building stands on",
                ("classical", "civic"),
                (10.0, 10.0, 0.6),
                build(shapes.slab, edge="moulding"),
                default_material="stone",
            ),
            StyleEntry(
                "terrace",
                "an open terrace deck",
                ("residential", "pavilion"),
                (10.0, 10.0, 0.2),
                build(shapes.slab, edge="kerb"),
                default_material="timber",
            ),
        ),
    ),
    "balcony": (
        ("concrete", "steel", "timber", "stone"),
        "concrete",
        (
            StyleEntry(
                "slab",
                "a simple projecting concrete balcony slab",
                ("modern", "apartment"),
                (3.0, 1.5, 0.2),
                build(shapes.slab),
            ),
            StyleEntry(
                "cantilever",
                "a slim cantilevered steel balcony",
                ("modern",),
                (3.0, 1.5, 0.15),
                build(shapes.slab, edge="fascia"),
                default_material="steel",
            ),
            StyleEntry(
                "loggia",
                "a recessed loggia balcony with stone edges",
                ("classical", "mediterranean"),
                (3.0, 1.5, 0.25),
                build(shapes.slab, edge="coping"),
                default_material="stone",
            ),
        ),
    ),
    "railing": (
        ("steel", "wrought_iron", "glass", "timber"),
        "steel",
        (
            StyleEntry(
                "bars",
                "a railing of vertical bars between posts",
                ("traditional", "residential"),
                (3.0, 0.05, 1.05),
                build(shapes.railing, kind="bars"),
                default_material="wrought_iron",
            ),
            StyleEntry(
                "glass",
                "a frameless glass balustrade",
                ("modern", "glass"),
                (3.0, 0.05, 1.05),
                build(shapes.railing, kind="glass"),
                GLASS,
                default_material="steel",
            ),
            StyleEntry(
                "solid",
                "a solid parapet-like balustrade",
                ("modern", "classical"),
                (3.0, 0.15, 1.0),
                build(shapes.railing, kind="solid"),
            ),
        ),
    ),
    "stair": (
        ("concrete", "stone", "timber", "steel"),
        "stone",
        (
            StyleEntry(
                "straight",
                "a straight flight of entrance steps",
                ("residential",),
                (2.0, 1.5, 0.6),
                build(shapes.stair, cheeks=False),
                default_material="concrete",
            ),
            StyleEntry(
                "flared",
                "wide flared entrance steps of a grand building",
                ("classical", "civic"),
                (4.0, 2.0, 0.9),
                build(shapes.stair, cheeks=True),
            ),
            StyleEntry(
                "stepped_plinth",
                "steps running along a temple plinth",
                ("classical", "church"),
                (8.0, 1.5, 0.9),
                build(shapes.stair, cheeks=False),
            ),
        ),
    ),
    "pillar": (
        ("stone", "concrete", "marble", "timber"),
        "stone",
        (
            StyleEntry(
                "doric",
                "a plain classical doric column",
                ("classical", "church"),
                (0.6, 0.6, 4.0),
                build(shapes.pillar, kind="doric"),
            ),
            StyleEntry(
                "ionic",
                "an ionic column with scroll capitals",
                ("classical", "civic"),
                (0.6, 0.6, 4.5),
                build(shapes.pillar, kind="ionic"),
                default_material="marble",
            ),
            StyleEntry(
                "square",
                "a square modern pillar",
                ("modern",),
                (0.4, 0.4, 3.0),
                build(shapes.pillar, kind="square"),
                default_material="concrete",
            ),
        ),
    ),
    "chimney": (
        ("brick_red", "stone", "metal", "stucco"),
        "brick_red",
        (
            StyleEntry(
                "brick_stack",
                "a brick chimney stack with a cap",
                ("residential", "traditional"),
                (0.7, 0.7, 1.5),
                build(shapes.chimney, kind="brick_stack"),
            ),
            StyleEntry(
                "metal_flue",
                "a slim metal flue pipe",
                ("modern", "industrial"),
                (0.4, 0.4, 1.5),
                build(shapes.chimney, kind="metal_flue"),
                default_material="metal",
            ),
            StyleEntry(
                "stone_stack",
                "a heavy stone chimney",
                ("rural", "traditional"),
                (0.9, 0.9, 1.5),
                build(shapes.chimney, kind="stone_stack"),
                default_material="stone",
            ),
        ),
    ),
    "awning": (
        ("canvas", "glass", "metal", "copper"),
        "canvas",
        (
            StyleEntry(
                "fabric",
                "a sloped striped fabric awning over a shop front",
                ("shop", "traditional"),
                (3.0, 1.5, 0.6),
                build(shapes.awning, kind="fabric"),
            ),
            StyleEntry(
                "glass",
                "a glass canopy on steel brackets",
                ("modern", "office"),
                (3.0, 1.5, 0.3),
                build(shapes.awning, kind="glass"),
                {"brackets": "steel"},
                default_material="glass",
            ),
            StyleEntry(
                "metal",
                "a flat metal canopy",
                ("industrial", "modern"),
                (3.0, 1.5, 0.3),
                build(shapes.awning, kind="metal"),
                default_material="metal",
            ),
        ),
    ),
    "pipe": (
        ("zinc", "copper", "pvc", "steel"),
        "zinc",
        (
            StyleEntry(
                "downpipe",
                "a round rainwater downpipe",
                ("residential",),
                (0.12, 0.3, 6.0),
                build(shapes.pipe, kind="downpipe"),
            ),
            StyleEntry(
                "duct",
                "a large industrial duct",
                ("industrial",),
                (0.4, 0.4, 6.0),
                build(shapes.pipe, kind="duct"),
                default_material="steel",
            ),
            StyleEntry(
                "vent",
                "a slim vent pipe",
                ("modern",),
                (0.15, 0.15, 3.0),
                build(shapes.pipe, kind="vent"),
                default_material="pvc",
            ),
        ),
    ),
    "accessory": (
        ("metal", "timber", "plastic", "steel"),
        "metal",
        (
            StyleEntry(
                "rooftop_unit",
                "a rooftop air-conditioning unit",
                ("modern", "office", "industrial"),
                (2.0, 1.5, 1.2),
                build(shapes.accessory, kind="rooftop_unit"),
                mounts=("roof",),
            ),
            StyleEntry(
                "antenna",
                "a thin rooftop antenna mast",
                ("modern",),
                (0.3, 0.3, 2.0),
                build(shapes.accessory, kind="antenna"),
                mounts=("roof",),
            ),
            StyleEntry(
                "dormer",
                "a small dormer on a pitched roof",
                ("residential", "victorian"),
                (1.5, 1.5, 1.5),
                build(shapes.accessory, kind="dormer"),
                {"window": "glass"},
                default_material="timber",
                mounts=PITCHED_ROOFS,
            ),
            StyleEntry(
                "sign",
                "a shop sign board",
                ("shop",),
                (2.0, 0.1, 0.6),
                build(shapes.accessory, kind="sign"),
                default_material="plastic",
                mounts=("wall",),
            ),
            StyleEntry(
                "lamp",
                "a wall lamp",
                ("traditional",),
                (0.3, 0.3, 0.5),
                build(shapes.accessory, kind="lamp"),
                {"lantern": "glass"},
                mounts=("wall",),
            ),
        ),
    ),
}


def _mesh_arrays(solid: Manifold) -> tuple[np.ndarray, np.ndarray]:
    mesh = solid.to_mesh()
    return np.asarray(mesh.vert_properties[:, :3], dtype=np.float32), np.asarray(mesh.tri_verts, dtype=np.int32)


def _define_part_mesh(stage: Usd.Stage, path: str, solid: Manifold, rgb) -> None:
    points, triangles = _mesh_arrays(solid)
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(points))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(triangles), 3, np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(triangles.reshape(-1)))
    if len(points):
        mesh.CreateExtentAttr(
            Vt.Vec3fArray([Gf.Vec3f(*map(float, points.min(0))), Gf.Vec3f(*map(float, points.max(0)))])
        )
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDisplayColorPrimvar().Set([Gf.Vec3f(*rgb)])


def _add_material_variants(
    stage: Usd.Stage, root: Usd.Prim, materials: tuple[str, ...], default_material: str, fixed_materials: dict[str, str]
) -> None:
    """Bind the asset's parts to UsdPreviewSurface looks referenced from ../materials.usda, with
    a `material` variant set over the allowed materials: a USD browser shows the asset in each."""
    looks = stage.DefinePrim(root.GetPath().AppendChild("Looks"), "Scope")
    looks.GetReferences().AddReference("../materials.usda", "/Looks")

    def bind(prim: Usd.Prim, material: str) -> None:
        look = UsdShade.Material(stage.GetPrimAtPath(looks.GetPath().AppendChild(material)))
        UsdShade.MaterialBindingAPI.Apply(prim).Bind(look)

    for part, material in fixed_materials.items():
        bind(root.GetChild(part), material)
    variants = root.GetVariantSets().AddVariantSet("material")
    for material in materials:
        variants.AddVariant(material)
        variants.SetVariantSelection(material)
        with variants.GetVariantEditContext():
            bind(root, material)
    variants.SetVariantSelection(default_material)


def write_style_asset(
    folder: Path, category: str, materials: tuple[str, ...], default_material: str, entry: StyleEntry
) -> Path:
    path = folder / category / f"{entry.name}.usda"
    if path.exists():
        path.unlink()
    stage = create_stage(path, entry.name)
    root = UsdGeom.Xform.Define(stage, f"/{entry.name}").GetPrim()
    Usd.ModelAPI(root).SetKind(Kind.Tokens.component)
    Usd.ModelAPI(root).SetAssetInfo(
        {
            "identifier": Sdf.AssetPath(f"./{entry.name}.usda"),
            "name": f"{category}/{entry.name}",
            "version": LIBRARY_VERSION,
        }
    )
    shape = entry.shape(entry.size_ratio)
    profiles = {name: spec for name, (_, spec) in shape.parts.items() if isinstance(spec, ProfileSpec)}
    tiles = {name: spec for name, (_, spec) in shape.parts.items() if isinstance(spec, TileSpec)}
    solids = {name: solid for name, (_, solid) in shape.parts.items() if isinstance(solid, Manifold)}
    solids |= {name: build_profile(spec, entry.size_ratio, entry.size_ratio) for name, spec in profiles.items()}
    root.SetCustomDataByKey(
        "bb",
        {
            "category": category,
            "styleTags": Vt.StringArray(list(entry.tags)),
            "description": entry.description,
            "sizeRatio": Gf.Vec3d(*entry.size_ratio),
            "materials": Vt.StringArray(list(materials)),
            "defaultMaterial": entry.default_material or default_material,
            "stretch": {name: rule for name, (rule, _) in shape.parts.items()},
            "stretchAxes": shape.stretch_axes,
            "border": Vt.DoubleArray(shape.border.flat()),
            "tiles": {name: spec.to_custom_data() for name, spec in tiles.items()},
            "profiles": {name: spec.to_custom_data() for name, spec in profiles.items()},
            "fixedMaterials": dict(entry.fixed_materials),
            "mounts": Vt.StringArray(list(entry.mounts)),
            **(
                {"setback": float(entry.setback_m), "projection": float(entry.projection_m)}
                if category in OPENINGS
                else {}
            ),
        },
    )
    for name in shape.parts:
        tile = tiles.get(name)
        solid = build_tiles(tile, entry.size_ratio, solids.get(tile.clip)) if tile else solids[name]
        material = entry.fixed_materials.get(name, entry.default_material or default_material)
        _define_part_mesh(stage, f"/{entry.name}/{name}", solid, MATERIALS[material][0])
    _add_material_variants(stage, root, materials, entry.default_material or default_material, entry.fixed_materials)
    stage.GetRootLayer().Save()
    return path


def _define_diffuse_texture(stage: Usd.Stage, look: str, rgb) -> None:
    """A texture slot an artist can fill: a UsdUVTexture reading the meshes' `st` (metres, so a
    tiling texture of 1 m repeats once a metre) through a UsdPrimvarReader_float2, repeating, its
    fallback the look's colour. It is left out of the surface (no file ships, and readers would
    draw an unset texture as missing): connecting `PreviewSurface.inputs:diffuseColor` to its
    `outputs:rgb` and setting its `inputs:file`, in edits.usda, textures the look."""
    reader = UsdShade.Shader.Define(stage, f"{look}/st_reader")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    reader.CreateOutput("result", Sdf.ValueTypeNames.Float2)
    texture = UsdShade.Shader.Define(stage, f"{look}/diffuse_texture")
    texture.CreateIdAttr("UsdUVTexture")
    texture.CreateInput("file", Sdf.ValueTypeNames.Asset)
    texture.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
    texture.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
    texture.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
    texture.CreateInput("fallback", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*rgb, 1.0))
    texture.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)


def write_materials(folder: Path) -> Path:
    path = folder / "materials.usda"
    if path.exists():
        path.unlink()
    stage = create_stage(path, "Looks")
    stage.DefinePrim("/Looks", "Scope")
    for name, (rgb, roughness, metallic, opacity, description) in MATERIALS.items():
        material = UsdShade.Material.Define(stage, f"/Looks/{name}")
        material.GetPrim().SetDocumentation(description)
        shader = UsdShade.Shader.Define(stage, f"/Looks/{name}/PreviewSurface")
        shader.CreateIdAttr("UsdPreviewSurface")
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*rgb))
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(roughness)
        shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(metallic)
        shader.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(opacity)
        material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
        _define_diffuse_texture(stage, f"/Looks/{name}", rgb)
    stage.GetRootLayer().Save()
    return path


def write_library(folder: Path) -> list[Path]:
    written = [write_materials(folder)]
    for category, (materials, default_material, styles) in LIBRARY.items():
        for entry in styles:
            written.append(write_style_asset(folder, category, materials, default_material, entry))
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent.parent / "asset_prims")
    args = parser.parse_args()
    paths = write_library(args.out)
    print(f"wrote {len(paths)} files into {args.out}")


if __name__ == "__main__":
    main()
