"""The Python API: the whole pipeline as functions, wired in one place.

    prompt -> layout source -> rules -> planner -> PCG -> stage -> previews

`generate` starts from a prompt, `build` from a user's layout file. Both write the output
folder atomically: everything goes into a temporary sibling folder, which replaces `out_dir`
only once complete, so a failure never leaves a half-written building behind. Writing over an
earlier building keeps its edits.usda: user edits are never thrown away.
"""

from __future__ import annotations

import functools
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
from pxr import Usd

from bb_usd.assets.library import load_library
from bb_usd.errors import InputError
from bb_usd.files import replacing
from bb_usd.layout import DEFAULT_SLOTS, MAX_SLOTS, Box, BoxLayout, Generator, MetricLayout, RuleLayout
from bb_usd.layout_files import read_layout
from bb_usd.model import defaults
from bb_usd.pcg.build import build_geometry
from bb_usd.planners import DEFAULT_PLANNER, plan_layout
from bb_usd.prompt import parse_prompt
from bb_usd.render import save_layout_png
from bb_usd.rules import build_rule_layout, rescale_metric
from bb_usd.usd.edits import rebuild_changed
from bb_usd.usd.lock import serialised
from bb_usd.usd.preview import write_preview
from bb_usd.usd.read_stage import composed_layout, open_building
from bb_usd.usd.stage import EDITS_FILE, LAYOUT_FILE, ROOT_FILE, STYLES_FILE, write_stage, write_styles_layer

LAYOUT_SOURCES = ("model", "procedural")
MAX_CANDIDATES = 64


@dataclass(frozen=True)
class BuildOptions:
    planner: str = DEFAULT_PLANNER
    llm_base_url: str | None = None  # the openai planner only; else BB_LLM_BASE_URL
    llm_model: str | None = None  # the openai planner only; else BB_LLM_MODEL
    bake_all: bool = True
    storeys: int | None = None
    height_m: float | None = None
    slots: int = DEFAULT_SLOTS
    progress: bool = False
    preview: bool = True
    # Model layout source only: sampler, steps, guidance, energy guidance, candidates for the
    # verifier, the two-pass sampler's passes, and a checkpoint other than the shipped one.
    sampler: str = defaults.SAMPLER
    steps: int = defaults.STEPS
    guidance: float = defaults.GUIDANCE
    energy_guidance: bool = defaults.ENERGY_GUIDANCE
    candidates: int = defaults.CANDIDATES
    passes: int = defaults.PASSES
    checkpoint: Path | None = None


def _check_options(options: BuildOptions) -> None:
    if options.storeys is not None and not 1 <= options.storeys <= 200:
        raise InputError(f"--storeys: must be between 1 and 200, got {options.storeys}")
    if options.height_m is not None and not (np.isfinite(options.height_m) and options.height_m > 0):
        raise InputError(f"--height: must be a positive number of metres, got {options.height_m}")
    if not 1 <= options.slots <= MAX_SLOTS:
        raise InputError(f"--slots: must be between 1 and {MAX_SLOTS}, got {options.slots}")
    if not 1 <= options.candidates <= MAX_CANDIDATES:
        raise InputError(f"--candidates: must be between 1 and {MAX_CANDIDATES}, got {options.candidates}")
    if options.passes not in (1, 2):
        raise InputError(f"--passes: must be 1 or 2, got {options.passes}")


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


def _rule_layout_from_boxes(
    boxes: list[Box],
    *,
    prompt: str,
    seed: int | None,
    generator: Generator,
    options: BuildOptions,
    storeys: int | None = None,
    footprint: str | None = None,
) -> RuleLayout:
    boxes = rescale_metric(boxes, options.height_m, options.storeys, parse_prompt(prompt).function)
    return build_rule_layout(
        boxes, prompt=prompt, seed=seed, generator=generator, storeys=options.storeys or storeys, footprint=footprint
    )


def procedural_layout(prompt: str, seed: int, options: BuildOptions) -> RuleLayout:
    """The grammar as layout source, driven by the attributes parsed from the prompt."""
    from bb_usd.dataset.grammar import generate_building, sample_spec

    attrs = parse_prompt(prompt)
    if options.storeys is not None:
        attrs = attrs.model_copy(update={"storeys": options.storeys})
    rng = np.random.default_rng(seed)
    building = generate_building(sample_spec(rng, attrs), rng)
    metric = building.to_metric_layout()
    metric.check_slots(options.slots, "procedural layout")
    return _rule_layout_from_boxes(
        metric.boxes,
        prompt=prompt,
        seed=seed,
        generator=Generator(source="procedural", model="blocks-grammar"),
        options=options,
        storeys=building.spec.storeys,
        footprint=building.spec.footprint,
    )


@functools.cache
def shipped_model():
    """The shipped layout model, loaded once per process."""
    from bb_usd.model.checkpoint import load_checkpoint, shipped_checkpoint

    return load_checkpoint(shipped_checkpoint())


def _chosen_layout(chosen, *, prompt: str, seed: int | None, generator: Generator, storeys: int | None) -> RuleLayout:
    """The rule layout of a verifier's winner (`bb_usd.candidates.Chosen`): its settled boxes,
    with the ids they had as sampled, what the attachment step dropped and added, and the verdict."""
    settled = chosen.settled
    return build_rule_layout(
        settled.boxes,
        prompt=prompt,
        seed=seed,
        generator=generator,
        storeys=storeys,
        box_indices=settled.source_index,
        dropped=settled.dropped,
        added=settled.added,
        verdict=chosen.verdict,
    )


def model_layout(prompt: str, seed: int, options: BuildOptions) -> RuleLayout:
    """The verifier's best of `options.candidates` layouts sampled by the diffusion model, put
    into metres by the metric-scale rule (a storey count stated in the prompt counts as
    --storeys) and settled by the attachment step; what it dropped is recorded."""
    from bb_usd.candidates import best_layouts
    from bb_usd.model.checkpoint import load_checkpoint
    from bb_usd.model.sample import Sampler, SamplerSettings

    settings = SamplerSettings(
        # Unchecked until check() below, which rejects any other sampler with its own message.
        sampler=cast(Sampler, options.sampler),
        steps=options.steps,
        guidance=options.guidance,
        energy_guidance=options.energy_guidance,
    )
    settings.check()
    model = load_checkpoint(options.checkpoint) if options.checkpoint else shipped_model()
    chosen = best_layouts(
        model,
        [prompt],
        candidates=options.candidates,
        seed=seed,
        settings=settings,
        height_m=options.height_m,
        storeys=options.storeys,
        passes=options.passes,
    )[0]
    generator = Generator(source="model", model=f"bb-usd-layout/{model.family}", checkpoint=model.sha256[:12])
    return _chosen_layout(chosen, prompt=prompt, seed=seed, generator=generator, storeys=options.storeys)


def generate(
    prompt: str, out_dir: Path, *, seed: int = 0, layout_source: str = "model", options: BuildOptions = BuildOptions()
) -> Path:
    """Text prompt -> a layered USD building in `out_dir`. Returns the root layer's path."""
    _check_options(options)
    if not prompt.strip():
        raise InputError("PROMPT: must not be empty")
    if not any(character.isalnum() for character in prompt):
        # control characters or punctuation alone: nothing to generate from, so say so
        raise InputError("PROMPT: holds no words (only punctuation, symbols or control characters)")
    if layout_source not in LAYOUT_SOURCES:
        raise InputError(f"--layout-source: unknown source {layout_source!r} (available: {', '.join(LAYOUT_SOURCES)})")
    _check_out_dir(Path(out_dir))
    source = model_layout if layout_source == "model" else procedural_layout
    layout = source(prompt, seed, options)
    return write_building(layout, Path(out_dir), options)


def completed_layout(source: MetricLayout, options: BuildOptions) -> RuleLayout:
    """A user's boxes held fixed and completed by the model (the verifier's best of
    `options.candidates`), settled around them."""
    from bb_usd.candidates import best_completion
    from bb_usd.model.checkpoint import load_checkpoint
    from bb_usd.model.sample import Sampler, SamplerSettings

    settings = SamplerSettings(
        # Unchecked until check() below, which rejects any other sampler with its own message.
        sampler=cast(Sampler, options.sampler),
        steps=options.steps,
        guidance=options.guidance,
        energy_guidance=options.energy_guidance,
    )
    settings.check()
    model = load_checkpoint(options.checkpoint) if options.checkpoint else shipped_model()
    held = rescale_metric(list(source.boxes), options.height_m, options.storeys, parse_prompt(source.prompt).function)
    chosen = best_completion(
        model, held, source.prompt, candidates=options.candidates, seed=source.seed or 0, settings=settings
    )
    generator = Generator(
        source="model", model=f"bb-usd-layout/{model.family}+completion", checkpoint=model.sha256[:12]
    )
    return _chosen_layout(chosen, prompt=source.prompt, seed=source.seed, generator=generator, storeys=options.storeys)


def regeneration_ops(folder: Path, categories: str, *, seed: int, options: BuildOptions) -> list:
    """The edit operations that regenerate `categories` ("window,door") of the building in
    `folder` with the rest of its composed stage held; what was left out is said on stderr."""
    import sys

    from bb_usd.model.checkpoint import load_checkpoint
    from bb_usd.model.sample import Sampler, SamplerSettings
    from bb_usd.regeneration import parse_categories, regenerate_ops

    chosen = parse_categories(categories)
    _check_options(options)
    settings = SamplerSettings(
        # Unchecked until check() below, which rejects any other sampler with its own message.
        sampler=cast(Sampler, options.sampler),
        steps=options.steps,
        guidance=options.guidance,
        energy_guidance=options.energy_guidance,
    )
    settings.check()
    layout = open_building(Path(folder)).layout
    model = load_checkpoint(options.checkpoint) if options.checkpoint else shipped_model()
    ops, left_out = regenerate_ops(layout, chosen, model, seed=seed, settings=settings, candidates=options.candidates)
    for dropped in left_out:
        print(f"left out {dropped.id}: {dropped.reason}", file=sys.stderr)
    return ops


def build(layout_path: Path, out_dir: Path, *, options: BuildOptions = BuildOptions(), complete: bool = False) -> Path:
    """A user's box layout (metres) or RuleLayout JSON -> a layered USD building in `out_dir`.
    With `complete`, the user's boxes are held fixed and the model fills in the rest."""
    _check_options(options)
    _check_out_dir(Path(out_dir))
    source = read_layout(Path(layout_path))
    if complete:
        if not isinstance(source, MetricLayout):
            raise InputError(f'{layout_path}: --complete needs a box layout ({{"boxes": [...]}}), not a RuleLayout')
        source.check_slots(options.slots, str(layout_path))
        layout = completed_layout(source, options)
    elif isinstance(source, MetricLayout):
        source.check_slots(options.slots, str(layout_path))
        layout = _rule_layout_from_boxes(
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
