"""A dataset box: a layout box in metres with its ground-truth style and material.

Grammar output, dataset records and imported layouts all use it. `style` and `material` are
None for imported boxes whose source gave none.
"""

from __future__ import annotations

from collections.abc import Iterable

from bb_usd.layout import Box, MetricLayout

DECIMALS = 4  # 0.1 mm: fine enough for any building, short and stable in JSON


class LabelledBox(Box):
    """A layout box in metres (z up, ground at z = 0) with its ground-truth labels."""

    style: str | None = None
    material: str | None = None

    @property
    def lo(self) -> tuple[float, float, float]:
        return tuple(c - s / 2 for c, s in zip(self.center, self.size))  # type: ignore[return-value]

    @property
    def hi(self) -> tuple[float, float, float]:
        return tuple(c + s / 2 for c, s in zip(self.center, self.size))  # type: ignore[return-value]

    def to_box(self) -> Box:
        return Box(category=self.category, center=self.center, size=self.size)

    def to_json(self) -> dict:
        # "+ 0.0" turns -0.0 into 0.0, so mirrored buildings do not differ by a sign bit.
        return {
            "category": self.category,
            "center": [round(v, DECIMALS) + 0.0 for v in self.center],
            "size": [round(v, DECIMALS) + 0.0 for v in self.size],
            "style": self.style,
            "material": self.material,
        }


def to_metric_layout(boxes: Iterable[LabelledBox], prompt: str = "", seed: int | None = None) -> MetricLayout:
    return MetricLayout(boxes=[b.to_box() for b in boxes], prompt=prompt, seed=seed)
