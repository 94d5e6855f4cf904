"""Structural metrics of box layouts in metres (DESIGN §8, "Structure").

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
* **Histogram distances** (`histogram_distances`) of a set from the reference set, for the
  per-layout box count (bins of width COUNT_BIN over 0..MAX_SLOTS) and for the pooled category
  frequencies (13 bins): total variation, TV = 1/2 sum |p - q| in [0, 1] (the primary number),
  and Jensen-Shannon divergence with log base 2, also in [0, 1].
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

import numpy as np

from bb_usd.layout import CATEGORIES, MAX_SLOTS, OPENINGS, Box, Generator
from bb_usd.metrics.common import LayoutLike, as_metric_boxes, box_arrays
from bb_usd.rules import ATTACH_TARGETS, build_rule_layout

SUPPORT_TOLERANCE_M = 0.05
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


def layout_structure(layout: LayoutLike) -> dict:
    """The structural readings of one layout in metres (counts, so sets can pool them)."""
    boxes = as_metric_boxes(layout)
    mean_iou, pairs, over = overlap_stats(boxes)
    support = supported_mask(boxes)
    return {
        "boxes": len(boxes),
        **floating_counts(boxes),
        "overlap_iou": mean_iou, "overlap_pairs": pairs, "overlap_pairs_over": over,
        "supported": int(support.sum()),
    }


def _rate(num: int, den: int) -> float | None:
    return num / den if den else None


def set_structure(layouts: Sequence[LayoutLike]) -> dict:
    """Pooled structural metrics of a set of layouts (see the module docstring)."""
    per = [layout_structure(layout) for layout in layouts]
    total = lambda key: sum(p[key] for p in per)  # noqa: E731
    ious = [p["overlap_iou"] for p in per if p["overlap_iou"] is not None]
    return {
        "layouts": len(per),
        "empty_layouts": sum(1 for p in per if p["boxes"] == 0),
        "mean_boxes": total("boxes") / len(per) if per else None,
        "floating_openings": _rate(total("floating_openings"), total("openings")),
        "floating_attachable": _rate(total("floating_attachable"), total("attachable")),
        "overlap_iou": float(np.mean(ious)) if ious else None,
        "overlap_pairs": _rate(total("overlap_pairs_over"), total("overlap_pairs")),
        "support": _rate(total("supported"), total("boxes")),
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
        "box_count_tv": total_variation(cp, cq), "box_count_js": jensen_shannon(cp, cq),
        "category_tv": total_variation(kp, kq), "category_js": jensen_shannon(kp, kq),
    }
