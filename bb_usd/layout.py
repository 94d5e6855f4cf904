"""The data model: categories, box layouts (what the model sees) and rule layouts (what people,
planners and PCG see).

This module imports no other part of bb_usd except its error type and the vector helpers, so
every stage can depend on it. Three shapes of layout exist:

* `MetricLayout`: boxes in metres, as a user, the grammar or `bb-usd sample` writes them.
* `BoxLayout`: the same boxes normalised into the unit cube (largest extent = 1, bounding-box
  centre at 0.5), convertible to and from the fixed-size slot arrays the network sees.
* `RuleLayout`: the component tree in metres with ids, attachments, styles and sub-components.

`layout_files.py` reads them from users' files, where every validation failure becomes one
`InputError` line that names the file, the component (or box) and the field.
"""

from __future__ import annotations

import re
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from bb_usd.errors import InputError
from bb_usd.vectors import vec3

# Stable order: these indices are used in tensors and must never change.
CATEGORIES: tuple[str, ...] = (
    "accessory",
    "awning",
    "balcony",
    "chimney",
    "door",
    "floor",
    "pillar",
    "pipe",
    "railing",
    "roof",
    "stair",
    "wall",
    "window",
)
EMPTY = "empty"
EMPTY_INDEX = len(CATEGORIES)  # 13, the padding class
NUM_CLASSES = len(CATEGORIES) + 1  # 14 one-hot channels
SLOT_DIM = 3 + 3 + NUM_CLASSES  # [l (3), s (3), c (14)]
DEFAULT_SLOTS = 64
MAX_SLOTS = 128
OPENINGS = frozenset({"door", "window"})

# Names used by other datasets (the paper's released boxes among them) for our categories.
CATEGORY_ALIASES: dict[str, str] = {
    "wallwithmanywindow": "wall",
    "wallwithwindow": "wall",
    "facade": "wall",
    "column": "pillar",
    "columns": "pillar",
    "post": "pillar",
    "stairs": "stair",
    "steps": "stair",
    "staircase": "stair",
    "slab": "floor",
    "ground": "floor",
    "base": "floor",
    "platform": "floor",
    "windows": "window",
    "doors": "door",
    "gate": "door",
    "roofs": "roof",
    "chimneys": "chimney",
    "pipes": "pipe",
    "duct": "pipe",
    "balconies": "balcony",
    "railings": "railing",
    "fence": "railing",
    "handrail": "railing",
    "awnings": "awning",
    "canopy": "awning",
    "pillars": "pillar",
    "accessories": "accessory",
}

# Decoded sizes never drop below this (unit-cube units, i.e. 1/1000 of the building's largest
# extent): a network can predict a non-positive size, and a zero-sized box has no geometry.
MIN_DECODED_SIZE = 1e-3

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Vec3 = tuple[FiniteFloat, FiniteFloat, FiniteFloat]
Size3 = tuple[PositiveFloat, PositiveFloat, PositiveFloat]
Face = Literal["+x", "-x", "+y", "-y", "top", "bottom"]
DropKind = Literal["unattached", "duplicate", "overlapping", "replaced"]  # why a box left the layout
USD_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def canonical_category(name: str) -> str:
    """Map a category name or a known alias onto one of the 13 categories."""
    key = str(name).strip().lower().replace("_", "").replace("-", "").replace(" ", "")
    for category in CATEGORIES:
        if key == category:
            return category
    if key in CATEGORY_ALIASES:
        return CATEGORY_ALIASES[key]
    raise ValueError(f"unknown category {name!r} (expected one of {', '.join(CATEGORIES)})")


def category_index(category: str) -> int:
    return CATEGORIES.index(category)


def component_id(category: str, index: int) -> str:
    """The stable, USD-safe name of a component: category + index, e.g. `Wall_0003`."""
    return f"{category.capitalize()}_{index:04d}"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _category_name(value: object) -> str:
    if not isinstance(value, str):
        raise ValueError("must be a category name")
    return canonical_category(value)


class Box(_Strict):
    """One axis-aligned box: centre and full extent (not half), z up."""

    category: str
    center: Vec3
    size: Size3

    @field_validator("category", mode="before")
    @classmethod
    def _known_category(cls, value: object) -> str:
        return _category_name(value)

    @classmethod
    def from_bounds(cls, category: str, lo: np.ndarray, hi: np.ndarray) -> Box:
        """The box of `category` spanning lo..hi (metres or unit cube, as the bounds are)."""
        return cls(category=category, center=vec3((lo + hi) / 2), size=vec3(hi - lo))

    @property
    def min(self) -> np.ndarray:
        return np.asarray(self.center) - np.asarray(self.size) / 2

    @property
    def max(self) -> np.ndarray:
        return np.asarray(self.center) + np.asarray(self.size) / 2


class MetricLayout(_Strict):
    """A box layout in metres: the format of `bb-usd sample` and of `bb-usd build` input."""

    boxes: list[Box] = Field(min_length=1)
    scale_m: PositiveFloat | None = None
    prompt: str = ""
    seed: int | None = None

    def check_slots(self, n_slots: int, source: str = "layout") -> None:
        if len(self.boxes) > n_slots:
            raise InputError(f"{source}: boxes: {len(self.boxes)} boxes do not fit in {n_slots} slots")


class BoxLayout(_Strict):
    """Boxes normalised into the unit cube, with what is needed to recover metres.

    metres = (unit - 0.5) * scale_m + origin_m, where origin_m is the bounding-box centre.
    """

    boxes: list[Box]
    scale_m: PositiveFloat
    origin_m: Vec3 = (0.0, 0.0, 0.0)

    @classmethod
    def from_metric(cls, boxes: list[Box]) -> "BoxLayout":
        lo = np.min([b.min for b in boxes], axis=0)
        hi = np.max([b.max for b in boxes], axis=0)
        scale = float(np.max(hi - lo))
        centre = (lo + hi) / 2
        unit = [
            Box(
                category=b.category,
                center=vec3((np.asarray(b.center) - centre) / scale + 0.5),
                size=vec3(np.asarray(b.size) / scale),
            )
            for b in boxes
        ]
        return cls(boxes=unit, scale_m=scale, origin_m=vec3(centre))

    def to_metric(self) -> list[Box]:
        origin = np.asarray(self.origin_m)
        return [
            Box(
                category=b.category,
                center=vec3((np.asarray(b.center) - 0.5) * self.scale_m + origin),
                size=vec3(v * self.scale_m for v in b.size),
            )
            for b in self.boxes
        ]

    def to_array(
        self,
        n_slots: int = DEFAULT_SLOTS,
        padding: Literal["real", "zero"] = "real",
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The network's view: float32 (n_slots, 20), l and s in [-1, 1], c in {-1, +1}.

        PadReal ("real") gives padding slots the class `empty` but l and s copied from real boxes
        of this building, drawn with replacement from `rng` (call again to re-draw). Zero padding
        (DiffuScene's) leaves l and s at 0 in network space.
        """
        if len(self.boxes) > n_slots:
            raise InputError(f"boxes: {len(self.boxes)} boxes do not fit in {n_slots} slots")
        if padding not in ("real", "zero"):
            raise InputError(f"padding: must be 'real' or 'zero', got {padding!r}")
        out = np.zeros((n_slots, SLOT_DIM), dtype=np.float32)
        out[:, 6:] = -1.0
        for i, box in enumerate(self.boxes):
            out[i, 0:3] = np.asarray(box.center) * 2 - 1
            out[i, 3:6] = np.asarray(box.size) * 2 - 1
            out[i, 6 + category_index(box.category)] = 1.0
        n_real = len(self.boxes)
        out[n_real:, 6 + EMPTY_INDEX] = 1.0
        if padding == "real" and n_real and n_real < n_slots:
            rng = rng if rng is not None else np.random.default_rng()
            donors = rng.integers(0, n_real, size=n_slots - n_real)
            out[n_real:, 0:6] = out[donors, 0:6]
        return out

    @classmethod
    def from_array(
        cls, array: np.ndarray, scale_m: float, origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> "BoxLayout":
        """Decode slots: a slot is empty when its class argmax is `empty`. Centres are clipped
        into the unit cube and sizes to at least MIN_DECODED_SIZE."""
        array = np.asarray(array, dtype=np.float64)
        if array.ndim != 2 or array.shape[1] != SLOT_DIM:
            raise InputError(f"array: expected shape (slots, {SLOT_DIM}), got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise InputError("array: contains NaN or inf")
        boxes = []
        for row in array:
            cls_index = int(np.argmax(row[6:]))
            if cls_index == EMPTY_INDEX:
                continue
            centre = np.clip((row[0:3] + 1) / 2, 0.0, 1.0)
            size = np.maximum((row[3:6] + 1) / 2, MIN_DECODED_SIZE)
            boxes.append(
                Box(
                    category=CATEGORIES[cls_index],
                    center=vec3(centre),
                    size=vec3(size),
                )
            )
        return cls(boxes=boxes, scale_m=scale_m, origin_m=origin_m)

    def augmented(self, k: int) -> "BoxLayout":
        """Variant k of 8: k % 4 quarter turns about z through the cube's centre, then a mirror
        in x when k >= 4. A quarter turn swaps the x and y sizes."""
        if not 0 <= k < 8:
            raise InputError(f"augmentation: k must be in 0..7, got {k}")
        boxes = []
        for box in self.boxes:
            (x, y, z), (sx, sy, sz) = box.center, box.size
            for _ in range(k % 4):
                x, y = 1.0 - y, x
                sx, sy = sy, sx
            if k >= 4:
                x = 1.0 - x
            boxes.append(Box(category=box.category, center=(x, y, z), size=(sx, sy, sz)))
        return BoxLayout(boxes=boxes, scale_m=self.scale_m, origin_m=self.origin_m)

    def augmentations(self) -> list["BoxLayout"]:
        return [self.augmented(k) for k in range(8)]


# --- Rule layout -------------------------------------------------------------------------------


class Attachment(_Strict):
    target: str
    face: Face
    uv: tuple[FiniteFloat, FiniteFloat]


ParamValue = Union[bool, int, FiniteFloat, str]


class Style(_Strict):
    family: str = Field(min_length=1)
    material: str = Field(min_length=1)
    params: dict[str, ParamValue] = Field(default_factory=dict)
    source: str = "default"
    rationale: str = ""


class Component(_Strict):
    id: str = Field(pattern=USD_NAME.pattern, max_length=64)
    category: str
    center_m: Vec3
    size_m: Size3
    parent: str | None = None
    attachment: Attachment | None = None
    style: Style | None = None
    subcomponents: list[str] = Field(default_factory=list)
    floating: bool = False
    box_index: int | None = None

    @field_validator("category", mode="before")
    @classmethod
    def _known_category(cls, value: object) -> str:
        return _category_name(value)

    @field_validator("subcomponents")
    @classmethod
    def _usd_safe_names(cls, names: list[str]) -> list[str]:
        for name in names:
            if not USD_NAME.match(name):
                raise ValueError(f"{name!r} is not a valid prim name")
        return names


class Generator(_Strict):
    source: Literal["procedural", "model", "user", "llm"]
    model: str | None = None
    checkpoint: str | None = None

    def label(self) -> str:
        parts = [self.source] + [p for p in (self.model, self.checkpoint) if p]
        return ":".join(parts)


class DroppedBox(_Strict):
    """A sampled box the attachment step (`bb_usd.attachment`) left out, and why: `unattached`
    (nothing to attach to near enough), `duplicate` (merged into, or a copy of, another box),
    `overlapping` (an opening overlapping a larger one on its wall, with no free place on it) or
    `replaced` (a window that gave its place to the door a building without one gets)."""

    id: str
    category: str
    kind: DropKind
    reason: str


class AddedBox(_Strict):
    """A box the attachment step (`bb_usd.attachment`) added that the sampler did not give, and
    why: a wall closing an open side or facade, or a window completing a wall's window grid."""

    id: str
    category: str
    reason: str


class Verdict(_Strict):
    """Why this layout won among the candidates sampled for it (`bb_usd.verifier`): its penalty
    (lower is better), each part's contribution, and every candidate's penalty."""

    candidates: Annotated[int, Field(ge=1)]
    chosen: Annotated[int, Field(ge=0)]
    penalty: float
    parts: dict[str, float]
    penalties: list[float]
    second_pass: bool = False  # the two-pass sampler's second pass won (its candidates are these)


class RuleLayout(_Strict):
    """The component tree in metres: what people, planners and PCG read."""

    prompt: str = ""
    seed: int | None = None
    scale_m: PositiveFloat
    generator: Generator
    footprint: str | None = None
    storeys: Annotated[int, Field(ge=1, le=200)] | None = None
    components: list[Component]
    dropped: list[DroppedBox] = Field(default_factory=list)
    added: list[AddedBox] = Field(default_factory=list)
    verdict: Verdict | None = None

    @model_validator(mode="after")
    def _consistent_references(self) -> "RuleLayout":
        ids: dict[str, Component] = {}
        for comp in self.components:
            if comp.id in ids:
                raise ValueError(f"component {comp.id}: id: duplicate id")
            ids[comp.id] = comp
        for comp in self.components:
            if comp.parent is not None:
                if comp.parent not in ids:
                    raise ValueError(f"component {comp.id}: parent: {comp.parent!r} does not exist")
                if comp.parent == comp.id:
                    raise ValueError(f"component {comp.id}: parent: a component cannot be its own parent")
            if comp.attachment is not None:
                if comp.attachment.target not in ids:
                    raise ValueError(
                        f"component {comp.id}: attachment.target: {comp.attachment.target!r} does not exist"
                    )
                if comp.attachment.target == comp.id:
                    raise ValueError(f"component {comp.id}: attachment.target: cannot attach to itself")
        for comp in self.components:
            seen, node = {comp.id}, comp
            while node.parent is not None:
                if node.parent in seen:
                    raise ValueError(f"component {comp.id}: parent: cycle through {node.parent!r}")
                seen.add(node.parent)
                node = ids[node.parent]
        return self

    def component(self, component_id: str) -> Component:
        for comp in self.components:
            if comp.id == component_id:
                return comp
        raise InputError(f"component {component_id!r} does not exist")

    def host_category(self, comp: Component) -> str | None:
        """The category of the box `comp` is attached to (what its style must stand on), or None."""
        return self.component(comp.attachment.target).category if comp.attachment else None

    def children(self, parent_id: str | None) -> list[Component]:
        return [c for c in self.components if c.parent == parent_id]

    def to_json(self) -> str:
        return self.model_dump_json(indent=2, exclude_none=False) + "\n"
