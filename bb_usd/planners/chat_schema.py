"""What the `openai` planner asks a chat model for and accepts back: the system prompts, the JSON
Schemas built from the category templates (one style family and material per palette key; edit
operations on a layout's components), and the pydantic models its answers are validated
against. No transport here: `openai_chat.py` sends these and retries."""

from __future__ import annotations

from typing import Literal, cast

from pydantic import BaseModel, ConfigDict, TypeAdapter

from bb_usd.assets.templates import Template, Value
from bb_usd.edit_ops import REGENERABLE, Add, EditOp, Move, Remove, Resize, SetVariant, VariantKey
from bb_usd.layout import Component, RuleLayout

SYSTEM_PROMPT = (
    "You are an architect choosing the style and material of every component category of a "
    "building from its description. Keep the building coherent: one palette, consistent with "
    "the description; infer what it does not say from the building's kind. Answer with JSON only, "
    "matching the schema: for each category a `family` and a `material` allowed for that family, "
    "and a `rationale` of at most 20 words."
)


class CategoryChoice(BaseModel):
    model_config = ConfigDict(extra="forbid")

    family: str
    material: str
    rationale: str


ANSWER = TypeAdapter(dict[str, CategoryChoice])


EDIT_SYSTEM_PROMPT = (
    "You turn an edit instruction for a building into edit operations on its components. Each "
    "operation has op, target, key, value and numbers: set (key style or material, value an "
    "allowed value of the target's category), remove, resize (numbers: full size x, y, z in "
    "metres, 0 keeps an axis), move (numbers: offset x, y, z in metres) and add (value window or "
    "door, target the wall, numbers: u, v of its centre on the wall face as fractions, width, "
    "height in metres) and regenerate (value the category whose boxes the layout model samples "
    'anew, target "-"). Unused fields are "-" or []. Use only the listed component ids and '
    "allowed values. Answer with compact JSON only."
)
OP_TOKENS = 64  # one operation, pretty-printed, with room to close the array
MAX_OPS = 64
UNUSED = "-"


class AnsweredOp(BaseModel):
    """One operation as the model writes it: one flat shape for all six (no anyOf, which small
    models and some servers' grammars handle badly), turned into an EditOp here, except
    `regenerate`, which names a category for the caller to resample (`Instruction.regenerate`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    op: Literal["set", "remove", "resize", "move", "add", "regenerate"]
    target: str
    key: str
    value: str
    numbers: tuple[float, ...]

    def edit_op(self) -> EditOp:
        n = self.numbers
        if self.op == "set":
            # Unchecked here on purpose: SetVariant's validation rejects any other key, UNUSED included.
            return SetVariant(target=self.target, key=cast(VariantKey, self.key), value=self.value)
        if self.op == "remove":
            return Remove(target=self.target)
        if self.op in ("resize", "move"):
            if len(n) != 3:
                raise ValueError(f"{self.op} needs 3 numbers, got {len(n)}")
            return Resize(target=self.target, size=n) if self.op == "resize" else Move(target=self.target, by=n)
        if len(n) != 4:
            raise ValueError(f"add needs 4 numbers (u, v, width, height), got {len(n)}")
        return Add(category=self.value, on=self.target, uv=n[:2], size=n[2:])


class EditAnswer(BaseModel):
    model_config = ConfigDict(extra="forbid")

    ops: list[AnsweredOp]


EDIT_ANSWER = TypeAdapter(EditAnswer)


def max_ops(layout: RuleLayout) -> int:
    """Two operations per component (a style and a material), capped: the array bound is what
    ends an answer that loops (a small model repeats itself until max_tokens otherwise)."""
    return min(2 * len(layout.components), MAX_OPS)


def ops_schema(layout: RuleLayout, vocabulary: dict[str, Template]) -> dict:
    """The structured-output schema of an edit answer, with this building's ids and its
    categories' values as enums."""
    categories = list(dict.fromkeys(c.category for c in layout.components))
    values = sorted({v for c in categories for v in (*vocabulary[c].style_names, *vocabulary[c].material_names)})

    def enum(options: list[str]) -> dict:
        return {"type": "string", "enum": options}

    operation = {
        "type": "object",
        "properties": {
            "op": enum(["set", "remove", "resize", "move", "add", "regenerate"]),
            "target": enum([*(c.id for c in layout.components), UNUSED]),
            "key": enum(["style", "material", UNUSED]),
            "value": enum(sorted({*values, *REGENERABLE, UNUSED})),
            "numbers": {"type": "array", "items": {"type": "number"}, "maxItems": 4},
        },
        "required": ["op", "target", "key", "value", "numbers"],
        "additionalProperties": False,
    }
    ops = {"type": "array", "items": operation, "minItems": 1, "maxItems": max_ops(layout)}
    return {"type": "object", "properties": {"ops": ops}, "required": ["ops"], "additionalProperties": False}


# A palette key: a category, or "<category> on <host>" where the category's styles differ by what
# they stand on (accessories: signs and lamps on walls, rooftop units on roofs); its category
# and the styles it may take.
Palette = dict[str, tuple[str, tuple[Value, ...]]]


def palette_keys(layout: RuleLayout, vocabulary: dict[str, Template]) -> Palette:
    """One key per category of the layout, split by host where that changes its styles."""
    keys: Palette = {}
    for comp in layout.components:
        template = vocabulary[comp.category]
        host = layout.host_category(comp)
        styles = template.styles_on(host)
        keys.setdefault(_key(comp.category, host, styles, template), (comp.category, styles))
    return keys


def _key(category: str, host: str | None, styles: tuple[Value, ...], template: Template) -> str:
    return category if styles == template.styles else f"{category} on {host or 'nothing'}"


def component_key(layout: RuleLayout, comp: Component, vocabulary: dict[str, Template]) -> str:
    template = vocabulary[comp.category]
    host = layout.host_category(comp)
    return _key(comp.category, host, template.styles_on(host), template)


def whole_categories(categories: list[str], vocabulary: dict[str, Template]) -> Palette:
    """Every style of each category, one key each (the edit instructions' choices)."""
    return {c: (c, vocabulary[c].styles) for c in categories}


def style_schema(keys: Palette, vocabulary: dict[str, Template]) -> dict:
    """The structured-output schema: per palette key, enums of its styles and its category's
    materials.

    Only keywords every listed server accepts in strict mode are used (no maxLength or
    per-family anyOf), so the family/material pairing is checked after the answer arrives.
    """

    def choice(category: str, styles: tuple[Value, ...]) -> dict:
        return {
            "type": "object",
            "properties": {
                "family": {"type": "string", "enum": [v.name for v in styles]},
                "material": {"type": "string", "enum": list(vocabulary[category].material_names)},
                "rationale": {"type": "string", "description": "why, in at most 20 words"},
            },
            "required": ["family", "material", "rationale"],
            "additionalProperties": False,
        }

    return {
        "type": "object",
        "properties": {key: choice(category, styles) for key, (category, styles) in keys.items()},
        "required": list(keys),
        "additionalProperties": False,
    }


def describe_options(keys: Palette, vocabulary: dict[str, Template]) -> str:
    """The templates' descriptions, so the model chooses by meaning and not by name alone."""
    lines = []
    for key, (category, styles) in keys.items():
        template = vocabulary[category]
        lines.append(f"{key}:")
        for style in styles:
            materials = ", ".join(template.style_materials[style.name])
            lines.append(
                f"  - {style.name}: {style.description.rstrip('.')}. Materials: {materials} "
                f"(default {template.style_default_material[style.name]})."
            )
    return "\n".join(lines)
