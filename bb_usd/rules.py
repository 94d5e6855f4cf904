"""Rules: a box layout in metres becomes a RuleLayout (ids, attachments, hierarchy, alignment).

The rules, in order:

1. **Metric scale** (`recover_metres`, for normalised layouts). The first that applies wins:
   `height_m` (the building's total height), then `storeys` (the walls' height is
   `storeys_height_m`: a ground storey and STOREY_HEIGHTS_M's upper ones, per function the
   prompt states), then the median door height (DOOR_HEIGHT_M), then the median window
   height (WINDOW_HEIGHT_M), then DEFAULT_EXTENT_M for the largest extent. Window rows cannot
   set the scale of a normalised layout: they are told apart by a gap in metres.
   Layouts already in metres keep their scale unless `height_m` or `storeys` is given, in which
   case they are rescaled the same way.
   The ground is put at z = 0.
2. **Grid.** Every box corner is snapped to a 1 mm grid, so booleans later see exact
   coordinates.
3. **Attachment.** A door or window attaches to the wall whose slab it overlaps most, on the
   wall's outer face (`outer_sign`: the side with no floor slab just beyond it; over 400 train
   buildings it is right for all 4,592 openings where the roofs tell, the side away from the
   bounding box's centre was wrong for 122 of them, all on L, U and courtyard plans).
   Balconies, awnings and pipes attach to the nearest wall face (a pipe that is a roof vent to
   its roof); railings to the nearest balcony, stair or roof; chimneys to a roof; accessories
   to a roof or a wall.
   "Nearest" means within ATTACH_TOLERANCE_M; between targets equally near and overlapped, the
   wall the component runs along furthest wins. A component that must attach but cannot is
   marked floating and stays free-standing.
4. **Hierarchy.** An attached component's parent is its attachment target, so openings nest
   under their wall and railing -> balcony -> wall nests twice.
5. **Alignment.** Openings under one wall share sill, head and centre lines: values within
   ALIGN_TOLERANCE_M of each other are snapped to their cluster's median.
"""

from __future__ import annotations

import numpy as np

from bb_usd.dataset.measure import measured_storeys
from bb_usd.layout import (
    OPENINGS,
    AddedBox,
    Attachment,
    Box,
    BoxLayout,
    Component,
    DroppedBox,
    Face,
    Generator,
    RuleLayout,
    Verdict,
    component_id,
)
from bb_usd.vectors import vec3

# (ground storey, each upper storey) in metres of wall height, per function, fitted on the train
# split by docs/eval/tuning/metric-scale/fit.py; None (no function stated) is the fit over all.
# A flat 3.0 m a storey recovered 0.87x of the grammar's own scale on val (median; 0.44x at the
# 10th percentile, tall halls), these 1.01x (0.92x to 1.12x from the 10th to 90th).
STOREY_HEIGHTS_M: dict[str | None, tuple[float, float]] = {
    "apartment": (3.76, 2.97),
    "church": (8.44, 0.0),
    "house": (3.58, 2.88),
    "office": (5.11, 3.61),
    "pavilion": (4.07, 3.14),
    "school": (4.53, 3.87),
    "shop": (4.48, 3.02),
    "townhouse": (3.54, 2.99),
    "villa": (3.63, 2.95),
    "warehouse": (7.19, 6.14),
    None: (4.33, 3.03),
}
PLAN_PROBE_M = 0.1  # how far beyond a wall's face `outer_sign` looks for floor
DOOR_HEIGHT_M = 2.23  # the grammar's median door height (train split); 2.1 m recovered 0.93x
# The grammar's median window height (train split). On the val buildings with their doors
# removed it recovers the true scale within 15 % for 74 % of them (doors: 91 %); counting
# window rows at their own implied scale managed 66 % (docs/eval/tuning/metric-scale/doorless.py).
WINDOW_HEIGHT_M = 1.46
DEFAULT_EXTENT_M = 12.0
GRID_M = 0.001
ATTACH_TOLERANCE_M = 0.5
ALIGN_TOLERANCE_M = 0.05

# category -> the categories it may attach to, in order of preference for equal distance.
ATTACH_TARGETS: dict[str, tuple[str, ...]] = {
    "balcony": ("wall",),
    "awning": ("wall",),
    "pipe": ("wall", "roof"),  # downpipes on walls; the grammar's roof vents on roofs
    "railing": ("balcony", "stair", "roof"),
    "chimney": ("roof",),
    "accessory": ("roof", "wall"),
}


# --- Box geometry ------------------------------------------------------------------------------


def _bounds(box: Box) -> tuple[np.ndarray, np.ndarray]:
    return box.min, box.max


def overlap_volume(a: Box, b: Box) -> float:
    (alo, ahi), (blo, bhi) = _bounds(a), _bounds(b)
    return float(np.prod(np.clip(np.minimum(ahi, bhi) - np.maximum(alo, blo), 0.0, None)))


def gap_distance(a: Box, b: Box) -> float:
    """Euclidean distance between two boxes; 0 when they touch or overlap."""
    (alo, ahi), (blo, bhi) = _bounds(a), _bounds(b)
    gap = np.maximum(0.0, np.maximum(alo - bhi, blo - ahi))
    return float(np.linalg.norm(gap))


def wall_normal_axis(wall: Box) -> int:
    """A wall's slab is thin along x (0) or y (1)."""
    return 0 if wall.size[0] <= wall.size[1] else 1


def snap_to_grid(box: Box) -> Box:
    lo = np.round(box.min / GRID_M) * GRID_M
    hi = np.maximum(np.round(box.max / GRID_M) * GRID_M, lo + GRID_M)
    return Box.from_bounds(box.category, np.round(lo, 3), np.round(hi, 3))


# --- Metric scale --------------------------------------------------------------------------------


def _wall_height(boxes: list[Box]) -> float:
    walls = [b for b in boxes if b.category == "wall"] or boxes
    return float(max(b.max[2] for b in walls) - min(b.min[2] for b in walls))


def storeys_height_m(storeys: int, function: str | None = None) -> float:
    """The walls' height of a building of `storeys` storeys and `function` (None: not stated)."""
    ground, upper = STOREY_HEIGHTS_M.get(function, STOREY_HEIGHTS_M[None])
    return ground + upper * (storeys - 1)


def metric_scale(
    unit: BoxLayout, height_m: float | None = None, storeys: int | None = None, function: str | None = None
) -> float:
    """Metres per unit of a normalised layout, by the rule in this module's docstring."""
    boxes = unit.boxes
    if height_m is not None:
        return height_m / float(max(b.max[2] for b in boxes) - min(b.min[2] for b in boxes))
    if storeys is not None:
        return storeys_height_m(storeys, function) / _wall_height(boxes)
    doors = [b.size[2] for b in boxes if b.category == "door"]
    if doors:
        return DOOR_HEIGHT_M / float(np.median(doors))
    windows = [b.size[2] for b in boxes if b.category == "window"]
    if windows:
        return WINDOW_HEIGHT_M / float(np.median(windows))
    return DEFAULT_EXTENT_M


def recover_metres(
    unit: BoxLayout, height_m: float | None = None, storeys: int | None = None, function: str | None = None
) -> list[Box]:
    """Boxes in metres with the ground at z = 0; `function` is the one the prompt states."""
    scale = metric_scale(unit, height_m, storeys, function)
    ground = min(b.min[2] for b in unit.boxes)
    out = []
    for b in unit.boxes:
        c = (np.asarray(b.center) - (0.5, 0.5, ground)) * scale
        out.append(Box(category=b.category, center=vec3(c), size=vec3(v * scale for v in b.size)))
    return out


def rescale_metric(
    boxes: list[Box], height_m: float | None = None, storeys: int | None = None, function: str | None = None
) -> list[Box]:
    """Apply a --height or --storeys override to boxes that are already in metres."""
    if height_m is None and storeys is None:
        return boxes
    return recover_metres(BoxLayout.from_metric(boxes), height_m, storeys, function)


def infer_storeys(boxes: list[Box]) -> int | None:
    """Storeys legible from the boxes, read as the faithfulness metric and the verifier read
    them (`bb_usd.dataset.measure.measured_storeys`); None when nothing shows a storey."""
    return measured_storeys(boxes) or None


# --- Attachment --------------------------------------------------------------------------------


def outer_sign(wall: Box, floors: list[Box], building_centre: np.ndarray) -> int:
    """A wall's outward side along its normal (+1 or -1): the side with no floor slab just beyond
    it (PLAN_PROBE_M out, within the wall's height) where exactly one side has one, so the inner
    walls of a U or a courtyard face their open ground; else the side away from the bounding
    box's centre."""
    axis = wall_normal_axis(wall)
    lo, hi = wall.min, wall.max
    floored = []
    for sign in (1, -1):
        probe = (lo + hi) / 2
        probe[axis] = (hi if sign > 0 else lo)[axis] + sign * PLAN_PROBE_M
        floored.append(
            any(
                np.all(f.min[:2] <= probe[:2])
                and np.all(probe[:2] <= f.max[:2])
                and f.min[2] < hi[2]
                and f.max[2] > lo[2]
                for f in floors
            )
        )
    if floored[0] != floored[1]:
        return -1 if floored[0] else 1
    return 1 if wall.center[axis] >= building_centre[axis] else -1


_FACES: dict[tuple[int, int], Face] = {
    (0, 1): "+x",
    (0, -1): "-x",
    (1, 1): "+y",
    (1, -1): "-y",
    (2, 1): "top",
    (2, -1): "bottom",
}


def _face_name(axis: int, sign: int) -> Face:
    return _FACES[axis, 1 if sign > 0 else -1]


def face_uv(target: Box, face: str, point: np.ndarray) -> tuple[float, float]:
    """Where `point` lies on a face of `target`, as fractions of that face."""
    lo, size = target.min, np.asarray(target.size)
    frac = np.clip((point - lo) / size, 0.0, 1.0)
    if face in ("+x", "-x"):
        return float(frac[1]), float(frac[2])
    if face in ("+y", "-y"):
        return float(frac[0]), float(frac[2])
    return float(frac[0]), float(frac[1])


def _run_along(box: Box, target: Box) -> float:
    """How far `box` runs along wall `target` (0 for another category, or where it runs past)."""
    if target.category != "wall":
        return 0.0
    along = 1 - wall_normal_axis(target)
    (lo, hi), (t_lo, t_hi) = _bounds(box), _bounds(target)
    return max(0.0, float(min(hi[along], t_hi[along]) - max(lo[along], t_lo[along])))


def _nearest_face(target: Box, box: Box) -> Face:
    offset = (np.asarray(box.center) - np.asarray(target.center)) / (np.asarray(target.size) / 2)
    axis = int(np.argmax(np.abs(offset)))
    return _face_name(axis, 1 if offset[axis] >= 0 else -1)


def _attach(
    box: Box, index: int, boxes: list[Box], floors: list[Box], building_centre: np.ndarray
) -> Attachment | None | str:
    """The attachment of box `index`, None when it needs none, or "floating"."""
    centre = np.asarray(box.center)
    if box.category in OPENINGS:
        walls = [(overlap_volume(box, w), -j, j) for j, w in enumerate(boxes) if w.category == "wall"]
        best = max(walls, default=(0.0, 0, -1))
        if best[0] <= 0.0:
            return "floating"
        wall_index = best[2]
        wall = boxes[wall_index]
        face = _face_name(wall_normal_axis(wall), outer_sign(wall, floors, building_centre))
        return Attachment(target=str(wall_index), face=face, uv=face_uv(wall, face, centre))
    if box.category not in ATTACH_TARGETS:
        return None
    preference = ATTACH_TARGETS[box.category]
    # Between targets equally near and overlapped, the wall it runs along furthest carries it: a
    # balcony at a building's corner touches the side wall's end, but hangs on the front. (Volumes
    # are rounded: two boxes that only touch overlap by float noise, 1e-17 m^3.)
    candidates = [
        (gap_distance(box, t), -round(overlap_volume(box, t), 9), -_run_along(box, t), preference.index(t.category), j)
        for j, t in enumerate(boxes)
        if j != index and t.category in preference
    ]
    candidates = [c for c in candidates if c[0] <= ATTACH_TOLERANCE_M]
    if not candidates:
        return "floating"
    target_index = min(candidates)[-1]
    target = boxes[target_index]
    if target.category == "wall":
        axis = wall_normal_axis(target)
        face = _face_name(axis, 1 if centre[axis] >= target.center[axis] else -1)
    else:
        face = _nearest_face(target, box)
    return Attachment(target=str(target_index), face=face, uv=face_uv(target, face, centre))


# --- Alignment ---------------------------------------------------------------------------------


def clusters(items, tolerance: float, key=float) -> list[list]:
    """Group items, sorted by `key`, whose neighbours' keys lie within `tolerance` (single
    linkage)."""
    groups: list[list] = []
    for item in sorted(items, key=key):
        if groups and key(item) - key(groups[-1][-1]) <= tolerance:
            groups[-1].append(item)
        else:
            groups.append([item])
    return groups


def snap_values(values: list[float], tolerance: float, held: frozenset[float] = frozenset()) -> dict[float, float]:
    """value -> its group's shared line (groups: `clusters`): a held value when the group has
    one (a box that must not move), else the group's median, to the millimetre."""
    snapped = {}
    for group in clusters(values, tolerance):
        anchors = [v for v in group if v in held]
        line = anchors[0] if anchors else round(float(np.median(group)), 3)
        snapped.update({v: line for v in group})
    return snapped


def align_siblings(wall: Box, openings: list[Box]) -> list[Box]:
    """Snap the sills, heads and centres (along the wall) of one wall's openings onto shared lines."""
    if len(openings) < 2:
        return openings
    along = 1 - wall_normal_axis(wall)
    sills = snap_values([float(b.min[2]) for b in openings], ALIGN_TOLERANCE_M)
    heads = snap_values([float(b.max[2]) for b in openings], ALIGN_TOLERANCE_M)
    centres = snap_values([float(b.center[along]) for b in openings], ALIGN_TOLERANCE_M)
    out = []
    for b in openings:
        lo, hi = b.min.copy(), b.max.copy()
        lo[2], hi[2] = sills[float(b.min[2])], heads[float(b.max[2])]
        shift = centres[float(b.center[along])] - b.center[along]
        lo[along] += shift
        hi[along] += shift
        if hi[2] - lo[2] <= GRID_M:  # snapping would collapse it: keep the original
            out.append(b)
            continue
        out.append(snap_to_grid(Box.from_bounds(b.category, lo, hi)))
    return out


# --- The rule layout -----------------------------------------------------------------------------


def build_rule_layout(
    boxes: list[Box],
    *,
    prompt: str,
    seed: int | None,
    generator: Generator,
    storeys: int | None = None,
    footprint: str | None = None,
    box_indices: list[int] | None = None,
    dropped: list[DroppedBox] | None = None,
    added: list[AddedBox] | None = None,
    verdict: Verdict | None = None,
) -> RuleLayout:
    """Apply the grid, attachment, hierarchy and alignment rules to boxes in metres.

    `box_indices` are the boxes' indices in the sampled layout, when the attachment step
    (`bb_usd.attachment.settle`) left some out: ids and `box_index` keep them, so that the
    `dropped` and `added` reports name the same boxes. `verdict` is the verifier's, when candidates were
    compared."""
    boxes = [snap_to_grid(b) for b in boxes]
    box_indices = list(range(len(boxes))) if box_indices is None else box_indices
    lo = np.min([b.min for b in boxes], axis=0)
    hi = np.max([b.max for b in boxes], axis=0)
    building_centre = (lo + hi) / 2
    ids = [component_id(b.category, box_indices[i]) for i, b in enumerate(boxes)]
    floors = [b for b in boxes if b.category == "floor"]
    attachments = [_attach(b, i, boxes, floors, building_centre) for i, b in enumerate(boxes)]

    for wall_index, wall in enumerate(boxes):
        if wall.category != "wall":
            continue
        members = [
            (i, a)
            for i, a in enumerate(attachments)
            if isinstance(a, Attachment) and a.target == str(wall_index) and boxes[i].category in OPENINGS
        ]
        for (i, a), aligned in zip(members, align_siblings(wall, [boxes[i] for i, _ in members])):
            boxes[i] = aligned
            attachments[i] = Attachment(
                target=a.target, face=a.face, uv=face_uv(wall, a.face, np.asarray(aligned.center))
            )

    components = []
    for i, (box, attachment) in enumerate(zip(boxes, attachments)):
        floating = attachment == "floating"
        resolved = None
        if isinstance(attachment, Attachment):
            resolved = Attachment(target=ids[int(attachment.target)], face=attachment.face, uv=attachment.uv)
        components.append(
            Component(
                id=ids[i],
                category=box.category,
                center_m=box.center,
                size_m=box.size,
                parent=resolved.target if resolved else None,
                attachment=resolved,
                floating=floating,
                box_index=box_indices[i],
            )
        )
    return RuleLayout(
        prompt=prompt,
        seed=seed,
        scale_m=float(np.max(hi - lo)),
        generator=generator,
        footprint=footprint,
        storeys=storeys if storeys is not None else infer_storeys(boxes),
        components=components,
        dropped=dropped or [],
        added=added or [],
        verdict=verdict,
    )
