"""The Python API: the whole pipeline as functions, wired in one place.

    prompt -> layout source -> rules -> planner -> PCG -> stage -> previews

The layout sources are in `layout_sources.py`, the options every verb takes in `options.py`.

`generate` starts from a prompt, `build` from a user's layout file. Both write the output
folder atomically: everything goes into a temporary sibling folder, which replaces `out_dir`
only once complete, so a failure never leaves a half-written building behind. Writing over an
earlier building keeps its edits.usda: user edits are never thrown away.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from pxr import Usd

from bb_usd.assets.library import load_library
from bb_usd.errors import InputError
from bb_usd.files import replacing
from bb_usd.layout import Box, BoxLayout, Generator, MetricLayout, RuleLayout
from bb_usd.layout_files import read_layout
from bb_usd.layout_sources import LAYOUT_SOURCES, completed_layout, layout_from_boxes, layout_model
from bb_usd.options import BuildOptions, check_options, sampler_settings
from bb_usd.pcg.build import build_geometry
from bb_usd.planners import plan_layout
from bb_usd.render import save_layout_png
from bb_usd.usd.edits import rebuild_changed
from bb_usd.usd.lock import serialised
from bb_usd.usd.preview import write_preview
from bb_usd.usd.read_stage import composed_layout, open_building
from bb_usd.usd.stage import EDITS_FILE, LAYOUT_FILE, ROOT_FILE, STYLES_FILE, write_stage, write_styles_layer


def _check_out_dir(out_dir: Path) -> None:
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out: {out_dir} is a file, expected a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not (out_dir / ROOT_FILE).exists():
        raise InputError(f"--out: {out_dir} is not empty and holds no bb-usd building; use an empty folder")


def _publish(tmp: Path, out_dir: Path) -> None:
    """Swap the finished temporary folder into place."""
    if out_dir.exists():
        old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
        os.replace(out_dir, old)
        try:
            os.replace(tmp, out_dir)
        except BaseException:
            os.replace(old, out_dir)  # the building as it was, not a gap where it stood
            raise
        shutil.rmtree(old)
    else:
        os.replace(tmp, out_dir)


def write_building(layout: RuleLayout, out_dir: Path, options: BuildOptions) -> Path:
    """Plan styles, build geometry, write the stage and previews into `out_dir`."""
    out_dir = Path(out_dir)
    _check_out_dir(out_dir)
    library = load_library()
    styled = plan_layout(options.planner, layout, llm_base_url=options.llm_base_url, llm_model=options.llm_model)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.tmp-", dir=out_dir.parent))
    try:
        kept_edits = (out_dir / EDITS_FILE).is_file()  # a user's edits survive a regeneration
        if kept_edits:
            shutil.copy2(out_dir / EDITS_FILE, tmp / EDITS_FILE)
        geometry = build_geometry(tmp, styled, library, bake_all=options.bake_all, progress=options.progress)
        write_stage(tmp, styled, library, geometry, name=out_dir.name or "building")
        if kept_edits:  # rebuild what they change; a fresh building's payloads are all current
            rebuild_changed(open_building(tmp), bake_all=options.bake_all)
        (tmp / "layout.json").write_text(styled.to_json(), encoding="utf-8")
        if options.preview:
            boxes = [Box(category=c.category, center=c.center_m, size=c.size_m) for c in styled.components]
            save_layout_png(BoxLayout.from_metric(boxes), tmp / "layout.png", view="oblique", size=512)
            write_preview(tmp / ROOT_FILE, tmp / "preview.png")
        _publish(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir / ROOT_FILE


@serialised
def replan(out_dir: Path, options: BuildOptions = BuildOptions()) -> Path:
    """Re-plan a building's styles with `options.planner`: styles.usda is rewritten (atomically)
    from the generated layout alone; layout.usda, edits.usda and the payloads are not touched."""
    building = open_building(Path(out_dir))
    layout_stage = Usd.Stage.Open(str(building.folder / LAYOUT_FILE), Usd.Stage.LoadNone)
    generated, _ = composed_layout(layout_stage)
    unstyled = generated.model_copy(
        update={"components": [c.model_copy(update={"style": None}) for c in generated.components]}
    )
    styled = plan_layout(options.planner, unstyled, llm_base_url=options.llm_base_url, llm_model=options.llm_model)
    target = building.folder / STYLES_FILE
    with replacing(target) as tmp:
        write_styles_layer(tmp, styled)
    return target


def generate(
    prompt: str, out_dir: Path, *, seed: int = 0, layout_source: str = "model", options: BuildOptions = BuildOptions()
) -> Path:
    """Text prompt -> a layered USD building in `out_dir`. Returns the root layer's path."""
    check_options(options)
    if not prompt.strip():
        raise InputError("PROMPT: must not be empty")
    if not any(character.isalnum() for character in prompt):
        # control characters or punctuation alone: nothing to generate from, so say so
        raise InputError("PROMPT: holds no words (only punctuation, symbols or control characters)")
    if layout_source not in LAYOUT_SOURCES:
        raise InputError(f"--layout-source: unknown source {layout_source!r} (available: {', '.join(LAYOUT_SOURCES)})")
    _check_out_dir(Path(out_dir))
    layout = LAYOUT_SOURCES[layout_source](prompt, seed, options)
    return write_building(layout, Path(out_dir), options)


def regeneration_ops(folder: Path, categories: str, *, seed: int, options: BuildOptions) -> list:
    """The edit operations that regenerate `categories` ("window,door") of the building in
    `folder` with the rest of its composed stage held; what was left out is said on stderr."""
    import sys

    from bb_usd.regeneration import parse_categories, regenerate_ops

    chosen = parse_categories(categories)
    check_options(options)
    settings = sampler_settings(options)
    layout = open_building(Path(folder)).layout
    model = layout_model(options)
    ops, left_out = regenerate_ops(layout, chosen, model, seed=seed, settings=settings, candidates=options.candidates)
    for dropped in left_out:
        print(f"left out {dropped.id}: {dropped.reason}", file=sys.stderr)
    return ops


def build(layout_path: Path, out_dir: Path, *, options: BuildOptions = BuildOptions(), complete: bool = False) -> Path:
    """A user's box layout (metres) or RuleLayout JSON -> a layered USD building in `out_dir`.
    With `complete`, the user's boxes are held fixed and the model fills in the rest."""
    check_options(options)
    _check_out_dir(Path(out_dir))
    source = read_layout(Path(layout_path))
    if complete:
        if not isinstance(source, MetricLayout):
            raise InputError(f'{layout_path}: --complete needs a box layout ({{"boxes": [...]}}), not a RuleLayout')
        source.check_slots(options.slots, str(layout_path))
        layout = completed_layout(source, options)
    elif isinstance(source, MetricLayout):
        source.check_slots(options.slots, str(layout_path))
        layout = layout_from_boxes(
            list(source.boxes),
            prompt=source.prompt,
            seed=source.seed,
            generator=Generator(source="user"),
            options=options,
        )
    else:
        if len(source.components) > options.slots:
            raise InputError(
                f"{layout_path}: components: {len(source.components)} components do not fit in {options.slots} slots"
            )
        layout = source
    return write_building(layout, Path(out_dir), options)
