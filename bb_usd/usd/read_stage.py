"""Reads a building back from its composed stage: the RuleLayout that all layers together say.

This is what edits and rebuilds work from, so an opinion authored by any tool in edits.usda, or
in a layer placed above it in building.usda's sublayers, counts exactly like one of ours:
sizes (bb:size), positions (the composed transforms), removals (inactive prims are left out),
attachments and the selected `style` and `material` variants.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pxr import Sdf, Usd, UsdGeom

from bb_usd.errors import InputError
from bb_usd.layout import Attachment, Component, Generator, RuleLayout, Style
from bb_usd.usd import schemas as S
from bb_usd.usd.stage import EDITS_FILE, MATERIAL_SET, ROOT_FILE, ROOT_PRIM, STYLE_SET


@dataclass
class Building:
    """An open building: its composed stage, its edits layer and the layout they compose to."""

    folder: Path
    stage: Usd.Stage
    edits: Sdf.Layer
    layout: RuleLayout
    paths: dict[str, Sdf.Path]          # component id -> prim path, active components only

    def prim(self, component_id: str) -> Usd.Prim:
        return self.stage.GetPrimAtPath(self.paths[component_id])

    def refresh(self) -> None:
        """Re-read the layout after opinions were authored into the stage."""
        self.layout, self.paths = composed_layout(self.stage)


def open_building(folder: Path) -> Building:
    folder = Path(folder)
    root = folder / ROOT_FILE
    if not root.is_file():
        raise InputError(f"{folder}: no {ROOT_FILE} in this folder (is it a bb-usd output folder?)")
    edits_path = folder / EDITS_FILE
    if not edits_path.is_file():
        raise InputError(f"{edits_path}: missing; bb-usd writes edits only there")
    stage = Usd.Stage.Open(str(root), Usd.Stage.LoadNone)
    if stage is None:
        raise InputError(f"{root}: cannot open as a USD stage")
    # Layers stay cached per process: read what is on disk now, not an earlier open's state.
    stage.Reload()
    edits = next((layer for layer in stage.GetLayerStack(includeSessionLayers=False)
                  if Path(layer.realPath or "").resolve() == edits_path.resolve()), None)
    if edits is None:
        raise InputError(f"{root}: {EDITS_FILE} is not among its sublayers")
    layout, paths = composed_layout(stage)
    return Building(folder=folder, stage=stage, edits=edits, layout=layout, paths=paths)


def _component(prim: Usd.Prim, xforms: UsdGeom.XformCache, stage: Usd.Stage) -> Component:
    name = prim.GetName()
    size = prim.GetAttribute(S.ATTR_SIZE).Get()
    category = prim.GetAttribute(S.ATTR_CATEGORY).Get()
    if size is None or category is None:
        raise InputError(f"{prim.GetPath()}: a {S.COMPONENT_TYPE} needs {S.ATTR_CATEGORY} and {S.ATTR_SIZE}")
    centre = xforms.GetLocalToWorldTransform(prim).ExtractTranslation()
    parent = prim.GetParent()
    attachment = None
    targets = prim.GetRelationship(S.REL_ATTACHMENT_TARGET).GetTargets() if prim.HasAPI(S.ATTACHMENT_API) else []
    if targets and stage.GetPrimAtPath(targets[0]).IsActive():
        uv = prim.GetAttribute(S.ATTR_ATTACHMENT_UV).Get()
        attachment = Attachment(target=targets[0].name, face=str(prim.GetAttribute(S.ATTR_ATTACHMENT_FACE).Get()),
                                uv=(float(uv[0]), float(uv[1])))
    variants = prim.GetVariantSets()
    family = variants.GetVariantSet(STYLE_SET).GetVariantSelection()
    material = variants.GetVariantSet(MATERIAL_SET).GetVariantSelection()
    source = prim.GetAttribute(S.ATTR_STYLE_SOURCE)
    rationale = prim.GetAttribute(S.ATTR_STYLE_RATIONALE)
    style = Style(family=family, material=material,
                  source=(source.Get() if source and source.HasAuthoredValue() else "layout"),
                  rationale=(rationale.Get() if rationale and rationale.HasAuthoredValue() else "")) if family and material else None
    box_index = prim.GetAttribute(S.ATTR_BOX_INDEX).Get()
    return Component(
        id=name, category=category, center_m=tuple(float(v) for v in centre), size_m=tuple(float(v) for v in size),
        parent=parent.GetName() if parent.GetTypeName() == S.COMPONENT_TYPE else None, attachment=attachment,
        style=style, floating=bool(prim.GetAttribute(S.ATTR_FLOATING).Get()),
        box_index=box_index if box_index is not None and box_index >= 0 else None)


def composed_layout(stage: Usd.Stage) -> tuple[RuleLayout, dict[str, Sdf.Path]]:
    building = stage.GetPrimAtPath(f"/{ROOT_PRIM}")
    if not building:
        raise InputError(f"{stage.GetRootLayer().identifier}: no /{ROOT_PRIM} prim")
    xforms = UsdGeom.XformCache()
    components, paths = [], {}
    for prim in Usd.PrimRange(building):   # active prims only: a removed component is left out
        if prim.GetTypeName() == S.COMPONENT_TYPE:
            components.append(_component(prim, xforms, stage))
            paths[prim.GetName()] = prim.GetPath()
    # The generated order (box order), then added components by id: the order the layout had.
    components.sort(key=lambda c: (c.box_index is None, c.box_index or 0, c.id))
    seed = building.GetAttribute(S.ATTR_SEED).Get()
    storeys = building.GetAttribute(S.ATTR_STOREYS).Get()
    try:
        layout = RuleLayout(
            prompt=building.GetAttribute(S.ATTR_PROMPT).Get() or "", seed=seed,
            scale_m=float(building.GetAttribute(S.ATTR_SCALE).Get() or 1.0),
            generator=Generator(source="user"), storeys=storeys, components=components)
    except ValueError as exc:
        raise InputError(f"{stage.GetRootLayer().identifier}: the composed stage is not a valid building: "
                         f"{str(exc).splitlines()[-1].strip()}") from None
    return layout, paths


def all_component_names(stage: Usd.Stage) -> set[str]:
    """Every component prim name, removed (inactive) ones included."""
    return {p.GetName() for p in stage.TraverseAll() if p.GetTypeName() == S.COMPONENT_TYPE}
