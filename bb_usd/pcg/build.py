"""Builds every component's geometry payloads for a styled RuleLayout.

By default every style variant of every component is baked, so switching a variant in a DCC
needs no rerun (except on a roof that covers another: the covered roof was trimmed against its
old style, see bb_usd.pcg.placement); `bake_all=False` builds only the variants the stage can
select without edits (the planner's choice and the layout's default) and writes an empty
placeholder for the others, so every payload arc still resolves; selecting one and running a
rebuild builds it.

Each component's inputs hash covers everything its geometry is built from: its
`ComponentInputs` (bb_usd.pcg.placement: frame, size, and a wall's cutters and ceded overlaps,
so a wall rebuilds when its openings change), PCG_VERSION, and the digest of its category's
asset files (so regenerating the library rebuilds what it changes). A component's own style is
not in the hash because every baked variant is built from the same inputs; the one style that
is, a covering roof's, is another component's (see bb_usd.pcg.placement).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from manifold3d import Manifold
from tqdm import tqdm

from bb_usd.assets.library import AssetLibrary, load_library
from bb_usd.layout import Component, RuleLayout, Style
from bb_usd.pcg.parts import PartMesh, build_parts, roof_envelope
from bb_usd.pcg.payload import write_geometry_payload, write_placeholder_payload
from bb_usd.pcg.placement import ComponentInputs, Site, component_inputs

# 11: roofs trimmed by the roofs covering them; 10: a bay in a thin wall; 9: cladding cut back;
# 8: openings set back, arches drawn at size
PCG_VERSION = 11


@dataclass(frozen=True)
class ComponentGeometry:
    """What PCG recorded for a component: its inputs hash, the layout's default style, and the
    bounds (component-local) of every style variant it baked, None when it baked none."""

    inputs_hash: str
    pcg_version: int
    default_style: str
    extent: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None


def geometry_path(component_id: str, style: str) -> str:
    """The payload of one component and style variant, relative to the output folder."""
    return f"geometry/{component_id}/{style}.usdc"


def inputs_hash(inputs: ComponentInputs, library: AssetLibrary) -> str:
    record = {"pcg": PCG_VERSION, "inputs": inputs.to_json(), "assets": library.digest(inputs.category)}
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()[:16]


def layout_default_style(comp: Component, layout: RuleLayout, library: AssetLibrary) -> str:
    """The style the stage selects for a component that nothing else styles (layout.usda's)."""
    return library.retrieve(comp.category, None, comp.size_m, layout.host_category(comp)).name


def all_inputs(layout: RuleLayout) -> dict[str, ComponentInputs]:
    if not layout.components:  # every component removed: a site has no extent to measure
        return {}
    layout = _roofs_styled(layout)
    site = Site.of(layout)
    return {c.id: component_inputs(c, layout, site) for c in layout.components}


def _roofs_styled(layout: RuleLayout) -> RuleLayout:
    """A roof's style is an input of the roofs it covers: one not styled yet (PCG run on a layout
    before planning, as the bench does) counts as the default its stage would select."""
    library = load_library()
    components = []
    for comp in layout.components:
        if comp.category == "roof" and comp.style is None:
            name = layout_default_style(comp, layout, library)
            comp = comp.model_copy(
                update={"style": Style(family=name, material=library.style("roof", name).default_material)}
            )
        components.append(comp)
    return layout.model_copy(update={"components": components})


def covering_envelopes(inputs: ComponentInputs, library: AssetLibrary) -> list[Manifold]:
    """The envelopes of the roofs covering a roof, in its frame: the same for each of its styles."""
    return [roof_envelope(library.style("roof", c.style), c.inputs).translate(c.shift) for c in inputs.covering]


def component_parts(inputs: ComponentInputs, style_name: str, library: AssetLibrary) -> list[PartMesh]:
    """One component's parts in one style, as build_geometry bakes them."""
    return build_parts(library.style(inputs.category, style_name), inputs, covering_envelopes(inputs, library))


def styles_to_bake(comp: Component, default_style: str, library: AssetLibrary, bake_all: bool) -> list[str]:
    if bake_all:
        return [s.name for s in library.styles(comp.category)]
    chosen = [default_style] + ([comp.style.family] if comp.style else [])
    return list(dict.fromkeys(chosen))


def build_geometry(
    out_dir: Path,
    layout: RuleLayout,
    library: AssetLibrary,
    *,
    bake_all: bool = True,
    only: Iterable[str] | None = None,
    progress: bool = False,
) -> dict[str, ComponentGeometry]:
    """Write geometry/<id>/<style>.usdc for the components (all, or those in `only`)."""
    wanted = set(only) if only is not None else None
    inputs = all_inputs(layout)
    records: dict[str, ComponentGeometry] = {}
    for comp in tqdm(layout.components, desc="geometry", unit="component", disable=not progress, leave=False):
        default_style = layout_default_style(comp, layout, library)
        digest = inputs_hash(inputs[comp.id], library)
        if wanted is not None and comp.id not in wanted:
            records[comp.id] = ComponentGeometry(digest, PCG_VERSION, default_style)
            continue
        points = []
        baked = styles_to_bake(comp, default_style, library, bake_all)
        for style in library.styles(comp.category):
            path = out_dir / geometry_path(comp.id, style.name)
            if style.name not in baked and not path.exists():
                write_placeholder_payload(path)
        covers = covering_envelopes(inputs[comp.id], library)  # built once, not once per style
        for style_name in baked:
            parts = build_parts(library.style(comp.category, style_name), inputs[comp.id], covers)
            write_geometry_payload(out_dir / geometry_path(comp.id, style_name), parts, digest)
            points += [p.vertices for p in parts if len(p.vertices)]
        extent = None
        if points:
            stacked = np.concatenate(points)
            extent = (tuple(stacked.min(axis=0).tolist()), tuple(stacked.max(axis=0).tolist()))
        records[comp.id] = ComponentGeometry(digest, PCG_VERSION, default_style, extent)
    return records
