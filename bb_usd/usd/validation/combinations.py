"""The variant combinations of a building that validation visits, and how one is selected (in
the stage's anonymous session layer, so nothing is written to the building's folder)."""

from __future__ import annotations

from dataclasses import dataclass, field

from pxr import Sdf, Usd

from bb_usd.usd.stage import MATERIAL_SET, STYLE_SET
from bb_usd.usd.validation.context import RunContext, component_category, components_of, is_baked, style_payloads

VARIANT_SETS = (STYLE_SET, MATERIAL_SET)
DEFAULT_COMBINATION = "as authored"


# --- variant combinations ---------------------------------------------------------------------


@dataclass(frozen=True)
class Combination:
    label: str
    selections: dict[Sdf.Path, dict[str, str]] = field(default_factory=dict)  # overrides only


def variant_combinations(stage: Usd.Stage, run: RunContext | None = None) -> list[Combination]:
    """The stage as authored, then one combination per (category, variant set, variant) in which
    every component of that category selects the variant; combinations identical to one before
    are dropped. Ordered round-robin over (category, set), so a cap keeps every group's first
    alternatives before anyone's later ones."""
    run = run or RunContext()
    current: dict[Sdf.Path, dict[str, str]] = {}
    offered: dict[tuple[str, str], dict[Sdf.Path, list[str]]] = {}
    for prim in components_of(stage):
        vsets = prim.GetVariantSets()
        for set_name in VARIANT_SETS:
            if not vsets.HasVariantSet(set_name):
                continue
            vset = vsets.GetVariantSet(set_name)
            current.setdefault(prim.GetPath(), {})[set_name] = vset.GetVariantSelection()
            names = vset.GetVariantNames()
            if set_name == STYLE_SET:  # a variant --no-bake left unbuilt has nothing to check yet
                payloads = style_payloads(prim, run)
                names = [n for n in names if all(is_baked(item, run) for item in payloads.get(n, []))]
            offered.setdefault((component_category(prim) or "?", set_name), {})[prim.GetPath()] = names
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


def apply_combination(session: Sdf.Layer, combo: Combination) -> None:
    with Sdf.ChangeBlock():
        for root in list(session.rootPrims):
            del session.rootPrims[root.name]
        for path, selections in combo.selections.items():
            spec = Sdf.CreatePrimInLayer(session, path)
            for set_name, variant in selections.items():
                spec.variantSelections[set_name] = variant
