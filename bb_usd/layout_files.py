"""Reading layouts from users' files: a JSON file decoded, validated as a MetricLayout or a
RuleLayout, and every failure turned into one `InputError` line that names the file, the
component (or box) and the field. Nothing is ever silently repaired."""

from __future__ import annotations

import json
from pathlib import Path

from pydantic import ValidationError

from bb_usd.errors import InputError
from bb_usd.layout import MetricLayout, RuleLayout


def _describe_location(loc: tuple, data: object) -> str:
    """Turn a pydantic error location into 'component Wall_0003: size_m[1]'."""
    parts: list[str] = []
    rest = list(loc)
    if len(rest) >= 2 and rest[0] in ("components", "boxes") and isinstance(rest[1], int):
        group, index = rest[0], rest[1]
        rest = rest[2:]
        entry = None
        if isinstance(data, dict) and isinstance(data.get(group), list) and index < len(data[group]):
            entry = data[group][index]
        if group == "components":
            name = entry.get("id") if isinstance(entry, dict) else None
            parts.append(f"component {name}" if isinstance(name, str) and name else f"component #{index}")
        else:
            label = entry.get("category") if isinstance(entry, dict) else None
            parts.append(f"box {index}" + (f" ({label})" if isinstance(label, str) else ""))
    field = ""
    for item in rest:
        if isinstance(item, int):
            field += f"[{item}]"
        elif item not in ("function-after", "function-before"):
            field += ("." if field else "") + str(item)
    if field:
        parts.append(field)
    return ": ".join(parts)


def describe_validation_error(error: ValidationError, data: object, source: str) -> str:
    """One line naming the source, the component and the field of the first error."""
    errors = error.errors(include_url=False)
    first = errors[0]
    message = first["msg"].removeprefix("Value error, ")
    where = _describe_location(tuple(first["loc"]), data)
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    return f"{source}: {where + ': ' if where else ''}{message}{more}"


def read_json(path: Path) -> object:
    """Read a JSON file, turning every failure into a one-line error naming the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, expected a JSON file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read: {exc}") from None
    try:
        return json.loads(text)  # NaN/Infinity parse, then the models reject them by field
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: malformed JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise InputError(f"{path}: JSON nested too deeply to read (arrays or objects inside one another)") from None


def parse_layout(data: object, source: str = "layout") -> MetricLayout | RuleLayout:
    """Validate decoded JSON as a RuleLayout (has `components`) or a MetricLayout (has `boxes`)."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: expected a JSON object with 'boxes' or 'components'")
    if "components" in data:
        model: type[RuleLayout] | type[MetricLayout] = RuleLayout
    elif "boxes" in data:
        model = MetricLayout
    else:
        raise InputError(f"{source}: expected a JSON object with 'boxes' or 'components'")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError(describe_validation_error(exc, data, source)) from None


def read_layout(path: Path) -> MetricLayout | RuleLayout:
    return parse_layout(read_json(path), str(path))


def read_rule_layout(path: Path) -> RuleLayout:
    layout = read_layout(path)
    if not isinstance(layout, RuleLayout):
        raise InputError(f"{path}: expected a RuleLayout with 'components'")
    return layout
