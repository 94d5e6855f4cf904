"""Applies edit sets to a building's edits.usda, undoes them, and rebuilds what they changed.

Each edit set is validated against the composed stage before anything is written: a missing or
removed component, a variant that does not exist, an opening that would leave its wall, all
stop it with one line and no file touched. Then, in this order:

1. the geometry of every component whose inputs changed is rebuilt (`rebuild_changed`); each
   payload records the inputs hash it was built from, so staleness is read off the files and
   a rebuild never writes a layer;
2. the edits layer's state before the set is kept in `.bb-usd/edits/NNNN.usda`, with the set
   itself and the hash of the layer after it in `NNNN.json`;
3. the new edits.usda replaces the old one by rename, so a crash leaves the old layer intact.

`undo_last_edit_set` puts the kept layer back (refusing when another tool changed edits.usda
since, which undo would throw away) and rebuilds again. Only edits.usda, the payloads of
changed components and the history are ever written; layout.usda and styles.usda never are.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom

from bb_usd.assets.library import load_library
from bb_usd.assets.templates import templates
from bb_usd.edit_ops import Add, EditSet, Move, Remove, Resize, Restyle, SetVariant
from bb_usd.errors import InputError
from bb_usd.files import replacing, write_atomically
from bb_usd.layout import OPENINGS, Attachment, Box, Component, Face, RuleLayout, Style, component_id
from bb_usd.pcg.build import PCG_VERSION, ComponentGeometry, all_inputs, build_geometry, geometry_path, inputs_hash
from bb_usd.pcg.payload import GEOM_PRIM, payload_header, payload_inputs_hash
from bb_usd.rules import ATTACH_TARGETS, GRID_M, face_uv, overlap_volume, wall_normal_axis
from bb_usd.usd import schemas as S
from bb_usd.usd.classes import choices_path, class_path
from bb_usd.usd.lock import serialised
from bb_usd.usd.purposes import PROXY_PRIM, extents_hint, set_proxy_box
from bb_usd.usd.read_stage import Building, all_component_names, open_building
from bb_usd.usd.stage import EDITS_FILE, MATERIAL_SET, ROOT_FILE, STYLE_SET, define_component, subtree_extent
from bb_usd.vectors import vec3

HISTORY_DIR = Path(".bb-usd") / "edits"
EDIT_SOURCE = S.STYLE_SOURCE_USER


@dataclass
class EditResult:
    applied: list[str] = field(default_factory=list)  # one line per operation
    rebuilt: list[str] = field(default_factory=list)  # component ids whose geometry was rebuilt


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _box(comp: Component) -> Box:
    return Box(category=comp.category, center=comp.center_m, size=comp.size_m)


def _check_on_wall(box: Box, wall: Component, where: str, siblings: list[Component]) -> None:
    """An opening must stay within its wall's face and not overlap another opening."""
    along = 1 - wall_normal_axis(_box(wall))
    wall_box = _box(wall)
    for axis, name in ((along, "width"), (2, "height")):
        if box.min[axis] < wall_box.min[axis] - GRID_M or box.max[axis] > wall_box.max[axis] + GRID_M:
            raise InputError(f"{where}: the {box.category} would reach outside {wall.id} ({name})")
    for other in siblings:
        if other.category in OPENINGS and overlap_volume(box, _box(other)) > 0:
            raise InputError(f"{where}: the {box.category} would overlap {other.id}")


def _component(building: Building, component: str, where: str) -> Component:
    if component not in building.paths:
        removed = component in all_component_names(building.stage)
        raise InputError(
            f"{where}: {component} was removed"
            if removed
            else f"{where}: {component} is not a component of {building.folder / ROOT_FILE}"
        )
    return building.layout.component(component)


def _set_variant(building: Building, op: SetVariant, where: str) -> None:
    comp = _component(building, op.target, where)
    template = templates()[comp.category]
    template.check(op.key, op.value, f"{where}: {op.target}.{op.key}")
    if op.key == "style":
        _check_stands_on(building, comp, op.value, f"{where}: {op.target}.style")
    variant_set = _variant_set(op.key)
    prim = building.prim(op.target)
    variants = prim.GetVariantSets().GetVariantSet(variant_set)
    if op.value not in variants.GetVariantNames():
        raise InputError(f"{where}: {op.target} has no {variant_set} variant {op.value!r}")
    _author_choice(prim, op.key, op.value, f"edit: {op.describe()}")


def _restyle(building: Building, op: Restyle, where: str) -> None:
    """One selection on the category's class: every component of it that has no opinion of its
    own follows. Each one must be able to take the value, as a per-component set checks."""
    members = [c for c in building.layout.components if c.category == op.category]
    if not members:
        raise InputError(f"{where}: this building has no {op.category}")
    template = templates()[op.category]
    template.check(op.key, op.value, f"{where}: {op.category}.{op.key}")
    for comp in members:
        if op.key == "style":
            _check_stands_on(building, comp, op.value, f"{where}: {comp.id}.style")
        prim = building.prim(comp.id)
        if class_path(op.category) not in prim.GetInherits().GetAllDirectInherits():
            raise InputError(
                f"{where}: {comp.id} does not inherit {class_path(op.category)} (a building written before "
                f"category classes): regenerate it, or set each {op.category} on its own"
            )
        variants = prim.GetVariantSets().GetVariantSet(_variant_set(op.key))
        if op.value not in variants.GetVariantNames():
            raise InputError(f"{where}: {comp.id} has no {_variant_set(op.key)} variant {op.value!r}")
    _author_choice(building.stage.OverridePrim(class_path(op.category)), op.key, op.value, f"edit: {op.describe()}")


def _check_stands_on(building: Building, comp: Component, style: str, where: str) -> None:
    """A one-line InputError unless `style` stands on the component's host as it is styled now."""
    host = building.layout.component(comp.attachment.target) if comp.attachment else None
    host_style = host.style.family if host and host.style else None
    templates()[comp.category].check_stands_on(style, host.category if host else None, host_style, where)


def _variant_set(key: str) -> str:
    return STYLE_SET if key == "style" else MATERIAL_SET


def _author_choice(prim: Usd.Prim, key: str, value: str, rationale: str) -> None:
    """Select the variant and record it in BBStyleAPI, with the edit as its source."""
    prim.GetVariantSets().SetSelection(_variant_set(key), value)
    prim.ApplyAPI(S.STYLE_API)
    attribute = S.ATTR_STYLE_FAMILY if key == "style" else S.ATTR_STYLE_MATERIAL
    prim.CreateAttribute(attribute, Sdf.ValueTypeNames.String).Set(value)
    prim.CreateAttribute(S.ATTR_STYLE_SOURCE, Sdf.ValueTypeNames.String).Set(EDIT_SOURCE)
    prim.CreateAttribute(S.ATTR_STYLE_RATIONALE, Sdf.ValueTypeNames.String).Set(rationale)


def _author_box(building: Building, comp: Component, centre: np.ndarray, size: np.ndarray, where: str) -> None:
    """Author a component's new box: size, translate (relative to its parent), its proxy box and
    the extents of its Geom and of its subtree."""
    prim = building.prim(comp.id)
    translate = next(
        (op for op in UsdGeom.Xformable(prim).GetOrderedXformOps() if op.GetOpType() == UsdGeom.XformOp.TypeTranslate),
        None,
    )
    if translate is None:  # another tool replaced the transform: moving it would guess
        raise InputError(f"{where}: {comp.id} has no translate op (its transform was authored elsewhere)")
    prim.GetAttribute(S.ATTR_SIZE).Set(Gf.Vec3f(*map(float, size)))
    parent_centre = np.asarray(building.layout.component(comp.parent).center_m) if comp.parent else np.zeros(3)
    translate.Set(Gf.Vec3d(*map(float, centre - parent_centre)))
    own = (-size / 2, size / 2)
    UsdGeom.ModelAPI(prim.GetChild(GEOM_PRIM)).SetExtentsHint(extents_hint(render=own))
    if prim.GetChild(PROXY_PRIM):
        set_proxy_box(prim.GetChild(PROXY_PRIM), *own)
    # The children move with it, so they keep their place relative to its old centre.
    lo, hi, old_centre = *own, np.asarray(comp.center_m)
    for child in building.layout.children(comp.id):
        child_lo, child_hi = subtree_extent(child, building.layout)
        lo, hi = np.minimum(lo, child_lo - old_centre), np.maximum(hi, child_hi - old_centre)
    UsdGeom.ModelAPI(prim).SetExtentsHint(extents_hint(render=(lo, hi), proxy=(lo, hi)))
    if comp.attachment is not None:
        target = building.layout.component(comp.attachment.target)
        uv = face_uv(_box(target), comp.attachment.face, centre)
        prim.GetAttribute(S.ATTR_ATTACHMENT_UV).Set(Gf.Vec2f(*uv))


def _check_box(building: Building, comp: Component, centre: np.ndarray, size: np.ndarray, where: str) -> None:
    if comp.category in OPENINGS and comp.parent:
        wall = building.layout.component(comp.parent)
        box = Box(category=comp.category, center=tuple(centre), size=tuple(size))
        _check_on_wall(box, wall, where, [c for c in building.layout.children(wall.id) if c.id != comp.id])


def _resize(building: Building, op: Resize, where: str) -> None:
    comp = _component(building, op.target, where)
    size = np.where(np.asarray(op.size) > 0, op.size, comp.size_m)
    _check_box(building, comp, np.asarray(comp.center_m), size, where)
    _author_box(building, comp, np.asarray(comp.center_m), size, where)


def _move(building: Building, op: Move, where: str) -> None:
    comp = _component(building, op.target, where)
    centre = np.asarray(comp.center_m) + np.asarray(op.by)
    _check_box(building, comp, centre, np.asarray(comp.size_m), where)
    _author_box(building, comp, centre, np.asarray(comp.size_m), where)


def _remove(building: Building, op: Remove, where: str) -> None:
    _component(building, op.target, where)
    building.prim(op.target).SetActive(False)


def _palette_style(layout: RuleLayout, category: str, wall: Component) -> Style:
    """A new component takes the style its siblings on that wall have, else the building's most
    common one for its category, else the library's pick for its size."""

    def most_common(comps: list[Component]) -> Style | None:
        styles = [(c.style.family, c.style.material) for c in comps if c.style is not None]
        if not styles:
            return None
        family, material = max(sorted(set(styles)), key=styles.count)
        return Style(family=family, material=material, source=EDIT_SOURCE, rationale="edit: matches its siblings")

    same = [c for c in layout.components if c.category == category]
    chosen = most_common([c for c in same if c.parent == wall.id]) or most_common(same)
    if chosen is None:
        template = templates()[category]
        family = template.style_names[0]
        chosen = Style(
            family=family,
            material=template.style_default_material[family],
            source=EDIT_SOURCE,
            rationale="edit: no other component of its category to match",
        )
    return chosen


def _add(building: Building, op: Add, where: str) -> str:
    wall = _component(building, op.on, where)
    allowed = ("wall",) if op.category in OPENINGS else ATTACH_TARGETS.get(op.category, ())
    if wall.category not in allowed:
        raise InputError(
            f"{where}: a {op.category} cannot go on {wall.id}, a {wall.category} "
            f"(it goes on: {', '.join(allowed) or 'nothing'})"
        )
    wall_box = _box(wall)
    normal = wall_normal_axis(wall_box)
    along = 1 - normal
    centre = np.asarray(wall.center_m, dtype=float)
    size = np.asarray(wall.size_m, dtype=float)
    centre[along] = wall_box.min[along] + op.uv[0] * wall.size_m[along]
    centre[2] = wall_box.min[2] + op.uv[1] * wall.size_m[2]
    size[along], size[2] = op.size
    siblings = building.layout.children(wall.id)
    face = next((c.attachment.face for c in siblings if c.attachment is not None), None)
    if face is None:  # no opening to copy from: the face away from the building's centre
        middle = np.mean([c.center_m for c in building.layout.components if c.category == "wall"], axis=0)
        face = cast(Face, ("+" if centre[normal] >= middle[normal] else "-") + "xy"[normal])
    if op.category not in OPENINGS:  # attached outside the face, not in the slab
        sign = 1 if face.startswith("+") else -1
        size[normal] = min(1.5, max(op.size) / 2)
        centre[normal] = wall.center_m[normal] + sign * (wall.size_m[normal] + size[normal]) / 2
    box = Box(category=op.category, center=vec3(np.round(centre, 3)), size=vec3(np.round(size, 3)))
    if op.category in OPENINGS:
        _check_on_wall(box, wall, where, siblings)
    # Ids continue after the highest index in use, removed components included, so a new id never collides.
    index = 1 + max(
        (int(m.group(1)) for name in all_component_names(building.stage) if (m := re.search(r"_(\d+)$", name))),
        default=-1,
    )
    palette = _palette_style(building.layout, op.category, wall)
    new = Component(
        id=component_id(op.category, index),
        category=op.category,
        center_m=box.center,
        size_m=box.size,
        parent=wall.id,
        attachment=Attachment(target=wall.id, face=face, uv=face_uv(wall_box, face, np.asarray(box.center))),
        style=palette,
    )
    layout = building.layout.model_copy(update={"components": [*building.layout.components, new]})
    library = load_library()
    style = library.style(op.category, palette.family)
    new = new.model_copy(update={"subcomponents": list(style.subcomponents)})
    paths = {**building.paths, new.id: building.paths[wall.id].AppendChild(new.id)}
    geometry = ComponentGeometry(
        inputs_hash(all_inputs(layout)[new.id], library),
        PCG_VERSION,
        library.retrieve(new.category, None, new.size_m, "wall").name,
    )
    define_component(building.stage, new, paths[new.id], layout, library, geometry, paths)
    # Its generated choice, like a planner's: a class opinion, now or later, still restyles it.
    choices = building.stage.OverridePrim(choices_path(new.id))
    _author_choice(choices, "style", palette.family, palette.rationale)
    _author_choice(choices, "material", palette.material, palette.rationale)
    return new.id


def _apply(building: Building, op, where: str) -> str:
    if isinstance(op, SetVariant):
        _set_variant(building, op, where)
    elif isinstance(op, Restyle):
        _restyle(building, op, where)
    elif isinstance(op, Resize):
        _resize(building, op, where)
    elif isinstance(op, Move):
        _move(building, op, where)
    elif isinstance(op, Remove):
        _remove(building, op, where)
    else:
        return f"{op.describe()}: {_add(building, op, where)}"
    return op.describe()


def stale_components(folder: Path, layout: RuleLayout) -> list[str]:
    """Components whose selected payload was built from other inputs than the stage now says,
    or one of whose variants' payload files is missing or unreadable (damaged on disk)."""
    stale = []
    library = load_library()
    inputs = all_inputs(layout)
    for comp in layout.components:
        want = inputs_hash(inputs[comp.id], library)
        payload = folder / geometry_path(comp.id, comp.style.family if comp.style else "")
        variants = (folder / geometry_path(comp.id, style.name) for style in library.styles(comp.category))
        if payload_inputs_hash(payload) != want or any(payload_header(path) is None for path in variants):
            stale.append(comp.id)
    return stale


def rebuild_changed(building: Building, *, bake_all: bool = True) -> list[str]:
    """Rebuild the payloads of the components whose inputs changed. No layer is written: each
    payload records the inputs it was built from, so layers stay exactly as their authors left
    them (bb:pcg:inputsHash in layout.usda keeps recording what the generated layout gave)."""
    stale = stale_components(building.folder, building.layout)
    if stale:
        build_geometry(building.folder, building.layout, load_library(), bake_all=bake_all, only=stale)
    return stale


def _history(folder: Path) -> Path:
    return folder / HISTORY_DIR


def _entries(folder: Path) -> list[Path]:
    return sorted(_history(folder).glob("[0-9][0-9][0-9][0-9].json"))


@serialised
def apply_edit_set(folder: Path, edit_set: EditSet, *, bake_all: bool = True) -> EditResult:
    """Validate and apply every operation, rebuild what changed, then write edits.usda."""
    building = open_building(folder)
    building.stage.SetEditTarget(building.edits)
    edits_path = Path(building.edits.realPath)
    before = edits_path.read_bytes()
    try:
        result = EditResult()
        for number, op in enumerate(edit_set.ops, start=1):
            where = f"edit {number} ({op.op})" if len(edit_set.ops) > 1 else op.op
            result.applied.append(_apply(building, op, where))
            building.refresh()
        if any(isinstance(op, Add) for op in edit_set.ops):  # edits.usda now defines a typed prim
            S.author_fallback_prim_types(building.edits)
        result.rebuilt = rebuild_changed(building, bake_all=bake_all)

        with replacing(edits_path) as tmp_layer:  # its rename at the end is the commit point
            if not building.edits.Export(str(tmp_layer)):
                raise InputError(f"{edits_path}: cannot write")
            # The snapshot and the record land before the new layer: undo finds them whenever it is needed.
            history = _history(building.folder)
            history.mkdir(parents=True, exist_ok=True)
            entries = _entries(building.folder)
            stem = f"{int(entries[-1].stem) + 1 if entries else 1:04d}"
            (history / f"{stem}.usda").write_bytes(before)
            record = {
                "edit_set": edit_set.model_dump(mode="json"),
                "applied": result.applied,
                "before_sha256": _sha256(before),
                "after_sha256": _sha256(tmp_layer.read_bytes()),
            }
            write_atomically(history / f"{stem}.json", json.dumps(record, indent=2) + "\n")
    finally:
        # The operations were authored on this process's cached layer. Whatever happened, it must
        # again say what the file says: else the next open here composes opinions never written
        # (a failed set's first operations) or hides a later change of the file (an undo).
        building.edits.Reload(force=True)
    return result


@serialised
def undo_last_edit_set(folder: Path, *, bake_all: bool = True) -> EditResult:
    """Restore edits.usda as it was before the last edit set, then rebuild what that changes."""
    folder = Path(folder)
    entries = _entries(folder)
    if not entries:
        raise InputError(f"{folder}: nothing to undo (no edit sets in {HISTORY_DIR})")
    entry = entries[-1]
    record = json.loads(entry.read_text(encoding="utf-8"))
    edits_path = folder / EDITS_FILE
    current = _sha256(edits_path.read_bytes()) if edits_path.is_file() else None
    snapshot = entry.with_suffix(".usda")
    if current == record["before_sha256"]:  # the set was recorded but never landed
        entry.unlink()
        snapshot.unlink(missing_ok=True)
        return EditResult(applied=[f"dropped an edit set that never landed: {'; '.join(record['applied'])}"])
    if current != record["after_sha256"]:
        raise InputError(
            f"{edits_path}: changed by another tool since the last edit set; undo would "
            f"discard those changes, so nothing was undone"
        )
    with replacing(edits_path) as tmp:
        shutil.copyfile(snapshot, tmp)
    entry.unlink()
    snapshot.unlink()
    building = open_building(folder)
    result = EditResult(applied=[f"undid: {'; '.join(record['applied'])}"])
    result.rebuilt = rebuild_changed(building, bake_all=bake_all)
    _remove_orphan_geometry(building)
    return result


@serialised
def rebuild(folder: Path, *, bake_all: bool = True) -> list[str]:
    """`bb-usd rebuild`: regenerate the payloads that the composed stage no longer matches,
    whoever authored the change."""
    return rebuild_changed(open_building(folder), bake_all=bake_all)


def _remove_orphan_geometry(building: Building) -> None:
    """Payload folders of components no prim names any more (an undone add). A removed
    (inactive) component keeps its payloads, so reactivating it in a DCC still shows it."""
    names = all_component_names(building.stage)
    geometry = building.folder / "geometry"
    for folder in sorted(geometry.iterdir()) if geometry.is_dir() else []:
        if folder.is_dir() and folder.name not in names:
            shutil.rmtree(folder)
