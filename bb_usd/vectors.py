"""Fixed-length float tuples, the form the pydantic models' vector fields take (a box's centre,
a colour, a UV pair), made from any sequence of numbers: a numpy row, a generator, a list.

The length is not checked here on purpose: the field that receives the tuple checks it, so a
bad length in a user's file still reads as that field's one-line validation error."""

from __future__ import annotations

from collections.abc import Iterable
from typing import SupportsFloat, cast

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
Vec4 = tuple[float, float, float, float]


def vec2(values: Iterable[SupportsFloat]) -> Vec2:
    return cast(Vec2, tuple(float(v) for v in values))


def vec3(values: Iterable[SupportsFloat]) -> Vec3:
    return cast(Vec3, tuple(float(v) for v in values))


def vec4(values: Iterable[SupportsFloat]) -> Vec4:
    return cast(Vec4, tuple(float(v) for v in values))
