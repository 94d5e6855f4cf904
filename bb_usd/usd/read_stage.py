"""Reads a building back from its composed stage: the RuleLayout that all layers together say.

This is what edits and rebuilds work from, so an opinion authored by any tool in edits.usda, or
in a layer placed above it in building.usda's sublayers, counts exactly like one of ours:
sizes (bb:size), positions (the composed transforms), removals (inactive prims are left out),
attachments and the selected `style` and `material` variants.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import cast

from pxr import Sdf, Tf, Usd, UsdGeom
from pydantic import ValidationError

from bb_usd.errors import InputError, one_line
from bb_usd.layout import Attachment, Component, Face, Generator, RuleLayout, Style
from bb_usd.layout_files import describe_validation_error
from bb_usd.usd import schemas as S
from bb_usd.usd.stage import EDITS_FILE, MATERIAL_SET, ROOT_FILE, ROOT_PRIM, STYLE_SET


@dataclass
class Building:
    """An open building: its composed stage, its edits layer and the layout they compose to."""

    folder: Path
    stage: Usd.Stage
    edits: Sdf.Layer
    layout: RuleLayout
    paths: dict[str, Sdf.Path]  # component id -> prim path, active components only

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
    check_layer_stack(root)
    stage = Usd.Stage.Open(str(root), Usd.Stage.LoadNone)
    if stage is None:
        raise InputError(f"{root}: cannot open as a USD stage")
    edits = next(
        (
            layer
            for layer in stage.GetLayerStack(includeSessionLayers=False)
            if Path(layer.realPath or "").resolve() == edits_path.resolve()
        ),
        None,
    )
    if edits is None:
        raise InputError(f"{root}: {EDITS_FILE} is not among its sublayers")
    layout, paths = composed_layout(stage)
    return Building(folder=folder, stage=stage, edits=edits, layout=layout, paths=paths)


def open_layer_as_on_disk(path: str) -> Sdf.Layer | None:
    """The layer at `path` as the file is now, or None where there is no file. Layers stay cached
    per process, so a cached one (with no unsaved edits) is reloaded: a no-op unless the file
    changed since it was read. Raises Tf.ErrorException for a file that does not parse."""
    cached = Sdf.Layer.Find(path)
    if cached is not None and not cached.dirty:
        cached.Reload()
    return Sdf.Layer.FindOrOpen(path)  # a strong reference; Find() gives a weak handle


def check_layer_stack(root: Path) -> None:
    """Every layer in root's sublayer tree exists, parses and appears once on its branch.

    USD itself skips a sublayer it cannot load (with a warning) and composes the rest, so an edit
    would land on a stage missing a whole layer's opinions; here another tool's broken layer is a
    one-line error naming it instead. Each layer is read as it is on disk now, so the stage that
    opens next composes that."""

    def visit(path: str, branch: tuple[str, ...]) -> None:
        if path in branch:
            cycle = " -> ".join(Path(p).name for p in (*branch[branch.index(path) :], path))
            raise InputError(f"{branch[-1]}: its sublayers form a cycle ({cycle})")
        try:
            layer = open_layer_as_on_disk(path)
        except Tf.ErrorException as exc:
            raise InputError(f"{path}: cannot be read as a USD layer: {one_line(exc)}") from None
        if layer is None:
            raise InputError(f"{path}: missing" + (f" (a sublayer of {branch[-1]})" if branch else ""))
        for sublayer in layer.subLayerPaths:
            visit(layer.ComputeAbsolutePath(sublayer), (*branch, path))

    visit(str(Path(root).resolve()), ())


def _schema_value(prim: Usd.Prim, name: str):
    """The composed value of schema attribute `name`, refused (naming the layer) when some layer
    authored it with another type than the schema gives it: USD composes such a value anyway."""
    attribute = prim.GetAttribute(name)
    if not attribute:
        return None
    definition = prim.GetPrimDefinition().GetAttributeDefinition(name)
    if definition:
        expected = definition.GetTypeName()
        for spec in attribute.GetPropertyStack(Usd.TimeCode.Default()):
            if spec.typeName.type != expected.type:
                raise InputError(
                    f"{spec.layer.identifier}: {prim.GetPath()}.{name} is authored as "
                    f"{spec.typeName}; the schema makes it {expected}"
                )
    return attribute.Get()


def _variant_selection(prim: Usd.Prim, set_name: str) -> str:
    """The selection in `set_name`, refused (naming the layer) when it names no variant of the set."""
    variant_set = prim.GetVariantSets().GetVariantSet(set_name)
    selection = variant_set.GetVariantSelection()
    if selection and selection not in variant_set.GetVariantNames():
        layer = next(
            (
                spec.layer.identifier
                for spec in prim.GetPrimStack()
                if spec.variantSelections.get(set_name) == selection
            ),
            "a layer",
        )
        raise InputError(
            f"{layer}: {prim.GetPath()} selects {set_name} variant '{selection}', which it does "
            f"not have (it has {', '.join(variant_set.GetVariantNames())})"
        )
    return selection


def _component(prim: Usd.Prim, xforms: UsdGeom.XformCache, stage: Usd.Stage) -> Component:
    name = prim.GetName()
    size = _schema_value(prim, S.ATTR_SIZE)
    category = _schema_value(prim, S.ATTR_CATEGORY)
    if size is None or category is None:
        raise InputError(f"{prim.GetPath()}: a {S.COMPONENT_TYPE} needs {S.ATTR_CATEGORY} and {S.ATTR_SIZE}")
    centre = xforms.GetLocalToWorldTransform(prim).ExtractTranslation()
    parent = prim.GetParent()
    attachment = None
    targets = prim.GetRelationship(S.REL_ATTACHMENT_TARGET).GetTargets() if prim.HasAPI(S.ATTACHMENT_API) else []
    if targets and stage.GetPrimAtPath(targets[0]).IsActive():
        uv = _schema_value(prim, S.ATTR_ATTACHMENT_UV)
        attachment = Attachment(
            target=targets[0].name,
            face=cast(Face, str(_schema_value(prim, S.ATTR_ATTACHMENT_FACE))),  # Attachment validates it
            uv=(float(uv[0]), float(uv[1])),
        )
    family = _variant_selection(prim, STYLE_SET)
    material = _variant_selection(prim, MATERIAL_SET)
    source = prim.GetAttribute(S.ATTR_STYLE_SOURCE)
    rationale = prim.GetAttribute(S.ATTR_STYLE_RATIONALE)
    style = (
        Style(
            family=family,
            material=material,
            source=(source.Get() if source and source.HasAuthoredValue() else "layout"),
            rationale=(rationale.Get() if rationale and rationale.HasAuthoredValue() else ""),
        )
        if family and material
        else None
    )
    box_index = _schema_value(prim, S.ATTR_BOX_INDEX)
    fields = dict(
        id=name,
        category=category,
        center_m=tuple(float(v) for v in centre),
        size_m=tuple(float(v) for v in size),
        parent=parent.GetName() if parent.GetTypeName() == S.COMPONENT_TYPE else None,
        attachment=attachment,
        style=style,
        floating=bool(_schema_value(prim, S.ATTR_FLOATING)),
        box_index=box_index if box_index is not None and box_index >= 0 else None,
    )
    try:
        return Component(**fields)
    except ValidationError as exc:
        raise InputError(describe_validation_error(exc, fields, str(prim.GetPath()))) from None


def composed_layout(stage: Usd.Stage) -> tuple[RuleLayout, dict[str, Sdf.Path]]:
    building = stage.GetPrimAtPath(f"/{ROOT_PRIM}")
    if not building:
        raise InputError(f"{stage.GetRootLayer().identifier}: no /{ROOT_PRIM} prim")
    xforms = UsdGeom.XformCache()
    components, paths = [], {}
    for prim in Usd.PrimRange(building):  # active prims only: a removed component is left out
        if prim.GetTypeName() == S.COMPONENT_TYPE:
            components.append(_component(prim, xforms, stage))
            paths[prim.GetName()] = prim.GetPath()
    # The generated order (box order), then added components by id: the order the layout had.
    components.sort(key=lambda c: (c.box_index is None, c.box_index or 0, c.id))
    seed = _schema_value(building, S.ATTR_SEED)
    storeys = _schema_value(building, S.ATTR_STOREYS)
    try:
        layout = RuleLayout(
            prompt=_schema_value(building, S.ATTR_PROMPT) or "",
            seed=seed,
            scale_m=float(_schema_value(building, S.ATTR_SCALE) or 1.0),
            generator=Generator(source="user"),
            storeys=storeys,
            components=components,
        )
    except ValueError as exc:
        raise InputError(
            f"{stage.GetRootLayer().identifier}: the composed stage is not a valid building: "
            f"{str(exc).splitlines()[-1].strip()}"
        ) from None
    return layout, paths


def all_component_names(stage: Usd.Stage) -> set[str]:
    """Every component prim name, removed (inactive) ones included."""
    return {p.GetName() for p in stage.TraverseAll() if p.GetTypeName() == S.COMPONENT_TYPE}
