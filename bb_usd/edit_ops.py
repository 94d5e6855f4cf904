"""Edit operations: what `bb-usd edit` can do to a building, as typed values.

An edit set is a list of operations applied together and undone together. The operations:

    set      a variant of a component: `--set Wall_0003.style=plain`, `--set Wall_0003.material=stone`
    restyle  a variant of every component of a category, as one opinion on its class:
             `--set window.style=arched` (a component's own `set` still wins over it)
    resize   a component's full extent: `--set Window_0012.size=1.2,0,1.6` (0 keeps that axis)
    add      a component on a wall face: `--add window --on Wall_0003 --uv 0.3,0.5 --size 1.0,1.4`
    remove   a component (deactivated, so a DCC can still see and restore it): `--remove Chimney_0002`
    move     a component by an offset in metres: `--move Window_0012=0.5,0,0`

This module parses and checks the shape of operations only; whether a named component or
variant exists is checked against the composed stage (bb_usd.usd.edits).
"""

from __future__ import annotations

from typing import Annotated, Literal, TypeVar, Union

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, field_validator

from bb_usd.errors import InputError
from bb_usd.layout import CATEGORIES, USD_NAME, Box, FiniteFloat, PositiveFloat

# The categories `edit --regenerate` can resample: those an `add` can put on a wall.
REGENERABLE = ("door", "window", "balcony", "awning", "pipe")

ComponentId = Annotated[str, Field(pattern=USD_NAME.pattern, max_length=64)]
Fraction = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
VariantKey = Literal["style", "material"]


class _Op(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SetVariant(_Op):
    op: Literal["set"] = "set"
    target: ComponentId
    key: VariantKey
    value: str = Field(min_length=1)

    def describe(self) -> str:
        return f"set {self.target}.{self.key} = {self.value}"


class Restyle(_Op):
    op: Literal["restyle"] = "restyle"
    category: str
    key: VariantKey
    value: str = Field(min_length=1)

    @field_validator("category", mode="before")
    @classmethod
    def _known_category(cls, value: object) -> str:
        return Box._known_category(value)

    def describe(self) -> str:
        return f"set every {self.category}'s {self.key} = {self.value}"


class Resize(_Op):
    op: Literal["resize"] = "resize"
    target: ComponentId
    size: tuple[NonNegative, NonNegative, NonNegative]  # 0 keeps the current extent on that axis

    def describe(self) -> str:
        return f"resize {self.target} to {','.join(f'{v:g}' for v in self.size)} m"


class Add(_Op):
    op: Literal["add"] = "add"
    category: str
    on: ComponentId
    uv: tuple[Fraction, Fraction]  # the new component's centre on the face
    size: tuple[PositiveFloat, PositiveFloat]  # width along the face, height

    @field_validator("category", mode="before")
    @classmethod
    def _known_category(cls, value: object) -> str:
        return Box._known_category(value)

    def describe(self) -> str:
        where = f"on {self.on} at uv {self.uv[0]:g},{self.uv[1]:g}"
        return f"add a {self.category} {where}, {self.size[0]:g} x {self.size[1]:g} m"


class Remove(_Op):
    op: Literal["remove"] = "remove"
    target: ComponentId

    def describe(self) -> str:
        return f"remove {self.target}"


class Move(_Op):
    op: Literal["move"] = "move"
    target: ComponentId
    by: tuple[FiniteFloat, FiniteFloat, FiniteFloat]

    def describe(self) -> str:
        return f"move {self.target} by {','.join(f'{v:g}' for v in self.by)} m"


EditOp = Annotated[Union[SetVariant, Restyle, Resize, Add, Remove, Move], Field(discriminator="op")]
EDIT_OPS = TypeAdapter(list[EditOp])


class EditSet(_Op):
    ops: list[EditOp] = Field(min_length=1)
    instruction: str = ""  # the natural-language request, when there was one


OpT = TypeVar("OpT", bound=_Op)


def _numbers(text: str, count: int, flag: str) -> tuple[float, ...]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise InputError(f"{flag}: expected {count} comma-separated numbers, got {text!r}") from None
    if len(values) != count:
        raise InputError(f"{flag}: expected {count} comma-separated numbers, got {text!r}")
    return values


def _validated(op: type[OpT], flag: str, **fields: object) -> OpT:
    try:
        return op(**fields)
    except ValidationError as exc:
        error = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in error["loc"])
        raise InputError(f"{flag}: {where}: {error['msg'].removeprefix('Value error, ')}") from None


def parse_set(text: str) -> SetVariant | Restyle | Resize:
    """`ID.key=value`, where key is style, material or size; or `category.key=value` (a
    lower-case category name, e.g. window.style=arched) for style or material."""
    target, dot, rest = text.partition(".")
    key, equals, value = rest.partition("=")
    if not (dot and equals and target and key and value):
        raise InputError(f"--set: expected ID.key=value (e.g. Wall_0003.style=plain), got {text!r}")
    category = target in CATEGORIES
    if key == "size" and not category:
        return _validated(Resize, "--set", target=target, size=_numbers(value, 3, "--set size"))
    if key not in ("style", "material"):
        editable = "style, material" if category else "style, material, size"
        raise InputError(f"--set: {key!r} is not an editable attribute of {target} (editable: {editable})")
    if category:
        return _validated(Restyle, "--set", category=target, key=key, value=value)
    return _validated(SetVariant, "--set", target=target, key=key, value=value)


def parse_move(text: str) -> Move:
    """`ID=dx,dy,dz` in metres."""
    target, equals, value = text.partition("=")
    if not (equals and target):
        raise InputError(f"--move: expected ID=dx,dy,dz (e.g. Window_0012=0.5,0,0), got {text!r}")
    return _validated(Move, "--move", target=target, by=_numbers(value, 3, "--move"))


def parse_add(category: str, on: str | None, uv: str | None, size: str | None) -> Add:
    if on is None or uv is None or size is None:
        raise InputError("--add: needs --on ID, --uv u,v and --size width,height")
    return _validated(
        Add, "--add", category=category, on=on, uv=_numbers(uv, 2, "--uv"), size=_numbers(size, 2, "--size")
    )
