"""Structural metrics of box layouts in metres (ARCHITECTURE §8, "Structure").

Per layout (`layout_structure`) and pooled over a set (`set_structure`):

* **Floating rate**, from the rules (`bb_usd.rules.build_rule_layout` and each component's
  `floating` flag), two ways:
  - `floating_openings`: the share of openings (doors, windows) that overlap no wall;
  - `floating_attachable`: the share of all boxes that must attach (openings, plus balconies,
    awnings, pipes, railings, chimneys, accessories: `rules.ATTACH_TARGETS`) that attach
    nowhere within the rules' tolerance.
  Set rates are pooled (floating boxes over all such boxes of the set), so large layouts
  weigh more; layouts without any such box do not count.
* **Non-wall overlap** (`overlap_iou`): the mean 3-D IoU over all unordered pairs of boxes
  where neither box is a wall (openings sit inside walls by design, so wall pairs are left
  out). The set value is the mean over layouts with at least two non-wall boxes. Also
  `overlap_pairs`: the pooled share of those pairs with IoU > OVERLAP_IOU (near-duplicates).
* **Support** (`support`): the share of boxes that rest on the ground or on something. A box is
  supported when its bottom is within SUPPORT_TOLERANCE_M of the ground (the layout's lowest
  box bottom), or when another box comes within SUPPORT_TOLERANCE_M of it (3-D gap) and spans
  its bottom height (other.bottom - tol <= bottom <= other.top + tol): it stands on it, or
  hangs on its side (a window in a wall, an awning on a facade). A box touched only from above
  is not supported. Set value: pooled over boxes.
* **Opening precision** (`opening_precision`), per opening (door or window), pooled over a set:
  - `openings_inside_slab`: the share whose centre lies inside some wall's slab along that
    wall's normal (its thinner horizontal axis) while the opening overlaps the wall's face
    (its length and height extents);
  - `opening_gap_median_m`, `opening_gap_p90_m`: the 3-D gap from each opening to its nearest
    wall, in metres (0 for an opening that touches or overlaps a wall).
* **Walls, roofs, duplicates** (`wall_roof_readings`), per layout, pooled over a set:
  - `wall_ends_meeting`: the share of wall ends (the two end faces along a wall's length) that
    come within CORNER_TOLERANCE_M of another wall, the corners the grammar always closes;
  - `roof_cover`: the share of the walls' plan (the union of the wall boxes' plan rectangles'
    bounding rectangle, rasterised at COVER_CELLS cells a side) that roof boxes cover, mean
    over layouts with walls; `roofs_on_walls`: the share of roof boxes whose bottom lies within
    ROOF_SEAT_TOLERANCE_M of the top of a wall they overlap in plan;
  - `roof_edges_walled`: the share of points along the roofs' plan edges (every EDGE_STEP_M)
    that stand over a wall whose bottom is below the roof's base and whose plan lies within
    EDGE_WALL_REACH_M (a pillar's within EDGE_PILLAR_REACH_M, a colonnade), or lie within
    EDGE_SEAM_M of another roof (the seam between two wings): no open front under a roof.
    The grammar's: 100.0 % over 400 train buildings;
  - `duplicates`: the share of boxes with an earlier box of the same category at IoU > OVERLAP_IOU.
* **Histogram distances** (`histogram_distances`) of a set from the reference set, for the
  per-layout box count (bins of width COUNT_BIN over 0..MAX_SLOTS) and for the pooled category
  frequencies (13 bins): total variation, TV = 1/2 sum |p - q| in [0, 1] (the primary number),
  and Jensen-Shannon divergence with log base 2, also in [0, 1].
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

import numpy as np

from bb_usd.layout import CATEGORIES, MAX_SLOTS, OPENINGS, Box, Generator
from bb_usd.metrics.common import LayoutLike, as_metric_boxes, box_arrays
from bb_usd.rules import ATTACH_TARGETS, build_rule_layout, gap_distance, wall_normal_axis

SUPPORT_TOLERANCE_M = 0.05
CORNER_TOLERANCE_M = 0.05
ROOF_SEAT_TOLERANCE_M = 0.3
COVER_CELLS = 64
EDGE_STEP_M = 0.5
EDGE_WALL_REACH_M = 1.0
EDGE_PILLAR_REACH_M = 2.0
EDGE_SEAM_M = 1.0
OVERLAP_IOU = 0.5
COUNT_BIN = 4
ATTACHABLE = frozenset(OPENINGS) | frozenset(ATTACH_TARGETS)
_GENERATOR = Generator(source="user")


def floating_counts(boxes: Sequence[Box]) -> dict[str, int]:
    """Openings and attachable boxes, and how many of each float (by the rules)."""
    out = {"openings": 0, "floating_openings": 0, "attachable": 0, "floating_attachable": 0}
    if not boxes:
        return out
    rule = build_rule_layout(list(boxes), prompt="", seed=None, generator=_GENERATOR, storeys=1)
    for comp in rule.components:
        if comp.category in OPENINGS:
            out["openings"] += 1
            out["floating_openings"] += int(comp.floating)
        if comp.category in ATTACHABLE:
            out["attachable"] += 1
            out["floating_attachable"] += int(comp.floating)
    return out


def pairwise_iou(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(n, n) 3-D IoU of axis-aligned boxes."""
    inter = np.prod(np.clip(np.minimum(hi[:, None], hi[None]) - np.maximum(lo[:, None], lo[None]), 0, None), -1)
    vol = np.prod(hi - lo, -1)
    union = vol[:, None] + vol[None] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def overlap_stats(boxes: Sequence[Box]) -> tuple[float | None, int, int]:
    """(mean IoU over non-wall pairs or None when < 2 non-wall boxes, pairs, pairs over OVERLAP_IOU)."""
    lo, hi, cats = box_arrays(boxes)
    keep = np.array([c != "wall" for c in cats], dtype=bool)
    n = int(keep.sum())
    if n < 2:
        return None, 0, 0
    iou = pairwise_iou(lo[keep], hi[keep])
    upper = iou[np.triu_indices(n, 1)]
    return float(upper.mean()), int(upper.size), int((upper > OVERLAP_IOU).sum())


def supported_mask(boxes: Sequence[Box], tolerance: float = SUPPORT_TOLERANCE_M) -> np.ndarray:
    """Per box, whether it rests on the ground or on / against another box (see module doc)."""
    lo, hi, _ = box_arrays(boxes)
    n = len(lo)
    if n == 0:
        return np.zeros(0, dtype=bool)
    bottom = lo[:, 2]
    grounded = bottom <= bottom.min() + tolerance
    gap = np.linalg.norm(np.maximum(0.0, np.maximum(lo[:, None] - hi[None], lo[None] - hi[:, None])), axis=-1)
    spans = (lo[None, :, 2] - tolerance <= bottom[:, None]) & (bottom[:, None] <= hi[None, :, 2] + tolerance)
    contact = (gap <= tolerance) & spans
    np.fill_diagonal(contact, False)
    return grounded | contact.any(axis=1)


def box_gaps(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray) -> np.ndarray:
    """(n, m) Euclidean gaps between boxes a and b (0 where they touch or overlap)."""
    apart = np.maximum(0.0, np.maximum(lo_a[:, None] - hi_b[None], lo_b[None] - hi_a[:, None]))
    return np.linalg.norm(apart, axis=-1)


def _normal_axes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Each wall's normal: its thinner horizontal axis (ties go to x, as in the rules)."""
    size = hi - lo
    return np.where(size[:, 1] < size[:, 0], 1, 0)


def opening_precision(boxes: Sequence[Box]) -> dict:
    """Per opening: inside a wall's slab (bool) and the gap to the nearest wall in metres."""
    lo, hi, cats = box_arrays(boxes)
    opening = np.array([c in OPENINGS for c in cats], dtype=bool)
    wall = np.array([c == "wall" for c in cats], dtype=bool)
    n = int(opening.sum())
    if n == 0:
        return {"openings": 0, "inside_slab": 0, "gaps_m": []}
    if not wall.any():
        return {"openings": n, "inside_slab": 0, "gaps_m": []}  # no wall to measure a gap to
    o_lo, o_hi, w_lo, w_hi = lo[opening], hi[opening], lo[wall], hi[wall]
    centre = (o_lo + o_hi) / 2
    normal = _normal_axes(w_lo, w_hi)  # (m,)
    along = 1 - normal  # the wall's length axis
    cols = np.arange(len(w_lo))
    c_n = centre[:, normal]  # (n, m)
    in_thickness = (w_lo[cols, normal][None] <= c_n) & (c_n <= w_hi[cols, normal][None])
    overlaps_face = (
        np.minimum(o_hi[:, along], w_hi[cols, along][None]) > np.maximum(o_lo[:, along], w_lo[cols, along][None])
    ) & (np.minimum(o_hi[:, 2:3], w_hi[None, :, 2]) > np.maximum(o_lo[:, 2:3], w_lo[None, :, 2]))
    inside = (in_thickness & overlaps_face).any(axis=1)
    gaps = box_gaps(o_lo, o_hi, w_lo, w_hi).min(axis=1)
    return {"openings": n, "inside_slab": int(inside.sum()), "gaps_m": [float(g) for g in gaps]}


def _plan_cover(target_lo: np.ndarray, target_hi: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """The share of the plan rectangle target_lo..target_hi (2,) covered by rectangles lo..hi (k, 2)."""
    axes = [
        np.linspace(target_lo[i], target_hi[i], COVER_CELLS, endpoint=False)
        + (target_hi[i] - target_lo[i]) / (2 * COVER_CELLS)
        for i in range(2)
    ]
    x, y = np.meshgrid(*axes, indexing="ij")
    covered = np.zeros(x.shape, dtype=bool)
    for a, b in zip(lo, hi):
        covered |= (a[0] <= x) & (x <= b[0]) & (a[1] <= y) & (y <= b[1])
    return float(covered.mean())


def _edge_points(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Points every EDGE_STEP_M along the edges of the plan rectangle lo..hi (2,)."""
    points = []
    for axis in (0, 1):
        ts = np.arange(lo[1 - axis], hi[1 - axis] + 1e-9, EDGE_STEP_M)
        for edge in (lo[axis], hi[axis]):
            side = np.empty((len(ts), 2))
            side[:, axis], side[:, 1 - axis] = edge, ts
            points.append(side)
    return np.concatenate(points)


def _roof_edges(lo: np.ndarray, hi: np.ndarray, cats: np.ndarray) -> tuple[int, int]:
    """(edge points, those walled) over the layout's roofs (see `roof_edges_walled`)."""
    roofs = np.flatnonzero(cats == "roof")
    reach = np.where(cats == "wall", EDGE_WALL_REACH_M, np.where(cats == "pillar", EDGE_PILLAR_REACH_M, np.nan))
    total = walled = 0
    for r in roofs:
        points = _edge_points(lo[r, :2], hi[r, :2])
        others = roofs[roofs != r]
        seam = (
            (
                (points[:, None] >= lo[None, others, :2] - EDGE_SEAM_M)
                & (points[:, None] <= hi[None, others, :2] + EDGE_SEAM_M)
            )
            .all(-1)
            .any(-1)
        )
        points = points[~seam]
        carriers = np.flatnonzero(~np.isnan(reach) & (lo[:, 2] < lo[r, 2]))
        grow = reach[carriers, None]
        inside = (
            (
                (points[:, None] >= lo[None, carriers, :2] - grow[None])
                & (points[:, None] <= hi[None, carriers, :2] + grow[None])
            )
            .all(-1)
            .any(-1)
        )
        total += len(points)
        walled += int(inside.sum())
    return total, walled


def wall_roof_readings(boxes: Sequence[Box]) -> dict:
    """Wall ends that meet another wall, roof cover and seating, and same-category duplicates."""
    lo, hi, cats = box_arrays(boxes)
    cats_arr = np.array(cats)
    wall_idx = np.flatnonzero(cats_arr == "wall") if len(cats) else np.zeros(0, dtype=int)
    roof_idx = np.flatnonzero(cats_arr == "roof") if len(cats) else np.zeros(0, dtype=int)
    out: dict[str, Any] = {
        "wall_ends": 0,
        "wall_ends_met": 0,
        "roof_cover": None,
        "roofs": len(roof_idx),
        "roofs_on_walls": 0,
        "duplicates": 0,
        "roof_edge_points": 0,
        "roof_edge_points_walled": 0,
    }
    if len(roof_idx):
        out["roof_edge_points"], out["roof_edge_points_walled"] = _roof_edges(lo, hi, cats_arr)
    if len(wall_idx):
        w_lo, w_hi = lo[wall_idx], hi[wall_idx]
        along = 1 - _normal_axes(w_lo, w_hi)
        for end in (0, 1):
            e_lo, e_hi = w_lo.copy(), w_hi.copy()
            rows = np.arange(len(wall_idx))
            face = np.where(end == 0, w_lo[rows, along], w_hi[rows, along])
            e_lo[rows, along], e_hi[rows, along] = face, face
            gap = box_gaps(e_lo, e_hi, w_lo, w_hi)
            np.fill_diagonal(gap, np.inf)
            out["wall_ends"] += len(wall_idx)
            out["wall_ends_met"] += int((gap.min(axis=1) <= CORNER_TOLERANCE_M).sum()) if len(wall_idx) > 1 else 0
        plan_lo, plan_hi = w_lo[:, :2].min(axis=0), w_hi[:, :2].max(axis=0)
        if np.all(plan_hi > plan_lo):
            out["roof_cover"] = (
                _plan_cover(plan_lo, plan_hi, lo[roof_idx, :2], hi[roof_idx, :2]) if len(roof_idx) else 0.0
            )
        for r in roof_idx:
            in_plan = (np.minimum(hi[r, :2], w_hi[:, :2]) > np.maximum(lo[r, :2], w_lo[:, :2])).all(axis=1)
            seated = np.abs(lo[r, 2] - w_hi[:, 2]) <= ROOF_SEAT_TOLERANCE_M
            out["roofs_on_walls"] += int((in_plan & seated).any())
    if len(cats) > 1:
        iou = pairwise_iou(lo, hi)
        same = cats_arr[:, None] == cats_arr[None]
        earlier = np.tril(np.ones((len(cats), len(cats)), dtype=bool), -1)
        out["duplicates"] = int(((iou > OVERLAP_IOU) & same & earlier).any(axis=1).sum())
    return out


def layout_structure(layout: LayoutLike) -> dict:
    """The structural readings of one layout in metres (counts, so sets can pool them)."""
    boxes = as_metric_boxes(layout)
    mean_iou, pairs, over = overlap_stats(boxes)
    support = supported_mask(boxes)
    precision = opening_precision(boxes)
    return {
        "boxes": len(boxes),
        **floating_counts(boxes),
        "overlap_iou": mean_iou,
        "overlap_pairs": pairs,
        "overlap_pairs_over": over,
        "supported": int(support.sum()),
        "openings_inside_slab": precision["inside_slab"],
        "opening_gaps_m": precision["gaps_m"],
        **wall_roof_readings(boxes),
    }


def _rate(num: int, den: int) -> float | None:
    return num / den if den else None


def set_structure(layouts: Sequence[LayoutLike]) -> dict:
    """Pooled structural metrics of a set of layouts (see the module docstring)."""
    per = [layout_structure(layout) for layout in layouts]
    total = lambda key: sum(p[key] for p in per)  # noqa: E731
    ious = [p["overlap_iou"] for p in per if p["overlap_iou"] is not None]
    gaps = np.array([g for p in per for g in p["opening_gaps_m"]], dtype=np.float64)
    covers = [p["roof_cover"] for p in per if p["roof_cover"] is not None]
    return {
        "layouts": len(per),
        "empty_layouts": sum(1 for p in per if p["boxes"] == 0),
        "mean_boxes": total("boxes") / len(per) if per else None,
        "floating_openings": _rate(total("floating_openings"), total("openings")),
        "floating_attachable": _rate(total("floating_attachable"), total("attachable")),
        "overlap_iou": float(np.mean(ious)) if ious else None,
        "overlap_pairs": _rate(total("overlap_pairs_over"), total("overlap_pairs")),
        "support": _rate(total("supported"), total("boxes")),
        "openings_inside_slab": _rate(total("openings_inside_slab"), total("openings")),
        "opening_gap_median_m": float(np.median(gaps)) if gaps.size else None,
        "opening_gap_p90_m": float(np.percentile(gaps, 90)) if gaps.size else None,
        "wall_ends_meeting": _rate(total("wall_ends_met"), total("wall_ends")),
        "roof_cover": float(np.mean(covers)) if covers else None,
        "roof_edges_walled": _rate(total("roof_edge_points_walled"), total("roof_edge_points")),
        "roofs_on_walls": _rate(total("roofs_on_walls"), total("roofs")),
        "duplicates": _rate(total("duplicates"), total("boxes")),
    }


# --- Histograms ----------------------------------------------------------------------------------


def count_histogram(layouts: Sequence[LayoutLike]) -> np.ndarray:
    """Box counts per layout in bins of COUNT_BIN over 0..MAX_SLOTS (last bin open), normalised."""
    n_bins = MAX_SLOTS // COUNT_BIN + 1
    hist = np.zeros(n_bins)
    for layout in layouts:
        hist[min(len(as_metric_boxes(layout)) // COUNT_BIN, n_bins - 1)] += 1
    return hist / hist.sum() if hist.sum() else hist


def category_histogram(layouts: Sequence[LayoutLike]) -> np.ndarray:
    """Pooled category frequencies over all boxes (13 bins, CATEGORIES order), normalised."""
    counts = Counter(b.category for layout in layouts for b in as_metric_boxes(layout))
    hist = np.array([counts.get(c, 0) for c in CATEGORIES], dtype=np.float64)
    return hist / hist.sum() if hist.sum() else hist


def total_variation(p: np.ndarray, q: np.ndarray) -> float:
    """1/2 sum |p - q| of two normalised histograms (1.0 when one of them is empty)."""
    if p.sum() == 0 or q.sum() == 0:
        return 0.0 if p.sum() == q.sum() else 1.0
    return float(0.5 * np.abs(p - q).sum())


def jensen_shannon(p: np.ndarray, q: np.ndarray) -> float:
    """Jensen-Shannon divergence, log base 2 (0 identical .. 1 disjoint)."""
    if p.sum() == 0 or q.sum() == 0:
        return 0.0 if p.sum() == q.sum() else 1.0
    m = (p + q) / 2

    def kl(a: np.ndarray, b: np.ndarray) -> float:
        nz = a > 0
        return float(np.sum(a[nz] * np.log2(a[nz] / b[nz])))

    return max(0.0, 0.5 * kl(p, m) + 0.5 * kl(q, m))


def histogram_distances(layouts: Sequence[LayoutLike], reference: Sequence[LayoutLike]) -> dict[str, float]:
    """TV (primary) and JS distances of the box-count and category histograms from reference."""
    cp, cq = count_histogram(layouts), count_histogram(reference)
    kp, kq = category_histogram(layouts), category_histogram(reference)
    return {
        "box_count_tv": total_variation(cp, cq),
        "box_count_js": jensen_shannon(cp, cq),
        "category_tv": total_variation(kp, kq),
        "category_js": jensen_shannon(kp, kq),
    }


def glazing(boxes: Sequence[Box]) -> tuple[list[float], float]:
    """Each window's width along its wall (the wall nearest it) and the glazed share of the
    walls' faces (window area over wall length times height). The val buildings' first 40:
    1.46 m median width, 0.148 glazed."""
    walls = [b for b in boxes if b.category == "wall"]
    widths, glazed = [], 0.0
    for window in (b for b in boxes if b.category == "window" and walls):
        host = min(walls, key=lambda w: gap_distance(w, window))
        width = float(window.size[1 - wall_normal_axis(host)])
        widths.append(width)
        glazed += width * float(window.size[2])
    faces = sum(max(w.size[:2]) * w.size[2] for w in walls)
    return widths, glazed / faces if faces else 0.0
