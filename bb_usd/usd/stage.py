"""Authors a building's layered stage from a styled RuleLayout (ARCHITECTURE §3).

Files, all in one output folder:
- `layout.usda`: the hierarchy, schemas, box attributes, semantics labels, extentsHint (by
  purpose), each component's render `Geom` and its `Proxy` box (`purposes.py`), the
  `style` and `material` variant sets with every variant's payload and bindings, and the
  category classes every component inherits (`classes.py`). Its default selections, on each
  component's `/_choices/<id>` class, are the planner-free choice (the asset retrieved by
  size ratio, with its default material).
- `styles.usda`: only the planner's variant selections and the BBStyleAPI attributes (on the
  same `/_choices/<id>` classes), so re-planning never touches layout.usda.
- `edits.usda`: created empty once and never overwritten; user edits land there.
- `building.usda`: the root: sublayers [edits, styles, layout] (strongest first).

Every layer sets metersPerUnit = 1, upAxis = Z and defaultPrim = Building. Paths in the stage
are built only from validated component ids (USD identifiers), never from raw user text.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdSemantics, UsdShade, Vt

from bb_usd.assets.library import AssetLibrary
from bb_usd.layout import CATEGORIES, Component, RuleLayout
from bb_usd.pcg.build import ComponentGeometry, geometry_path
from bb_usd.pcg.payload import GEOM_PRIM
from bb_usd.usd import schemas as S
from bb_usd.usd.classes import add_class_inherits, choices_path, define_classes
from bb_usd.usd.layers import create_stage
from bb_usd.usd.purposes import define_proxy, extents_hint, set_display_colour

ROOT_PRIM = "Building"
LOOKS = "Looks"
STYLE_SET = "style"
MATERIAL_SET = "material"
SEMANTIC_TAXONOMY = "category"
EDITS_FILE = "edits.usda"
STYLES_FILE = "styles.usda"
LAYOUT_FILE = "layout.usda"
LAYER_FILES = (EDITS_FILE, STYLES_FILE, LAYOUT_FILE)  # strongest first
ROOT_FILE = "building.usda"
ASSET_VERSION = "1"


def prim_paths(layout: RuleLayout) -> dict[str, Sdf.Path]:
    """Each component's prim path: nested under its parent, so openings live under their wall."""
    by_id = {c.id: c for c in layout.components}
    paths: dict[str, Sdf.Path] = {}

    def path_of(comp: Component) -> Sdf.Path:
        if comp.id not in paths:
            parent = path_of(by_id[comp.parent]) if comp.parent else Sdf.Path(f"/{ROOT_PRIM}")
            paths[comp.id] = parent.AppendChild(comp.id)
        return paths[comp.id]

    for comp in layout.components:
        path_of(comp)
    return paths


def subtree_extent(comp: Component, layout: RuleLayout) -> tuple[np.ndarray, np.ndarray]:
    """The world box holding a component's box and all its descendants' (metres)."""
    lo, hi = (
        np.asarray(comp.center_m) - np.asarray(comp.size_m) / 2,
        np.asarray(comp.center_m) + np.asarray(comp.size_m) / 2,
    )
    for child in layout.children(comp.id):
        clo, chi = subtree_extent(child, layout)
        lo, hi = np.minimum(lo, clo), np.maximum(hi, chi)
    return lo, hi


def _define_building(stage: Usd.Stage, layout: RuleLayout, name: str) -> Usd.Prim:
    building = stage.DefinePrim(f"/{ROOT_PRIM}", S.BUILDING_TYPE)
    model = Usd.ModelAPI(building)
    model.SetKind(Kind.Tokens.assembly)
    model.SetAssetInfo({"identifier": Sdf.AssetPath(f"./{ROOT_FILE}"), "name": name, "version": ASSET_VERSION})
    building.GetAttribute(S.ATTR_PROMPT).Set(layout.prompt)
    if layout.seed is not None:
        building.GetAttribute(S.ATTR_SEED).Set(int(layout.seed))
    building.GetAttribute(S.ATTR_GENERATOR).Set(layout.generator.label())
    building.GetAttribute(S.ATTR_SCALE).Set(float(layout.scale_m))
    if layout.storeys is not None:
        building.GetAttribute(S.ATTR_STOREYS).Set(int(layout.storeys))
    return building


def _record_sampling(stage: Usd.Stage, layout: RuleLayout) -> None:
    """The verifier's verdict and the attachment step's dropped and added boxes, in the layer's
    customLayerData (`bb:verdict`, `bb:dropped`, `bb:added`), so a user sees why this layout
    was kept and what the rules changed."""
    data = {}
    if layout.verdict is not None:
        v = layout.verdict
        data["bb:verdict"] = {
            "candidates": v.candidates,
            "chosen": v.chosen,
            "penalty": v.penalty,
            "parts": dict(v.parts),
            "penalties": Vt.DoubleArray(v.penalties),
        }
    if layout.dropped:
        data["bb:dropped"] = Vt.StringArray([f"{d.id}: {d.reason}" for d in layout.dropped])
    if layout.added:
        data["bb:added"] = Vt.StringArray([f"{a.id}: {a.reason}" for a in layout.added])
    if data:
        stage.GetRootLayer().customLayerData = data


def _define_looks(stage: Usd.Stage, library: AssetLibrary) -> None:
    source = Sdf.Layer.FindOrOpen(str(library.materials_path))
    Sdf.CopySpec(source, f"/{LOOKS}", stage.GetRootLayer(), f"/{ROOT_PRIM}/{LOOKS}")


def _look_path(material: str) -> Sdf.Path:
    return Sdf.Path(f"/{ROOT_PRIM}/{LOOKS}/{material}")


def _bind(stage: Usd.Stage, prim_path: Sdf.Path, material: str) -> None:
    prim = stage.OverridePrim(prim_path)
    binding = UsdShade.MaterialBindingAPI.Apply(prim)
    binding.Bind(UsdShade.Material(stage.GetPrimAtPath(_look_path(material))))


def define_component(
    stage: Usd.Stage,
    comp: Component,
    path: Sdf.Path,
    layout: RuleLayout,
    library: AssetLibrary,
    geometry: ComponentGeometry,
    paths: dict[str, Sdf.Path],
) -> None:
    """Author one component prim at `path` in the stage's edit target: its schema attributes,
    transform relative to its parent, extents, attachment, procedural record and the `style`
    and `material` variant sets (a payload and bindings per variant). layout.usda is written
    with it, and so is a component that `bb-usd edit --add` puts into edits.usda."""
    prim = stage.DefinePrim(path, S.COMPONENT_TYPE)
    Usd.ModelAPI(prim).SetKind(Kind.Tokens.group)
    choices = add_class_inherits(prim, comp.category)
    prim.GetAttribute(S.ATTR_CATEGORY).Set(comp.category)
    prim.GetAttribute(S.ATTR_SIZE).Set(Gf.Vec3f(*comp.size_m))
    if comp.box_index is not None:
        prim.GetAttribute(S.ATTR_BOX_INDEX).Set(int(comp.box_index))
    prim.GetAttribute(S.ATTR_FLOATING).Set(bool(comp.floating))

    labels = UsdSemantics.LabelsAPI.Apply(prim, SEMANTIC_TAXONOMY)
    labels.CreateLabelsAttr([comp.category])

    parent_centre = np.asarray(layout.component(comp.parent).center_m) if comp.parent else np.zeros(3)
    UsdGeom.Xformable(prim).AddTranslateOp().Set(Gf.Vec3d(*(np.asarray(comp.center_m) - parent_centre)))
    centre = np.asarray(comp.center_m)
    half = np.asarray(comp.size_m) / 2
    # The baked geometry may reach past the box (a roof's eaves, a wall's cladding).
    geom_lo, geom_hi = (
        (np.asarray(geometry.extent[0]), np.asarray(geometry.extent[1])) if geometry.extent else (-half, half)
    )
    lo, hi = subtree_extent(comp, layout)
    subtree = (np.minimum(lo - centre, geom_lo), np.maximum(hi - centre, geom_hi))
    UsdGeom.ModelAPI(prim).SetExtentsHint(extents_hint(render=subtree, proxy=subtree))

    if comp.attachment is not None:
        prim.ApplyAPI(S.ATTACHMENT_API)
        prim.GetRelationship(S.REL_ATTACHMENT_TARGET).SetTargets([paths[comp.attachment.target]])
        prim.GetAttribute(S.ATTR_ATTACHMENT_FACE).Set(comp.attachment.face)
        prim.GetAttribute(S.ATTR_ATTACHMENT_UV).Set(Gf.Vec2f(*comp.attachment.uv))

    default = library.style(comp.category, geometry.default_style)
    prim.ApplyAPI(S.PROCEDURAL_API)
    prim.GetAttribute(S.ATTR_PCG_ASSET).Set(default.asset_id)
    prim.GetAttribute(S.ATTR_PCG_INPUTS_HASH).Set(geometry.inputs_hash)
    prim.GetAttribute(S.ATTR_PCG_VERSION).Set(int(geometry.pcg_version))

    geom = UsdGeom.Xform.Define(stage, path.AppendChild(GEOM_PRIM)).GetPrim()
    Usd.ModelAPI(geom).SetKind(Kind.Tokens.component)
    UsdGeom.ModelAPI(geom).SetExtentsHint(extents_hint(render=(geom_lo, geom_hi)))
    UsdShade.MaterialBindingAPI.Apply(geom)
    proxy = define_proxy(stage, path, geom_lo, geom_hi)
    UsdShade.MaterialBindingAPI.Apply(proxy)

    styles = prim.GetVariantSets().AddVariantSet(STYLE_SET)
    for style in library.styles(comp.category):
        styles.AddVariant(style.name)
        styles.SetVariantSelection(style.name)
        with styles.GetVariantEditContext():
            geom.GetPayloads().AddPayload(Sdf.Payload(f"./{geometry_path(comp.id, style.name)}"))
            for part, material in style.fixed_materials.items():
                _bind(stage, geom.GetPath().AppendChild(part), material)
    styles.ClearVariantSelection()  # the selections go on the choices class, below the category's

    materials = prim.GetVariantSets().AddVariantSet(MATERIAL_SET)
    for material in library.materials(comp.category):
        materials.AddVariant(material)
        materials.SetVariantSelection(material)
        with materials.GetVariantEditContext():
            _bind(stage, geom.GetPath(), material)
            _bind(stage, proxy.GetPath(), material)
            set_display_colour(proxy, library.looks[material].diffuse)
    materials.ClearVariantSelection()
    choices.GetVariantSets().SetSelection(STYLE_SET, default.name)
    choices.GetVariantSets().SetSelection(MATERIAL_SET, default.default_material)


def write_layout_layer(
    path: Path, layout: RuleLayout, library: AssetLibrary, geometry: dict[str, ComponentGeometry], name: str
) -> Path:
    """Author layout.usda: everything except the planner's choices and the user's edits."""
    stage = create_stage(path, ROOT_PRIM)
    _define_building(stage, layout, name)
    _record_sampling(stage, layout)
    _define_looks(stage, library)
    define_classes(stage, set(CATEGORIES))
    paths = prim_paths(layout)
    for comp in sorted(layout.components, key=lambda c: len(paths[c.id].pathString)):
        define_component(stage, comp, paths[comp.id], layout, library, geometry[comp.id], paths)
    S.author_fallback_prim_types(stage)
    stage.GetRootLayer().Save()
    return path


def write_styles_layer(path: Path, layout: RuleLayout) -> Path:
    """Author styles.usda: the planner's variant selections and BBStyleAPI attributes only, on
    each component's choices class (`classes.py`), so a category class opinion still wins."""
    stage = create_stage(path, ROOT_PRIM)
    stage.OverridePrim(f"/{ROOT_PRIM}")
    for comp in layout.components:
        if comp.style is None:
            continue
        prim = stage.OverridePrim(choices_path(comp.id))
        prim.ApplyAPI(S.STYLE_API)
        prim.GetVariantSets().GetVariantSet(STYLE_SET).SetVariantSelection(comp.style.family)
        prim.GetVariantSets().GetVariantSet(MATERIAL_SET).SetVariantSelection(comp.style.material)
        prim.CreateAttribute(S.ATTR_STYLE_FAMILY, Sdf.ValueTypeNames.String).Set(comp.style.family)
        prim.CreateAttribute(S.ATTR_STYLE_MATERIAL, Sdf.ValueTypeNames.String).Set(comp.style.material)
        prim.CreateAttribute(S.ATTR_STYLE_SOURCE, Sdf.ValueTypeNames.String).Set(comp.style.source)
        prim.CreateAttribute(S.ATTR_STYLE_RATIONALE, Sdf.ValueTypeNames.String).Set(comp.style.rationale)
    stage.GetRootLayer().Save()
    return path


def ensure_edits_layer(path: Path) -> Path:
    """Create an empty edits.usda unless one exists: user edits are never overwritten."""
    if not path.exists():
        stage = create_stage(path, ROOT_PRIM)
        stage.GetRootLayer().Save()
    return path


def write_root_layer(path: Path) -> Path:
    stage = create_stage(path, ROOT_PRIM)
    stage.GetRootLayer().subLayerPaths = [f"./{name}" for name in LAYER_FILES]
    S.author_fallback_prim_types(stage)
    stage.GetRootLayer().Save()
    return path


def write_stage(
    out_dir: Path, layout: RuleLayout, library: AssetLibrary, geometry: dict[str, ComponentGeometry], name: str
) -> Path:
    """Write all four layers into `out_dir` and return the root layer's path."""
    write_layout_layer(out_dir / LAYOUT_FILE, layout, library, geometry, name)
    write_styles_layer(out_dir / STYLES_FILE, layout)
    ensure_edits_layer(out_dir / EDITS_FILE)
    return write_root_layer(out_dir / ROOT_FILE)
