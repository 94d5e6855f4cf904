"""bb-usd's own validators: each a small `Rule` with its name and description (in the spirit of
OpenUSD's complianceChecker.py). `context.py` holds what they share; `RULES` lists them in the
order a report reads them."""

from __future__ import annotations

import math
from collections.abc import Iterator

from pxr import Gf, Kind, Sdf, Usd, UsdGeom, UsdSemantics, UsdShade

from bb_usd.pcg.payload import GEOM_PRIM
from bb_usd.usd import schemas as S
from bb_usd.usd.stage import ROOT_PRIM, SEMANTIC_TAXONOMY, STYLE_SET
from bb_usd.usd.validation.context import (
    OPENING_CATEGORIES,
    WALL_CATEGORY,
    Finding,
    Rule,
    RunContext,
    StylePayload,
    component_category,
    components_of,
    is_baked,
    is_component,
    prim_kind,
    style_payloads,
)


class OpeningAttachedRule(Rule):
    name = "bb:openingAttached"
    description = (
        "Every door and window is attached (BBAttachmentAPI) to a wall BBComponent. A "
        "warning, not an error, where bb:floating is true (a declared quality metric)."
    )
    schema_types = (S.COMPONENT_TFTYPE,)

    def check_prim(self, prim, run):
        category = component_category(prim)
        if category not in OPENING_CATEGORIES:
            return
        severity = "warning" if prim.GetAttribute(S.ATTR_FLOATING).Get() else "error"
        if S.ATTACHMENT_API not in prim.GetAppliedSchemas():
            yield Finding(
                "NotAttached", f"{category} is not attached to a wall (no {S.ATTACHMENT_API})", prim.GetPath(), severity
            )
            return
        targets = prim.GetRelationship(S.REL_ATTACHMENT_TARGET).GetTargets()
        if not targets:
            yield Finding(
                "NotAttached",
                f"{category} is not attached to a wall ({S.REL_ATTACHMENT_TARGET} has no target)",
                prim.GetPath(),
                severity,
            )
            return
        for target_path in targets:
            target = prim.GetStage().GetPrimAtPath(target_path) if target_path.IsPrimPath() else None
            if not is_component(target):
                continue  # bb:attachmentTarget reports it
            if component_category(target) != WALL_CATEGORY:
                yield Finding(
                    "TargetNotWall",
                    f"{category} is not attached to a wall: "
                    f"its target <{target_path}> is a {component_category(target)}",
                    prim.GetPath(),
                    severity,
                )


class AttachmentTargetRule(Rule):
    name = "bb:attachmentTarget"
    description = "Every BBAttachmentAPI has exactly one target, an existing BBComponent other than itself."
    schema_types = (S.ATTACHMENT_API_TFTYPE,)

    def check_prim(self, prim, run):
        targets = prim.GetRelationship(S.REL_ATTACHMENT_TARGET).GetTargets()
        if len(targets) != 1:
            yield Finding(
                "TargetCount", f"{S.REL_ATTACHMENT_TARGET} has {len(targets)} targets, expected 1", prim.GetPath()
            )
        for target_path in targets:
            target = prim.GetStage().GetPrimAtPath(target_path) if target_path.IsPrimPath() else None
            if target_path == prim.GetPath():
                yield Finding("TargetIsSelf", "attachment target is the component itself", prim.GetPath())
            elif not target:
                yield Finding("TargetMissing", f"attachment target <{target_path}> does not exist", prim.GetPath())
            elif not is_component(target):
                yield Finding(
                    "TargetNotComponent",
                    f"attachment target <{target_path}> is a "
                    f"{target.GetTypeName() or 'typeless prim'}, not a {S.COMPONENT_TYPE}",
                    prim.GetPath(),
                )


class PositiveSizeRule(Rule):
    name = "bb:positiveSize"
    description = "bb:size is authored and every component of it is finite and > 0 (metres)."
    schema_types = (S.COMPONENT_TFTYPE,)

    def check_prim(self, prim, run):
        size = prim.GetAttribute(S.ATTR_SIZE).Get()
        if size is None:
            yield Finding("NoSize", f"{S.ATTR_SIZE} has no value", prim.GetPath())
        elif not isinstance(size, Gf.Vec3f):  # another type authored over ours: USD composes it anyway
            yield Finding("SizeNotFloat3", f"{S.ATTR_SIZE} holds a {type(size).__name__}, not a float3", prim.GetPath())
        elif not all(math.isfinite(v) and v > 0 for v in size):
            yield Finding(
                "NonPositiveSize",
                f"{S.ATTR_SIZE} is {tuple(round(v, 6) for v in size)}; every component must be finite and > 0",
                prim.GetPath(),
            )


class VariantSelectionExistsRule(Rule):
    name = "bb:variantSelectionExists"
    description = (
        "Every variant selection on a component names a variant its set has: USD composes "
        "an unknown selection as no variant at all, so the component silently loses its "
        "geometry or material."
    )
    schema_types = (S.COMPONENT_TFTYPE,)

    def check_prim(self, prim, run):
        variant_sets = prim.GetVariantSets()
        for set_name in variant_sets.GetNames():
            variant_set = variant_sets.GetVariantSet(set_name)
            selection = variant_set.GetVariantSelection()
            if selection and selection not in variant_set.GetVariantNames():
                yield Finding(
                    "UnknownVariant",
                    f"selects {set_name} variant '{selection}', which it does not "
                    f"have (it has {', '.join(variant_set.GetVariantNames())})",
                    prim.GetPath(),
                )


class PayloadResolvesRule(Rule):
    name = "bb:payloadResolves"
    description = (
        "Every payload arc of every `style` variant (selected or not) resolves to a layer "
        "that opens and has a default prim (or names an existing prim); the selected "
        "variant composes at least one Mesh."
    )
    schema_types = (S.COMPONENT_TFTYPE,)

    def check_prim(self, prim, run):
        if not prim.GetVariantSets().HasVariantSet(STYLE_SET):
            yield Finding("NoStyleSet", f"has no `{STYLE_SET}` variant set", prim.GetPath())
            return
        selected = prim.GetVariantSets().GetVariantSelection(STYLE_SET)
        selected_ok = True
        for variant, payloads in sorted(style_payloads(prim, run).items()):
            if not payloads:
                yield Finding("NoPayload", f"{STYLE_SET} variant '{variant}' authors no payload", prim.GetPath())
                selected_ok &= variant != selected
            for item in payloads:
                if not is_baked(item, run):
                    advice = "run `bb-usd rebuild`" if variant == selected else "select it, then run `bb-usd rebuild`"
                    yield Finding(
                        "NotBaked",
                        f"{STYLE_SET} variant '{variant}' is not baked (built with --no-bake): {advice}",
                        prim.GetPath(),
                        severity="error" if variant == selected else "warning",
                    )
                    selected_ok &= variant != selected
                    continue
                problem = self._problem(item, run)
                if problem:
                    yield Finding(
                        "Unresolved",
                        f"{STYLE_SET} variant '{variant}': payload "
                        f"@{item.payload.assetPath}@ on <{item.geom_path}> {problem}",
                        prim.GetPath(),
                    )
                    selected_ok &= variant != selected
        geom = prim.GetChild(GEOM_PRIM)
        if selected_ok and geom and geom.HasAuthoredPayloads():
            if not any(p.IsA(UsdGeom.Mesh) for p in Usd.PrimRange(geom)):
                yield Finding(
                    "NoMesh",
                    f"selected {STYLE_SET} '{selected}' composes no Mesh under <{geom.GetPath()}>",
                    prim.GetPath(),
                )

    @staticmethod
    def _problem(item: StylePayload, run: RunContext) -> str | None:
        if not item.payload.assetPath:
            return None  # an internal payload: composition reports a bad prim path
        layer, why = run.open(item.asset_path)
        if layer is None:
            return why
        prim_path = item.payload.primPath
        if prim_path.isEmpty:
            if not layer.defaultPrim:
                return "opens but has no defaultPrim"
            prim_path = Sdf.Path.absoluteRootPath.AppendChild(layer.defaultPrim)
        if not layer.GetPrimAtPath(prim_path):
            return f"opens but has no prim <{prim_path}>"
        return None


class ModelHierarchyRule(Rule):
    name = "bb:modelHierarchy"
    description = (
        "/Building is an assembly; every BBComponent is a group and its Geom a component; "
        "every model's parent is a group or assembly; payloads sit only on component "
        "roots and never below another payload."
    )
    on_stage = True

    def check_stage(self, stage: Usd.Stage, run: RunContext) -> Iterator[Finding]:
        building = stage.GetPrimAtPath(f"/{ROOT_PRIM}")
        if not building:
            yield Finding("NoBuilding", f"the stage has no /{ROOT_PRIM} prim")
            return
        if not building.IsA(S.BUILDING_TYPE):
            yield Finding(
                "NotBuilding",
                f"/{ROOT_PRIM} is a {building.GetTypeName() or 'typeless prim'}, not a {S.BUILDING_TYPE}",
                building.GetPath(),
            )
        if prim_kind(building) != Kind.Tokens.assembly:
            yield Finding("WrongKind", f"kind is '{prim_kind(building)}', expected assembly", building.GetPath())
        payload_roots: set[Sdf.Path] = set()
        for prim in stage.Traverse():
            yield from self._check(prim, payload_roots)

    @staticmethod
    def _check(prim: Usd.Prim, payload_roots: set[Sdf.Path]) -> Iterator[Finding]:
        kind, path, parent = prim_kind(prim), prim.GetPath(), prim.GetParent()
        if is_component(prim):
            if kind != Kind.Tokens.group:
                yield Finding("WrongKind", f"{S.COMPONENT_TYPE} kind is '{kind}', expected group", path)
            if not prim.GetChild(GEOM_PRIM):
                yield Finding("NoGeom", f"{S.COMPONENT_TYPE} has no {GEOM_PRIM} child", path)
        elif prim.GetName() == GEOM_PRIM and is_component(parent) and kind != Kind.Tokens.component:
            yield Finding("WrongKind", f"{GEOM_PRIM} kind is '{kind}', expected component", path)
        if (
            kind
            and Kind.Registry.IsA(kind, Kind.Tokens.model)
            and not parent.IsPseudoRoot()
            and not Kind.Registry.IsA(prim_kind(parent), Kind.Tokens.group)
        ):
            yield Finding(
                "BrokenChain",
                f"a {kind} under <{parent.GetPath()}> of kind '{prim_kind(parent)}': "
                "a model's parent must be a group or assembly",
                path,
            )
        if prim.HasAuthoredPayloads():
            if kind != Kind.Tokens.component:
                yield Finding(
                    "PayloadNotOnComponent",
                    f"payload on a prim of kind '{kind}': payloads belong on component roots",
                    path,
                )
            outer = next((a for a in path.GetParentPath().GetAncestorsRange() if a in payload_roots), None)
            if outer is not None:
                yield Finding("NestedPayload", f"payload nested below the payload on <{outer}>", path)
            payload_roots.add(path)


class SemanticsLabelRule(Rule):
    name = "bb:semanticsLabel"
    description = f"Every BBComponent has SemanticsLabelsAPI:{SEMANTIC_TAXONOMY} whose labels include its bb:category."
    schema_types = (S.COMPONENT_TFTYPE,)

    def check_prim(self, prim, run):
        category = component_category(prim)
        if category is None:
            yield Finding("NoCategory", f"{S.ATTR_CATEGORY} has no value", prim.GetPath())
            return
        if f"SemanticsLabelsAPI:{SEMANTIC_TAXONOMY}" not in prim.GetAppliedSchemas():
            yield Finding("NoLabels", f"no SemanticsLabelsAPI:{SEMANTIC_TAXONOMY} applied", prim.GetPath())
            return
        labels = UsdSemantics.LabelsAPI(prim, SEMANTIC_TAXONOMY).GetLabelsAttr().Get() or []
        if category not in labels:
            yield Finding(
                "LabelMismatch",
                f"semantics labels {list(labels)} do not include its {S.ATTR_CATEGORY} '{category}'",
                prim.GetPath(),
            )


class ExtentsHintRule(Rule):
    name = "bb:extentsHint"
    description = (
        "Every group and component model prim has a valid authored extentsHint: one range per purpose, "
        "each finite and ordered or UsdGeom's empty range, at least one of them not empty."
    )

    def check_prim(self, prim, run):
        kind = prim_kind(prim)
        if (
            not kind
            or Kind.Registry.IsA(kind, Kind.Tokens.assembly)
            or not (Kind.Registry.IsA(kind, Kind.Tokens.group) or Kind.Registry.IsA(kind, Kind.Tokens.component))
        ):
            return
        attr = UsdGeom.ModelAPI(prim).GetExtentsHintAttr()
        hint = attr.Get() if attr and attr.HasAuthoredValue() else None
        if hint is None:
            yield Finding("NoExtentsHint", f"{kind} model has no extentsHint", prim.GetPath())
        elif (
            len(hint) < 2
            or len(hint) % 2
            or len(hint) > 8
            or any(not _empty(a, b) and not _ordered(a, b) for a, b in zip(hint[0::2], hint[1::2]))
            or all(_empty(a, b) for a, b in zip(hint[0::2], hint[1::2]))
        ):
            yield Finding(
                "BadExtentsHint", f"extentsHint {[tuple(v) for v in hint]} is not a valid range", prim.GetPath()
            )


def _empty(lo, hi) -> bool:
    """UsdGeom's empty range (its minimum above its maximum on every axis): a purpose with nothing."""
    return all(a > b for a, b in zip(lo, hi))


def _ordered(lo, hi) -> bool:
    return all(math.isfinite(a) and math.isfinite(b) and a <= b for a, b in zip(lo, hi))


class StageMetadataRule(Rule):
    name = "bb:stageMetadata"
    description = (
        "Every layer of the root layer stack and every payload layer (of every style "
        "variant) sets metersPerUnit = 1, upAxis = Z and defaultPrim; the root layer and "
        "every layer that defines BBBuilding/BBComponent prims carry fallbackPrimTypes."
    )
    on_stage = True

    def check_stage(self, stage: Usd.Stage, run: RunContext) -> Iterator[Finding]:
        stack = list(stage.GetLayerStack(includeSessionLayers=False))
        session = {layer.identifier for layer in stage.GetLayerStack(includeSessionLayers=True)} - {
            layer.identifier for layer in stack
        }
        checked: set[str] = set()
        for layer in stack:
            checked.add(layer.identifier)
            yield from self._metadata(layer)
            needs = set(S.FALLBACK_PRIM_TYPES) if layer == stage.GetRootLayer() else self._bb_types(layer, run)
            yield from self._fallbacks(layer, needs)
        payload_layers = [
            layer
            for layer in stage.GetUsedLayers()
            if layer.identifier not in checked and layer.identifier not in session
        ]
        for prim in components_of(stage):
            for payloads in style_payloads(prim, run).values():
                for item in payloads:
                    if item.payload.assetPath:
                        layer, _ = run.open(item.asset_path)  # unresolvable: bb:payloadResolves
                        if layer is not None:
                            payload_layers.append(layer)
        for layer in payload_layers:
            if layer.identifier not in checked:
                checked.add(layer.identifier)
                yield from self._metadata(layer)

    @staticmethod
    def _metadata(layer: Sdf.Layer) -> Iterator[Finding]:
        info = layer.pseudoRoot
        mpu = info.GetInfo(UsdGeom.Tokens.metersPerUnit) if info.HasInfo(UsdGeom.Tokens.metersPerUnit) else None
        if mpu != 1.0:
            yield Finding(
                "MetersPerUnit",
                f"metersPerUnit is {mpu if mpu is not None else 'not authored'}, expected 1",
                layer=layer,
            )
        up = info.GetInfo(UsdGeom.Tokens.upAxis) if info.HasInfo(UsdGeom.Tokens.upAxis) else None
        if up != UsdGeom.Tokens.z:
            yield Finding(
                "UpAxis", f"upAxis is {repr(str(up)) if up is not None else 'not authored'}, expected 'Z'", layer=layer
            )
        if not layer.defaultPrim:
            yield Finding("DefaultPrim", "no defaultPrim", layer=layer)

    @staticmethod
    def _bb_types(layer: Sdf.Layer, run: RunContext) -> set[str]:
        """The bb-usd prim types `layer` defines prims of (memoised for the run)."""
        return run.memoised(("bb types", layer.identifier), lambda: StageMetadataRule._find_bb_types(layer))

    @staticmethod
    def _find_bb_types(layer: Sdf.Layer) -> set[str]:
        used: set[str] = set()

        def visit(path: Sdf.Path) -> None:
            if path.IsPrimPath():
                spec = layer.GetPrimAtPath(path)
                if spec is not None and spec.typeName in S.FALLBACK_PRIM_TYPES:
                    used.add(spec.typeName)

        layer.Traverse(Sdf.Path.absoluteRootPath, visit)
        return used

    @staticmethod
    def _fallbacks(layer: Sdf.Layer, needs: set[str]) -> Iterator[Finding]:
        key = Usd.Tokens.fallbackPrimTypes
        written = dict(layer.pseudoRoot.GetInfo(key)) if layer.pseudoRoot.HasInfo(key) else {}
        for type_name in sorted(needs):
            got = list(written.get(type_name, []))
            if got != S.FALLBACK_PRIM_TYPES[type_name]:
                yield Finding(
                    "FallbackPrimTypes",
                    f"fallbackPrimTypes for {type_name} is {got or 'missing'}, "
                    f"expected {S.FALLBACK_PRIM_TYPES[type_name]}",
                    layer=layer,
                )


class MaterialBoundRule(Rule):
    name = "bb:materialBound"
    description = "Every Mesh has a bound material (UsdShade ComputeBoundMaterial, all purposes)."
    schema_types = ("UsdGeomMesh",)

    def check_prim(self, prim, run):
        material, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
        if not material:
            yield Finding("Unbound", "Mesh has no bound material", prim.GetPath())


RULES: tuple[Rule, ...] = (
    OpeningAttachedRule(),
    AttachmentTargetRule(),
    PositiveSizeRule(),
    VariantSelectionExistsRule(),
    PayloadResolvesRule(),
    ModelHierarchyRule(),
    SemanticsLabelRule(),
    ExtentsHintRule(),
    StageMetadataRule(),
    MaterialBoundRule(),
)
RULE_NAMES: tuple[str, ...] = tuple(rule.name for rule in RULES)
