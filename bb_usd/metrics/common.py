"""Small helpers shared by the metric modules."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bb_usd.layout import Box, BoxLayout

# A layout as the metrics take it: boxes in metres (a generated or dataset layout) or a
# normalised BoxLayout. Structural and faithfulness metrics need metres.
LayoutLike = BoxLayout | Sequence[Box]


def as_box_layout(layout: LayoutLike) -> BoxLayout:
    """A BoxLayout as is; boxes in metres normalised into the unit cube; no boxes -> empty."""
    if isinstance(layout, BoxLayout):
        return layout
    boxes = list(layout)
    if not boxes:
        return BoxLayout(boxes=[], scale_m=1.0)
    return BoxLayout.from_metric(boxes)


def as_metric_boxes(layout: LayoutLike) -> list[Box]:
    """Boxes in metres: a BoxLayout is converted back with its scale and origin."""
    if isinstance(layout, BoxLayout):
        return layout.to_metric()
    return list(layout)


def box_arrays(boxes: Sequence[Box]) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(lo (n, 3), hi (n, 3), categories) in float64."""
    if not boxes:
        return np.zeros((0, 3)), np.zeros((0, 3)), []
    centre = np.array([b.center for b in boxes], dtype=np.float64)
    half = np.array([b.size for b in boxes], dtype=np.float64) / 2
    return centre - half, centre + half, [b.category for b in boxes]
