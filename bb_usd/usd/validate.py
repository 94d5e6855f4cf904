"""`bb-usd validate`: Pixar's UsdValidation validators plus bb-usd's own, over the variant
combinations of a building that matter (ARCHITECTURE §3, "Validation").

How it works
- bb-usd's rules are UsdValidation validators too. Each rule is a small class with its own name
  and description (in the spirit of OpenUSD's complianceChecker.py); `register_validators()`
  registers each with `UsdValidation.ValidationRegistry().RegisterPrimValidator` /
  `RegisterStageValidator`, with a Python task function and full `ValidatorMetadata` (no
  plugInfo.json is needed for that). Prim rules name their `schemaTypes` by **TfType** name
  (`BBSchemasComponent`, `UsdGeomMesh`), since a `ValidationContext` looks them up with
  `TfType::FindByName`: an alias there (`BBComponent`) silently never runs. Registration
  checks this.
- One `ValidationContext` holds every registered validator (Pixar's and ours) and validates the
  composed stage once per variant combination: the stage as authored first, then, for each
  (category, variant set, variant), the stage where every component of that category selects
  that variant, deduplicated and capped. Selections go into the stage's anonymous session layer,
  so nothing is ever written to the building's folder.
- Error types map onto severities: Error -> "error", Warn -> "warning", Info -> "info" (not
  counted; none of Pixar's validators emits Info on a generated building).
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from pxr import Ar, Gf, Kind, Sdf, Tf, Usd, UsdGeom, UsdSemantics, UsdShade, UsdValidation

from bb_usd.errors import InputError, one_line
from bb_usd.pcg.payload import GEOM_PRIM, is_placeholder
from bb_usd.usd import schemas as S
from bb_usd.usd.geometry_checks import GEOMETRY_RULE_NAMES, check_geometry
from bb_usd.usd.read_stage import composed_layout, open_layer_as_on_disk
from bb_usd.usd.stage import MATERIAL_SET, ROOT_FILE, ROOT_PRIM, SEMANTIC_TAXONOMY, STYLE_SET

OPENING_CATEGORIES = ("door", "window")
WALL_CATEGORY = "wall"
KEYWORD = "BBUsdValidators"
VARIANT_SETS = (STYLE_SET, MATERIAL_SET)
DEFAULT_COMBINATION = "as authored"
GEOMETRY_SECTION_RULE = "bb:geom"

_SEVERITY_OF_TYPE = {
    UsdValidation.ValidationErrorType.Error: "error",
    UsdValidation.ValidationErrorType.Warn: "warning",
    UsdValidation.ValidationErrorType.Info: "info",
}
_TYPE_OF_SEVERITY = {
    "error": UsdValidation.ValidationErrorType.Error,
    "warning": UsdValidation.ValidationErrorType.Warn,
}


# --- findings, and the shared helpers the rules use -------------------------------------------


@dataclass(frozen=True)
class Finding:
    """One problem a rule found: at a prim path of the stage, or in a layer."""

    code: str  # error name, e.g. "NotAttached"
    message: str
    path: Sdf.Path = Sdf.Path.absoluteRootPath
    severity: str = "error"
    layer: Sdf.Layer | None = None  # set for a problem of a layer, not of a composed prim


def _kind(prim: Usd.Prim) -> str:
    return str(Usd.ModelAPI(prim).GetKind() or "")


def _is_component(prim: Usd.Prim) -> bool:
    return bool(prim) and prim.IsA(S.COMPONENT_TYPE)


def _category(prim: Usd.Prim) -> str | None:
    value = prim.GetAttribute(S.ATTR_CATEGORY).Get()
    return str(value) if value else None


def _components(stage: Usd.Stage) -> list[Usd.Prim]:
    return [p for p in stage.Traverse() if _is_component(p)]


class _LayerCache:
    """Payload layers opened during one `validate_building` run, kept alive across combinations
    (the stage only holds the selected variants' layers). `validate_building` fills it before
    validating, on its own thread; the rules, called from the context's worker threads, then
    only look layers up (they never reload one: that would recompose the stage under the other
    validators' feet)."""

    def __init__(self) -> None:
        self._layers: dict[str, tuple[Sdf.Layer | None, str | None]] = {}
        self.memo: dict[tuple, object] = {}  # results that do not depend on variant selections

    def open(self, path: str, reload_stale: bool = False) -> tuple[Sdf.Layer | None, str | None]:
        """(layer, None), or (None, why it cannot be used)."""
        found = self._layers.get(path)
        if found is None:
            found = self._layers[path] = _open_layer(path, reload_stale)
        return found


def _open_layer(path: str, reload_stale: bool = False) -> tuple[Sdf.Layer | None, str | None]:
    resolved = str(Ar.GetResolver().Resolve(path))
    if not resolved:
        return None, "does not resolve (no such file)"
    try:
        layer = open_layer_as_on_disk(resolved) if reload_stale else Sdf.Layer.FindOrOpen(resolved)
    except Tf.ErrorException as exc:
        return None, f"cannot be opened: {one_line(exc)}"
    if layer is None:
        return None, "cannot be opened"
    return layer, None


_active_cache: _LayerCache | None = None


def _layer_cache() -> _LayerCache:
    return _active_cache if _active_cache is not None else _LayerCache()


@dataclass(frozen=True)
class _StylePayload:
    variant: str
    geom_path: Sdf.Path  # namespace path of the prim the payload sits on
    payload: Sdf.Payload
    anchor: Sdf.Layer  # the layer that authored it (relative paths resolve against it)

    @property
    def asset_path(self) -> str:
        return Sdf.ComputeAssetPathRelativeToLayer(self.anchor, self.payload.assetPath)


def _style_payloads(prim: Usd.Prim) -> dict[str, list[_StylePayload]]:
    """Every payload arc authored inside each `style` variant of `prim`, selected or not,
    read from the specs of its prim stack (outside any variant, so the answer is the same for
    every combination of selections: memoised for the run)."""
    key = ("style payloads", prim.GetPath())
    if _active_cache is not None and key in _active_cache.memo:
        return _active_cache.memo[key]
    found = _find_style_payloads(prim)
    if _active_cache is not None:
        _active_cache.memo[key] = found
    return found


def _find_style_payloads(prim: Usd.Prim) -> dict[str, list[_StylePayload]]:
    names = (
        prim.GetVariantSets().GetVariantSet(STYLE_SET).GetVariantNames()
        if prim.GetVariantSets().HasVariantSet(STYLE_SET)
        else []
    )
    found: dict[str, list[_StylePayload]] = {name: [] for name in names}
    for spec in prim.GetPrimStack():
        if spec.path.ContainsPrimVariantSelection() or STYLE_SET not in spec.variantSets:
            continue
        for name, variant in spec.variantSets[STYLE_SET].variants.items():
            _collect_payloads(variant.primSpec, prim.GetPath(), spec.layer, name, found.setdefault(name, []))
    return found


def _collect_payloads(
    spec: Sdf.PrimSpec, path: Sdf.Path, layer: Sdf.Layer, variant: str, out: list[_StylePayload]
) -> None:
    for payload in spec.payloadList.GetAddedOrExplicitItems():
        out.append(_StylePayload(variant, path, payload, layer))
    for child in spec.nameChildren:
        _collect_payloads(child, path.AppendChild(child.name), layer, variant, out)


def _baked(item: _StylePayload) -> bool:
    """False only for the placeholder payload of a variant that --no-bake left unbuilt."""
    if not item.payload.assetPath:
        return True
    layer, _ = _layer_cache().open(item.asset_path) if _active_cache is not None else _open_layer(item.asset_path)
    return layer is None or not is_placeholder(layer)


# --- the rules --------------------------------------------------------------------------------


class Rule:
    """A bb-usd validator. A prim rule runs on each prim of its `schema_types` (TfType names;
    empty: every prim); a stage rule runs once per stage."""

    name: ClassVar[str]
    description: ClassVar[str]
    schema_types: ClassVar[tuple[str, ...]] = ()
    on_stage: ClassVar[bool] = False

    def check_prim(self, prim: Usd.Prim) -> Iterable[Finding]:
        return ()

    def check_stage(self, stage: Usd.Stage) -> Iterable[Finding]:
        return ()


class OpeningAttachedRule(Rule):
    name = "bb:openingAttached"
    description = (
        "Every door and window is attached (BBAttachmentAPI) to a wall BBComponent. A "
        "warning, not an error, where bb:floating is true (a declared quality metric)."
    )
    schema_types = (S.COMPONENT_TFTYPE,)

    def check_prim(self, prim):
        category = _category(prim)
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
            if not _is_component(target):
                continue  # bb:attachmentTarget reports it
            if _category(target) != WALL_CATEGORY:
                yield Finding(
                    "TargetNotWall",
                    f"{category} is not attached to a wall: its target <{target_path}> is a {_category(target)}",
                    prim.GetPath(),
                    severity,
                )


class AttachmentTargetRule(Rule):
    name = "bb:attachmentTarget"
    description = "Every BBAttachmentAPI has exactly one target, an existing BBComponent other than itself."
    schema_types = (S.ATTACHMENT_API_TFTYPE,)

    def check_prim(self, prim):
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
            elif not _is_component(target):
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

    def check_prim(self, prim):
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

    def check_prim(self, prim):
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

    def check_prim(self, prim):
        if not prim.GetVariantSets().HasVariantSet(STYLE_SET):
            yield Finding("NoStyleSet", f"has no `{STYLE_SET}` variant set", prim.GetPath())
            return
        selected = prim.GetVariantSets().GetVariantSelection(STYLE_SET)
        selected_ok = True
        cache = _layer_cache()
        for variant, payloads in sorted(_style_payloads(prim).items()):
            if not payloads:
                yield Finding("NoPayload", f"{STYLE_SET} variant '{variant}' authors no payload", prim.GetPath())
                selected_ok &= variant != selected
            for item in payloads:
                if not _baked(item):
                    advice = "run `bb-usd rebuild`" if variant == selected else "select it, then run `bb-usd rebuild`"
                    yield Finding(
                        "NotBaked",
                        f"{STYLE_SET} variant '{variant}' is not baked (built with --no-bake): {advice}",
                        prim.GetPath(),
                        severity="error" if variant == selected else "warning",
                    )
                    selected_ok &= variant != selected
                    continue
                problem = self._problem(item, cache)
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
    def _problem(item: _StylePayload, cache: _LayerCache) -> str | None:
        if not item.payload.assetPath:
            return None  # an internal payload: composition reports a bad prim path
        layer, why = cache.open(item.asset_path)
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

    def check_stage(self, stage):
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
        if _kind(building) != Kind.Tokens.assembly:
            yield Finding("WrongKind", f"kind is '{_kind(building)}', expected assembly", building.GetPath())
        payload_roots: set[Sdf.Path] = set()
        for prim in stage.Traverse():
            yield from self._check(prim, payload_roots)

    @staticmethod
    def _check(prim: Usd.Prim, payload_roots: set[Sdf.Path]) -> Iterator[Finding]:
        kind, path, parent = _kind(prim), prim.GetPath(), prim.GetParent()
        if _is_component(prim):
            if kind != Kind.Tokens.group:
                yield Finding("WrongKind", f"{S.COMPONENT_TYPE} kind is '{kind}', expected group", path)
            if not prim.GetChild(GEOM_PRIM):
                yield Finding("NoGeom", f"{S.COMPONENT_TYPE} has no {GEOM_PRIM} child", path)
        elif prim.GetName() == GEOM_PRIM and _is_component(parent) and kind != Kind.Tokens.component:
            yield Finding("WrongKind", f"{GEOM_PRIM} kind is '{kind}', expected component", path)
        if (
            kind
            and Kind.Registry.IsA(kind, Kind.Tokens.model)
            and not parent.IsPseudoRoot()
            and not Kind.Registry.IsA(_kind(parent), Kind.Tokens.group)
        ):
            yield Finding(
                "BrokenChain",
                f"a {kind} under <{parent.GetPath()}> of kind '{_kind(parent)}': "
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

    def check_prim(self, prim):
        category = _category(prim)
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
    description = "Every group and component model prim has a valid authored extentsHint."

    def check_prim(self, prim):
        kind = _kind(prim)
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
            or any(
                lo > hi or not math.isfinite(lo) or not math.isfinite(hi)
                for a, b in zip(hint[0::2], hint[1::2])
                for lo, hi in zip(a, b)
            )
        ):
            yield Finding(
                "BadExtentsHint", f"extentsHint {[tuple(v) for v in hint]} is not a valid range", prim.GetPath()
            )


class StageMetadataRule(Rule):
    name = "bb:stageMetadata"
    description = (
        "Every layer of the root layer stack and every payload layer (of every style "
        "variant) sets metersPerUnit = 1, upAxis = Z and defaultPrim; the root layer and "
        "every layer that defines BBBuilding/BBComponent prims carry fallbackPrimTypes."
    )
    on_stage = True

    def check_stage(self, stage):
        stack = list(stage.GetLayerStack(includeSessionLayers=False))
        session = {layer.identifier for layer in stage.GetLayerStack(includeSessionLayers=True)} - {
            layer.identifier for layer in stack
        }
        checked: set[str] = set()
        for layer in stack:
            checked.add(layer.identifier)
            yield from self._metadata(layer)
            needs = set(S.FALLBACK_PRIM_TYPES) if layer == stage.GetRootLayer() else self._bb_types(layer)
            yield from self._fallbacks(layer, needs)
        payload_layers = [
            layer
            for layer in stage.GetUsedLayers()
            if layer.identifier not in checked and layer.identifier not in session
        ]
        cache = _layer_cache()
        for prim in _components(stage):
            for payloads in _style_payloads(prim).values():
                for item in payloads:
                    if item.payload.assetPath:
                        layer, _ = cache.open(item.asset_path)  # unresolvable: bb:payloadResolves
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
    def _bb_types(layer: Sdf.Layer) -> set[str]:
        """The bb-usd prim types `layer` defines prims of (memoised for the run)."""
        key = ("bb types", layer.identifier)
        if _active_cache is not None and key in _active_cache.memo:
            return _active_cache.memo[key]
        used: set[str] = set()

        def visit(path: Sdf.Path) -> None:
            if path.IsPrimPath():
                spec = layer.GetPrimAtPath(path)
                if spec is not None and spec.typeName in S.FALLBACK_PRIM_TYPES:
                    used.add(spec.typeName)

        layer.Traverse(Sdf.Path.absoluteRootPath, visit)
        if _active_cache is not None:
            _active_cache.memo[key] = used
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

    def check_prim(self, prim):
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


# --- registration with UsdValidation ----------------------------------------------------------


def _to_errors(findings: Iterable[Finding], stage: Usd.Stage) -> list[UsdValidation.ValidationError]:
    errors = []
    for f in findings:
        site = (
            UsdValidation.ValidationErrorSite(f.layer, f.path)
            if f.layer is not None
            else UsdValidation.ValidationErrorSite(stage, f.path)
        )
        errors.append(UsdValidation.ValidationError(f.code, _TYPE_OF_SEVERITY[f.severity], [site], f.message))
    return errors


def _prim_task(rule: Rule):
    def task(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange):
        if prim.IsPseudoRoot():
            return []
        return _to_errors(rule.check_prim(prim), prim.GetStage())

    return task


def _stage_task(rule: Rule):
    def task(stage: Usd.Stage, time_range: UsdValidation.ValidationTimeRange):
        return _to_errors(rule.check_stage(stage), stage)

    return task


_register_lock = threading.Lock()


def register_validators() -> list[UsdValidation.Validator]:
    """Register every bb-usd rule with UsdValidation (once per process) and return them."""
    registry = UsdValidation.ValidationRegistry()
    with _register_lock:
        for rule in RULES:
            if registry.HasValidator(rule.name):
                continue
            for type_name in rule.schema_types:
                if not Tf.Type.FindByName(type_name):  # ARCHITECTURE §10: an alias never runs
                    raise RuntimeError(f"{rule.name}: schemaTypes entry {type_name!r} is not a TfType name")
            metadata = UsdValidation.ValidatorMetadata(
                name=rule.name,
                keywords=[KEYWORD],
                doc=rule.description,
                schemaTypes=list(rule.schema_types),
                isTimeDependent=False,
                isSuite=False,
            )
            if rule.on_stage:
                registry.RegisterStageValidator(metadata, _stage_task(rule))
            else:
                registry.RegisterPrimValidator(metadata, _prim_task(rule))
    return [registry.GetOrLoadValidatorByName(name) for name in RULE_NAMES]


def usd_validators() -> list[UsdValidation.Validator]:
    """Every validator the installed USD plugins register (Pixar's), not bb-usd's."""
    return [
        v for v in UsdValidation.ValidationRegistry().GetOrLoadAllValidators() if v.GetMetadata().name not in RULE_NAMES
    ]


# --- variant combinations ---------------------------------------------------------------------


@dataclass(frozen=True)
class Combination:
    label: str
    selections: dict[Sdf.Path, dict[str, str]] = field(default_factory=dict)  # overrides only


def variant_combinations(stage: Usd.Stage) -> list[Combination]:
    """The stage as authored, then one combination per (category, variant set, variant) in which
    every component of that category selects the variant; combinations identical to one before
    are dropped. Ordered round-robin over (category, set), so a cap keeps every group's first
    alternatives before anyone's later ones."""
    current: dict[Sdf.Path, dict[str, str]] = {}
    offered: dict[tuple[str, str], dict[Sdf.Path, list[str]]] = {}
    for prim in _components(stage):
        vsets = prim.GetVariantSets()
        for set_name in VARIANT_SETS:
            if not vsets.HasVariantSet(set_name):
                continue
            vset = vsets.GetVariantSet(set_name)
            current.setdefault(prim.GetPath(), {})[set_name] = vset.GetVariantSelection()
            names = vset.GetVariantNames()
            if set_name == STYLE_SET:  # a variant --no-bake left unbuilt has nothing to check yet
                payloads = _style_payloads(prim)
                names = [n for n in names if all(_baked(item) for item in payloads.get(n, []))]
            offered.setdefault((_category(prim) or "?", set_name), {})[prim.GetPath()] = names
    per_group: list[list[Combination]] = []
    for (category, set_name), by_prim in sorted(offered.items()):
        names = sorted({n for names in by_prim.values() for n in names})
        group = []
        for name in names:
            changes = {
                path: {set_name: name}
                for path, names in by_prim.items()
                if name in names and current[path][set_name] != name
            }
            if changes:
                group.append(Combination(f"{category} {set_name}={name}", changes))
        per_group.append(group)
    combos, seen = [Combination(DEFAULT_COMBINATION)], set()
    for i in range(max((len(g) for g in per_group), default=0)):
        for group in per_group:
            if i < len(group):
                key = frozenset((p, s, v) for p, sel in group[i].selections.items() for s, v in sel.items())
                if key not in seen:
                    seen.add(key)
                    combos.append(group[i])
    return combos


def _apply(session: Sdf.Layer, combo: Combination) -> None:
    with Sdf.ChangeBlock():
        for root in list(session.rootPrims):
            del session.rootPrims[root.name]
        for path, selections in combo.selections.items():
            spec = Sdf.CreatePrimInLayer(session, path)
            for set_name, variant in selections.items():
                spec.variantSelections[set_name] = variant


# --- the report -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Issue:
    severity: str  # "error" | "warning" (| "info", from a validator that emits Info)
    path: str  # prim or property path, or a layer path relative to the building folder
    rule: str  # the validator's name, e.g. bb:openingAttached, usdValidation:CompositionErrorTest
    message: str
    code: str = ""  # the validator's error name
    combination: str | None = None  # the first variant combination it appeared in; None: as authored

    def line(self) -> str:
        where = f" [with {self.combination}]" if self.combination else ""
        return f"{self.severity}  {self.path or '-'}  {self.rule}  {self.message}{where}"


@dataclass
class ValidationReport:
    root: Path
    issues: list[Issue]
    combinations: list[str]  # labels of the combinations validated, in order
    combinations_available: int  # how many there were before the cap
    validators: list[str]  # names of every validator that ran (USD's and bb-usd's)
    seconds: float = 0.0
    payloads_checked: int = 0  # geometry section: payload files whose geometry was checked

    @property
    def error_count(self) -> int:
        return sum(i.severity == "error" for i in self.issues)

    @property
    def warning_count(self) -> int:
        return sum(i.severity == "warning" for i in self.issues)

    @property
    def usd_validators(self) -> list[str]:
        return [name for name in self.validators if name not in RULE_NAMES + GEOMETRY_RULE_NAMES]

    def summary(self) -> str:
        n = len(self.combinations)
        capped = (
            f" (capped: {self.combinations_available - n} more not checked; raise --max-combinations)"
            if self.combinations_available > n
            else ""
        )
        return (
            f"validated {n} variant combination{'s' * (n != 1)} and the geometry of "
            f"{_plural(self.payloads_checked, 'payload file')} of {self.root}: "
            f"{_plural(self.error_count, 'error')}, {_plural(self.warning_count, 'warning')}{capped}"
        )


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'s' * (n != 1)}"


def _site_path(site: UsdValidation.ValidationErrorSite, folder: Path) -> str:
    if site.IsProperty():
        return str(site.GetProperty().GetPath())
    if site.IsPrim():
        return str(site.GetPrim().GetPath())
    layer = site.GetLayer()
    if layer is None:
        return ""
    name = layer.realPath or layer.identifier
    if layer.realPath:
        rel = os.path.relpath(layer.realPath, folder)
        name = rel if not rel.startswith("..") else layer.realPath
    spec = site.GetPrimSpec()
    return f"{name}<{spec.path}>" if spec is not None and spec.path != Sdf.Path.absoluteRootPath else name


def _issue(error: UsdValidation.ValidationError, folder: Path, combination: str | None) -> Issue | None:
    severity = _SEVERITY_OF_TYPE.get(error.GetType())
    if severity is None:  # ValidationErrorType.None_: "no error"
        return None
    validator = error.GetValidator()
    rule = validator.GetMetadata().name if validator is not None else error.GetIdentifier()
    sites = error.GetSites()
    path = _site_path(sites[0], folder) if sites else ""
    return Issue(severity, path, str(rule), " ".join(error.GetMessage().split()), str(error.GetName()), combination)


# --- the entry point --------------------------------------------------------------------------

USD_ERROR_RULE = "usd:error"  # the rule of an issue made from a Tf error USD posted while validating


def _validate_once(
    context: UsdValidation.ValidationContext, validators: list[UsdValidation.Validator], stage: Usd.Stage
) -> tuple[list[UsdValidation.ValidationError], list[tuple[str, str]]]:
    """All validators in one context; if USD raises a Tf error from inside one (say, a validator
    that opens a corrupt layer), rerun them one at a time so the others' findings survive.
    Returns (errors, [(validator name, why it could not run)]). Python exceptions, i.e. bugs in
    bb-usd's rules, are not caught."""
    try:
        return list(context.Validate(stage)), []
    except Tf.ErrorException:
        pass
    errors, failures = [], []
    for validator in validators:
        try:
            errors += UsdValidation.ValidationContext([validator]).Validate(stage)
        except Tf.ErrorException as exc:
            failures.append((str(validator.GetMetadata().name), one_line(exc)))
    return errors, failures


def validate_building(dir: Path | str, max_combinations: int = 32) -> ValidationReport:
    """Validate the building in folder `dir` with Pixar's and bb-usd's validators, over the
    stage as authored and up to `max_combinations - 1` further variant combinations.
    Never writes to the folder. Raises InputError for a missing folder, a missing building.usda
    or one that does not open. Runs are serialised (the rules share one run cache)."""
    with _run_lock:
        return _validate_building(Path(dir), max_combinations)


_run_lock = threading.Lock()


def _validate_building(folder: Path, max_combinations: int) -> ValidationReport:
    global _active_cache
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder")
    root = folder / ROOT_FILE
    if not root.is_file():
        raise InputError(f"{folder}: no {ROOT_FILE} in this folder")
    if max_combinations < 1:
        raise InputError(f"--max-combinations: must be a positive integer, got {max_combinations}")
    start = time.perf_counter()
    ours = register_validators()
    theirs = usd_validators()
    validators = theirs + ours
    context = UsdValidation.ValidationContext(validators)
    root_layer, why = _open_layer(str(root.resolve()), reload_stale=True)
    if root_layer is None:
        raise InputError(f"{root}: {why}")

    found: dict[tuple[str, str, str, str], Issue] = {}

    def add(issue: Issue | None) -> None:
        if issue is not None:
            found.setdefault((issue.severity, issue.path, issue.rule, issue.message), issue)

    # USD also posts each composition problem as a Tf warning or error (once per combination).
    # The validators report them, so warnings are dropped; errors become issues, never lost.
    with Tf.DiagnosticTrap() as trap:
        session = Sdf.Layer.CreateAnonymous("bb-validate-session.usda")
        stage = Usd.Stage.Open(root_layer, session, Usd.Stage.LoadAll)
        for layer in stage.GetUsedLayers():  # layers another caller had open may be stale
            if not layer.anonymous and not layer.dirty:
                layer.Reload()
        combos = variant_combinations(stage)
        checked = combos[:max_combinations]
        cache = _LayerCache()
        for prim in _components(stage):
            for payloads in _style_payloads(prim).values():
                for item in payloads:
                    if item.payload.assetPath:
                        cache.open(item.asset_path, reload_stale=True)
        _active_cache = cache
        try:
            for combo in checked:
                _apply(session, combo)
                label = None if combo.label == DEFAULT_COMBINATION else combo.label
                errors, failures = _validate_once(context, validators, stage)
                for error in errors:
                    add(_issue(error, folder, label))
                for name, message in failures:
                    add(Issue("error", "", name, f"validator could not run: {message}", "Failed", label))
        finally:
            _active_cache = None
            for diagnostic in trap.GetErrors():
                add(
                    Issue(
                        "error",
                        "",
                        USD_ERROR_RULE,
                        " ".join(diagnostic.commentary.split()),
                        str(diagnostic.errorCodeString),
                    )
                )
            trap.Clear()
    payloads_checked = 0
    try:
        layout, _ = composed_layout(stage)
    except (InputError, ValueError, RuntimeError) as exc:
        # A stage that does not compose to a layout (the main section says why) gives PCG nothing
        # to place the payloads against: pydantic and pxr report it as ValueError / RuntimeError.
        why = one_line(exc)
        add(
            Issue(
                "error",
                "",
                GEOMETRY_SECTION_RULE,
                f"geometry not checked: the stage does not compose to a layout ({why})",
                "Geometry",
            )
        )
    else:
        payloads_checked, geometry = check_geometry(folder, layout)
        for finding in geometry:
            add(Issue("error", finding.path, finding.rule, finding.message, "Geometry"))
    order = {"error": 0, "warning": 1, "info": 2}
    issues = sorted(found.values(), key=lambda i: (order[i.severity], i.path, i.rule, i.message))
    return ValidationReport(
        root=root,
        issues=issues,
        combinations=[c.label for c in checked],
        combinations_available=len(combos),
        validators=sorted(v.GetMetadata().name for v in theirs) + list(RULE_NAMES) + list(GEOMETRY_RULE_NAMES),
        seconds=time.perf_counter() - start,
        payloads_checked=payloads_checked,
    )
