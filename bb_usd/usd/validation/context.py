"""What bb-usd's validators share: the `Finding`s they yield, the `RunContext` a run hands them
(found by a stage's session layer, since UsdValidation calls a task with the prim or stage
alone), the readers of components and of the payloads inside style variants, and the `Rule`
base class each validator in `rules.py` subclasses."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import ClassVar

from pxr import Ar, Sdf, Tf, Usd

from bb_usd.errors import one_line
from bb_usd.pcg.payload import is_placeholder
from bb_usd.usd import schemas as S
from bb_usd.usd.read_stage import open_layer_as_on_disk
from bb_usd.usd.stage import STYLE_SET

OPENING_CATEGORIES = ("door", "window")
WALL_CATEGORY = "wall"


@dataclass(frozen=True)
class Finding:
    """One problem a rule found: at a prim path of the stage, or in a layer."""

    code: str  # error name, e.g. "NotAttached"
    message: str
    path: Sdf.Path = Sdf.Path.absoluteRootPath
    severity: str = "error"
    layer: Sdf.Layer | None = None  # set for a problem of a layer, not of a composed prim


def prim_kind(prim: Usd.Prim) -> str:
    return str(Usd.ModelAPI(prim).GetKind() or "")


def is_component(prim: Usd.Prim) -> bool:
    return bool(prim) and prim.IsA(S.COMPONENT_TYPE)


def component_category(prim: Usd.Prim) -> str | None:
    value = prim.GetAttribute(S.ATTR_CATEGORY).Get()
    return str(value) if value else None


def components_of(stage: Usd.Stage) -> list[Usd.Prim]:
    return [p for p in stage.Traverse() if is_component(p)]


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
            found = self._layers[path] = open_layer(path, reload_stale)
        return found


def open_layer(path: str, reload_stale: bool = False) -> tuple[Sdf.Layer | None, str | None]:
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
RUNS: dict[str, RunContext] = {}


def run_of(stage: Usd.Stage) -> RunContext:
    return RUNS.get(stage.GetSessionLayer().identifier) or RunContext()


@dataclass(frozen=True)
class StylePayload:
    variant: str
    geom_path: Sdf.Path  # namespace path of the prim the payload sits on
    payload: Sdf.Payload
    anchor: Sdf.Layer  # the layer that authored it (relative paths resolve against it)

    @property
    def asset_path(self) -> str:
        return Sdf.ComputeAssetPathRelativeToLayer(self.anchor, self.payload.assetPath)


def style_payloads(prim: Usd.Prim, run: RunContext) -> dict[str, list[StylePayload]]:
    """Every payload arc authored inside each `style` variant of `prim`, selected or not,
    read from the specs of its prim stack (outside any variant, so the answer is the same for
    every combination of selections: memoised for the run)."""
    return run.memoised(("style payloads", prim.GetPath()), lambda: _find_style_payloads(prim))


def _find_style_payloads(prim: Usd.Prim) -> dict[str, list[StylePayload]]:
    names = (
        prim.GetVariantSets().GetVariantSet(STYLE_SET).GetVariantNames()
        if prim.GetVariantSets().HasVariantSet(STYLE_SET)
        else []
    )
    found: dict[str, list[StylePayload]] = {name: [] for name in names}
    for spec in prim.GetPrimStack():
        if spec.path.ContainsPrimVariantSelection() or STYLE_SET not in spec.variantSets:
            continue
        for name, variant in spec.variantSets[STYLE_SET].variants.items():
            _collect_payloads(variant.primSpec, prim.GetPath(), spec.layer, name, found.setdefault(name, []))
    return found


def _collect_payloads(
    spec: Sdf.PrimSpec, path: Sdf.Path, layer: Sdf.Layer, variant: str, out: list[StylePayload]
) -> None:
    for payload in spec.payloadList.GetAddedOrExplicitItems():
        out.append(StylePayload(variant, path, payload, layer))
    for child in spec.nameChildren:
        _collect_payloads(child, path.AppendChild(child.name), layer, variant, out)


def is_baked(item: StylePayload, run: RunContext) -> bool:
    """False only for the placeholder payload of a variant that --no-bake left unbuilt."""
    if not item.payload.assetPath:
        return True
    layer, _ = run.open(item.asset_path)
    return layer is None or not is_placeholder(layer)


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
