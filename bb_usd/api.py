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
    bb_usd.edit(folder, bb_usd.Restyle(category="window", key="style", value="arched"))  # all of them
    bb_usd.undo(folder)

The model and dataset tools (`train`, `sample_layouts`, `evaluate`, `build_dataset`, ... as
`bb-usd train`, `sample`, `eval`, `dataset` run them) are here too, loaded on first use
(`_TOOLS`): they import torch, which a building's verbs would otherwise pay for at every start.
"""

from __future__ import annotations

from importlib import import_module
from pathlib import Path

from bb_usd.city import DEFAULT_MIX, CitySummary, generate_city, read_prompts
from bb_usd.edit_ops import Add, EditSet, Move, Remove, Resize, Restyle, SetVariant
from bb_usd.errors import BBError, InputError
from bb_usd.options import BuildOptions
from bb_usd.pipeline import build, generate, regeneration_ops, replan
from bb_usd.planners.instructions import Instruction
from bb_usd.usd.edits import EditResult, apply_edit_set, rebuild
from bb_usd.usd.edits import undo_last_edit_set as undo
from bb_usd.usd.export import export_building as export
from bb_usd.usd.read_stage import Building, open_building
from bb_usd.usd.validation import ValidationReport
from bb_usd.usd.validation import validate_building as validate

# name -> (module, attribute): the model and dataset tools, imported by `__getattr__` on first use.
_TOOLS = {
    "load_train_config": ("bb_usd.model.train_config", "load_config"),
    "train": ("bb_usd.model.train", "train"),
    "load_checkpoint": ("bb_usd.model.checkpoint", "load_checkpoint"),
    "shipped_checkpoint": ("bb_usd.model.checkpoint", "shipped_checkpoint"),
    "sample_layouts": ("bb_usd.model.sampling_io", "write_samples"),
    "write_model_card": ("bb_usd.model.card", "write_card"),
    "EvalSettings": ("bb_usd.model.evaluate", "EvalSettings"),
    "parse_checkpoints": ("bb_usd.model.evaluate", "parse_checkpoints"),
    "evaluate": ("bb_usd.model.evaluate", "run_eval"),
    "evaluate_built": ("bb_usd.built_eval", "run_built_eval"),
    "score_planners": ("bb_usd.metrics.planner_score", "score_planners"),
    "write_planner_report": ("bb_usd.metrics.planner_score", "write_planner_report"),
    "build_dataset": ("bb_usd.dataset.build", "build_dataset"),
    "dataset_stats": ("bb_usd.dataset.build", "dataset_stats"),
    "import_layouts": ("bb_usd.dataset.importer", "import_layouts"),
}


def __getattr__(name: str):
    if name in _TOOLS:
        module, attribute = _TOOLS[name]
        return getattr(import_module(module), attribute)
    raise AttributeError(f"module 'bb_usd.api' has no attribute {name!r}")


__all__ = [
    "generate",
    "build",
    "BuildOptions",
    "open_building",
    "Building",
    "edit",
    "read_instruction",
    "regeneration_ops",
    "undo",
    "replan",
    "preview",
    "rebuild",
    "validate",
    "export",
    "generate_city",
    "SetVariant",
    "Restyle",
    "Resize",
    "Move",
    "Add",
    "Remove",
    "EditSet",
    "EditResult",
    "Instruction",
    "ValidationReport",
    "CitySummary",
    "DEFAULT_MIX",
    "read_prompts",
    "BBError",
    "InputError",
    *_TOOLS,
]


def edit(
    folder: Path | str,
    *ops: SetVariant | Restyle | Resize | Move | Add | Remove,
    instruction: str = "",
    bake_all: bool = True,
) -> EditResult:
    """Apply `ops` to the building in `folder` as one edit set (one undo step), authored into its
    edits.usda, and rebuild the geometry they change; what `bb-usd edit` does."""
    if not ops:
        raise InputError("edit: give at least one operation")
    return apply_edit_set(Path(folder), EditSet(ops=list(ops), instruction=instruction), bake_all=bake_all)


def read_instruction(
    folder: Path | str,
    instruction: str,
    *,
    planner: str = "embedding",
    llm_base_url: str | None = None,
    llm_model: str | None = None,
) -> Instruction:
    """An edit instruction in words ("make the ground-floor windows arched") read by `planner`
    against the building in `folder`: the edit operations it maps to, the categories it asks
    the layout model to regenerate (`regeneration_ops` turns them into operations), and the
    clauses it could not map. Writes nothing; `edit` applies the operations."""
    from bb_usd.planners import get_planner

    if not instruction.strip():
        raise InputError("INSTRUCTION: must not be empty")
    chosen = get_planner(planner, llm_base_url=llm_base_url, llm_model=llm_model)
    reading = chosen.instruct(instruction, open_building(Path(folder)).layout)
    if not reading.ops and not reading.regenerate:
        raise InputError(f"INSTRUCTION: nothing in {instruction!r} maps to an edit; nothing was written")
    return reading


def preview(folder: Path | str, out: Path | str | None = None, *, size: int = 512) -> Path:
    """Render the composed stage of the building (or city) in `folder` to `out` (default
    `folder/preview.png`), headless; what `bb-usd preview` does."""
    from bb_usd.city_stage import CITY_FILE
    from bb_usd.usd.preview import write_preview
    from bb_usd.usd.stage import ROOT_FILE

    folder = Path(folder)
    root = next((folder / name for name in (ROOT_FILE, CITY_FILE) if (folder / name).is_file()), None)
    if root is None:
        raise InputError(f"{folder}: no {ROOT_FILE} or {CITY_FILE} in this folder")
    return write_preview(root, Path(out) if out is not None else folder / "preview.png", size=size)
