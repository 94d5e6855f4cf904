"""The Python API: the CLI's verbs as functions, importable as `bb_usd.generate` and so on.

`bb-usd city` is `bb_usd.generate_city`: the name `bb_usd.city` is the module that holds it.

Every function takes and returns plain paths and the pipeline's own typed records; every
failure a caller can cause is a `bb_usd.BBError` (an `InputError` for bad input) with the same
one-line message the CLI prints. Nothing here holds state between calls except the per-process
caches of the loaded models, so a long-lived process (a DCC's Python, a farm worker) pays for
loading them once.

    import bb_usd
    folder = bb_usd.generate("a two-storey brick house", "out/house", seed=0).parent
    bb_usd.edit(folder, bb_usd.SetVariant(target="Wall_0003", key="material", value="stone"))
    bb_usd.undo(folder)
"""

from __future__ import annotations

from pathlib import Path

from bb_usd.city import DEFAULT_MIX, CitySummary, generate_city, read_prompts
from bb_usd.edit_ops import Add, EditSet, Move, Remove, Resize, SetVariant
from bb_usd.errors import BBError, InputError
from bb_usd.pipeline import BuildOptions, build, generate
from bb_usd.usd.edits import EditResult, apply_edit_set, rebuild
from bb_usd.usd.edits import undo_last_edit_set as undo
from bb_usd.usd.export import export_building as export
from bb_usd.usd.read_stage import Building, open_building
from bb_usd.usd.validate import ValidationReport
from bb_usd.usd.validate import validate_building as validate

__all__ = [
    "generate",
    "build",
    "BuildOptions",
    "open_building",
    "Building",
    "edit",
    "undo",
    "rebuild",
    "validate",
    "export",
    "generate_city",
    "SetVariant",
    "Resize",
    "Move",
    "Add",
    "Remove",
    "EditSet",
    "EditResult",
    "ValidationReport",
    "CitySummary",
    "DEFAULT_MIX",
    "read_prompts",
    "BBError",
    "InputError",
]


def edit(
    folder: Path | str, *ops: SetVariant | Resize | Move | Add | Remove, instruction: str = "", bake_all: bool = True
) -> EditResult:
    """Apply `ops` to the building in `folder` as one edit set (one undo step), authored into its
    edits.usda, and rebuild the geometry they change; what `bb-usd edit` does."""
    if not ops:
        raise InputError("edit: give at least one operation")
    return apply_edit_set(Path(folder), EditSet(ops=list(ops), instruction=instruction), bake_all=bake_all)
