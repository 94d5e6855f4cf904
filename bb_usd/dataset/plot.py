"""The category-distribution chart of a dataset (categories.png), drawn with Pillow alone.

A labelled horizontal bar chart: one bar per category in the fixed category order, in the
layout renderer's category colours, with the box count and share at the end of each bar.
Pillow writes no timestamp into PNGs, so the same counts give the same bytes.
"""

from __future__ import annotations

from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

from bb_usd.layout import CATEGORIES
from bb_usd.render import CATEGORY_COLORS

WIDTH, ROW, TOP, LEFT, RIGHT = 760, 30, 64, 110, 150


def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):  # a Pillow without FreeType: the bitmap font
        return ImageFont.load_default()


def category_chart(counts: dict[str, int], title: str) -> Image.Image:
    height = TOP + ROW * len(CATEGORIES) + 40
    image = Image.new("RGB", (WIDTH, height), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    font, small = _font(15), _font(13)
    draw.text((LEFT, 18), title, fill=(0, 0, 0), font=font)
    total = sum(counts.values()) or 1
    peak = max(counts.values(), default=0) or 1
    span = WIDTH - LEFT - RIGHT
    for row, category in enumerate(CATEGORIES):
        y = TOP + row * ROW
        n = counts.get(category, 0)
        draw.text((LEFT - 10, y + ROW / 2), category, fill=(0, 0, 0), font=small, anchor="rm")
        length = round(span * n / peak)
        draw.rectangle(
            (LEFT, y + 5, LEFT + max(length, 1), y + ROW - 5), fill=CATEGORY_COLORS[category], outline=(60, 60, 60)
        )
        draw.text(
            (LEFT + length + 8, y + ROW / 2), f"{n}  ({100 * n / total:.1f}%)", fill=(0, 0, 0), font=small, anchor="lm"
        )
    axis_y = TOP + ROW * len(CATEGORIES) + 4
    draw.line((LEFT, TOP, LEFT, axis_y), fill=(0, 0, 0))
    draw.text((LEFT, axis_y + 8), "boxes per category", fill=(80, 80, 80), font=small)
    return image


def save_category_chart(counts: dict[str, int], title: str, path: Path) -> None:
    category_chart(counts, title).save(path, format="PNG", optimize=False)
