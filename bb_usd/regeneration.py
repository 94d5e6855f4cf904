"""`bb-usd edit DIR --regenerate window,door`: resample some categories of a built building with
the rest of its composed stage held fixed, as ordinary edit operations.

The model completes the held components (`bb_usd.candidates.best_completion`, best of K), and
the new boxes of the asked categories become `add` operations on the walls they settled on;
every existing component of those categories becomes a `remove`. Both land in edits.usda as one
edit set, so `--undo` restores the stage exactly and only the touched payloads are rebuilt.

Only categories that the edit layer can add on a wall can be regenerated (REGENERABLE): doors,
windows, balconies, awnings and pipes. A new opening that would overlap another opening on its
wall is left out and reported, as the edit layer refuses overlapping openings.
"""

from __future__ import annotations

import numpy as np

from bb_usd.edit_ops import REGENERABLE, Add, Remove
from bb_usd.errors import InputError
from bb_usd.layout import CATEGORY_ALIASES, OPENINGS, Box, Component, DroppedBox, RuleLayout
from bb_usd.rules import gap_distance, overlap_volume, wall_normal_axis
from bb_usd.vectors import vec2, vec3

CLASH_MARGIN_M = 0.002


def parse_categories(text: str) -> tuple[str, ...]:
    """`window,door` -> ("window", "door"); names checked against REGENERABLE."""
    names = []
    for raw in text.split(","):
        name = raw.strip().lower()
        name = CATEGORY_ALIASES.get(name, name[:-1] if name.endswith("s") and name[:-1] in REGENERABLE else name)
        if name not in REGENERABLE:
            raise InputError(f"--regenerate: cannot regenerate {raw.strip()!r} (regenerable: {', '.join(REGENERABLE)})")
        if name not in names:
            names.append(name)
    return tuple(names)


def _box(comp: Component) -> Box:
    return Box(category=comp.category, center=comp.center_m, size=comp.size_m)


def _descendants(layout: RuleLayout, ids: set[str]) -> set[str]:
    out, frontier = set(ids), set(ids)
    while frontier:
        frontier = {c.id for c in layout.components if c.parent in frontier} - out
        out |= frontier
    return out


def _add_op(box: Box, walls: list[Component]) -> tuple[Add, Box]:
    """The new box as an `add` on its nearest wall (centre as uv on the face, width and height,
    kept inside the face), and the box that `add` will author."""
    wall = min(walls, key=lambda w: gap_distance(box, _box(w)))
    wall_box = _box(wall)
    lo, size = wall_box.min, np.asarray(wall.size_m, dtype=float)
    normal = wall_normal_axis(wall_box)
    along = 1 - normal
    width, height = (round(max(min(float(box.size[a]), float(size[a])), 0.01), 4) for a in (along, 2))
    uv = []
    for axis, extent in ((along, width), (2, height)):
        margin = min(0.5, extent / 2 / size[axis])
        uv.append(round(float(np.clip((box.center[axis] - lo[axis]) / size[axis], margin, 1 - margin)), 6))
    op = Add(category=box.category, on=wall.id, uv=vec2(uv), size=(width, height))
    centre = np.asarray(wall.center_m, dtype=float)
    centre[along], centre[2] = lo[along] + uv[0] * size[along], lo[2] + uv[1] * size[2]
    extents = size.copy()
    extents[along], extents[2] = width, height
    return op, Box(category=box.category, center=tuple(centre), size=tuple(extents))


def _grown(box: Box, margin: float) -> Box:
    return Box(category=box.category, center=box.center, size=vec3(v + 2 * margin for v in box.size))


def regenerate_ops(
    layout: RuleLayout, categories: tuple[str, ...], model, *, seed: int, settings, candidates: int
) -> tuple[list, list[DroppedBox]]:
    """The remove and add operations that regenerate `categories`, and the new boxes left out."""
    from bb_usd.candidates import best_completion

    removed = {c.id for c in layout.components if c.category in categories}
    gone = _descendants(layout, removed)
    held = [c for c in layout.components if c.id not in gone]
    walls = [c for c in held if c.category == "wall"]
    if not walls:
        raise InputError("--regenerate: the building has no wall to put new components on")
    chosen = best_completion(
        model, [_box(c) for c in held], layout.prompt, candidates=candidates, seed=seed, settings=settings
    )
    new = [
        (index, box)
        for index, box in zip(chosen.settled.source_index, chosen.settled.boxes)
        if index >= len(held) and box.category in categories
    ]
    kept_openings = [_box(c) for c in held if c.category in OPENINGS]
    adds, left_out = [], []
    for index, box in new:
        op, authored = _add_op(box, walls)
        if box.category in OPENINGS:
            # A little margin: the add is re-derived from rounded uv and size.
            clash = next((o for o in kept_openings if overlap_volume(o, _grown(authored, CLASH_MARGIN_M)) > 0), None)
            if clash is not None:
                left_out.append(
                    DroppedBox(
                        id=f"new {box.category} {index - len(held)}",
                        category=box.category,
                        kind="duplicate",
                        reason=f"would overlap another opening on {op.on}",
                    )
                )
                continue
            kept_openings.append(authored)
        adds.append(op)
    top_level = sorted(c.id for c in layout.components if c.id in removed and c.parent not in removed)
    return [Remove(target=target) for target in top_level] + adds, left_out
