"""bb-usd's own validators: each a small `Rule` with its name and description (in the spirit of
OpenUSD's complianceChecker.py), the `Finding`s they yield, and the `RunContext` a run hands
them."""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import ClassVar

from pxr import Ar, Gf, Kind, Sdf, Tf, Usd, UsdGeom, UsdSemantics, UsdShade

from bb_usd.errors import one_line
from bb_usd.pcg.payload import GEOM_PRIM, is_placeholder
from bb_usd.usd import schemas as S
from bb_usd.usd.read_stage import open_layer_as_on_disk
from bb_usd.usd.stage import ROOT_PRIM, SEMANTIC_TAXONOMY, STYLE_SET

OPENING_CATEGORIES = ("door", "window")
WALL_CATEGORY = "wall"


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


class RunContext:
    """What the rules of one `validate_building` run share: the payload layers it opened, kept
    alive across combinations (the stage only holds the selected variants' layers), and results
    that do not depend on variant selections. `validate_building` fills it before validating, on
    its own thread; the rules, called from the context's worker threads, are handed it and only
    look layers up (they never reload one: that would recompose the stage under the other
    validators' feet). A rule run outside `validate_building` gets a fresh, empty one."""

    def __init__(self) -> None:
        self._layers: dict[str, tuple[Sdf.Layer | None, str | None]] = {}
        self._memo: dict[tuple, object] = {}

    def memoised(self, key: tuple, compute):
        """`compute()`, once per run for each `key`."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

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


# The run each stage being validated belongs to, by its session layer: UsdValidation calls a
# task with the prim or stage alone, so this is how a rule is handed its run.
_RUNS: dict[str, RunContext] = {}


def run_of(stage: Usd.Stage) -> RunContext:
    return _RUNS.get(stage.GetSessionLayer().identifier) or RunContext()


@dataclass(frozen=True)
class _StylePayload:
    variant: str
    geom_path: Sdf.Path  # namespace path of the prim the payload sits on
    payload: Sdf.Payload
    anchor: Sdf.Layer  # the layer that authored it (relative paths resolve against it)

    @property
    def asset_path(self) -> str:
        return Sdf.ComputeAssetPathRelativeToLayer(self.anchor, self.payload.assetPath)


def _style_payloads(prim: Usd.Prim, run: RunContext) -> dict[str, list[_StylePayload]]:
    """Every payload arc authored inside each `style` variant of `prim`, selected or not,
    read from the specs of its prim stack (outside any variant, so the answer is the same for
    every combination of selections: memoised for the run)."""
    return run.memoised(("style payloads", prim.GetPath()), lambda: _find_style_payloads(prim))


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


def _baked(item: _StylePayload, run: RunContext) -> bool:
    """False only for the placeholder payload of a variant that --no-bake left unbuilt."""
    if not item.payload.assetPath:
        return True
    layer, _ = run.open(item.asset_path)
    return layer is None or not is_placeholder(layer)


# --- the rules --------------------------------------------------------------------------------


class Rule:
    """A bb-usd validator. A prim rule runs on each prim of its `schema_types` (TfType names;
    empty: every prim); a stage rule runs once per stage."""

    name: ClassVar[str]
    description: ClassVar[str]
    schema_types: ClassVar[tuple[str, ...]] = ()
    on_stage: ClassVar[bool] = False

    def check_prim(self, prim: Usd.Prim, run: RunContext) -> Iterable[Finding]:
        return ()

    def check_stage(self, stage: Usd.Stage, run: RunContext) -> Iterable[Finding]:
        return ()


class OpeningAttachedRule(Rule):
    name = "bb:openingAttached"
    description = (
        "Every door and window is attached (BBAttachmentAPI) to a wall BBComponent. A "
        "warning, not an error, where bb:floating is true (a declared quality metric)."
    )
    schema_types = (S.COMPONENT_TFTYPE,)

    def check_prim(self, prim, run):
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
        for variant, payloads in sorted(_style_payloads(prim, run).items()):
            if not payloads:
                yield Finding("NoPayload", f"{STYLE_SET} variant '{variant}' authors no payload", prim.GetPath())
                selected_ok &= variant != selected
            for item in payloads:
                if not _baked(item, run):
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
    def _problem(item: _StylePayload, run: RunContext) -> str | None:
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

    def check_prim(self, prim, run):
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

    def check_prim(self, prim, run):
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
        for prim in _components(stage):
            for payloads in _style_payloads(prim, run).values():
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
