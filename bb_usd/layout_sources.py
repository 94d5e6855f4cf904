"""Where a building's layout comes from, by the name `generate --layout-source` takes:

* `model`: the verifier's best of `options.candidates` layouts sampled by the diffusion model,
  put into metres by the metric-scale rule and settled by the attachment step;
* `procedural`: the Blocks shape grammar (`bb_usd.dataset.grammar`, the dataset's generator),
  driven by the attributes parsed from the prompt.

`build` has two more: a user's boxes (`layout_from_boxes`) and those boxes held fixed and
completed by the model (`completed_layout`, `build --complete`). Each returns a RuleLayout with
its `Generator` recorded; nothing here writes a file."""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from bb_usd.layout import Box, Generator, MetricLayout, RuleLayout, Style
from bb_usd.options import BuildOptions, sampler_settings
from bb_usd.prompt import parse_prompt
from bb_usd.rules import build_rule_layout, rescale_metric


@functools.cache
def shipped_model():
    """The shipped layout model, loaded once per process."""
    from bb_usd.model.checkpoint import load_checkpoint, shipped_checkpoint

    return load_checkpoint(shipped_checkpoint())


def layout_model(options: BuildOptions):
    """The checkpoint the options name, else the shipped model."""
    from bb_usd.model.checkpoint import load_checkpoint

    return load_checkpoint(options.checkpoint) if options.checkpoint else shipped_model()


def layout_from_boxes(
    boxes: list[Box],
    *,
    prompt: str,
    seed: int | None,
    generator: Generator,
    options: BuildOptions,
    storeys: int | None = None,
    footprint: str | None = None,
) -> RuleLayout:
    """Boxes in metres, rescaled to the options' height or storeys, as a RuleLayout."""
    boxes = rescale_metric(boxes, options.height_m, options.storeys, parse_prompt(prompt).function)
    return build_rule_layout(
        boxes, prompt=prompt, seed=seed, generator=generator, storeys=options.storeys or storeys, footprint=footprint
    )


# The grammar's style labels the layout keeps; the planner styles everything else. A bay stands
# out of its wall, so it is the layout's shape rather than a look, and no planner infers it
# from a window's box (size retrieval never picks it).
GRAMMAR_STYLES_KEPT = {("window", "bay")}
GRAMMAR_RATIONALE = "the grammar's own choice: a Victorian front's ground-floor windows stand out as bays"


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
    layout = layout_from_boxes(
        metric.boxes,
        prompt=prompt,
        seed=seed,
        generator=Generator(source="procedural", model="blocks-grammar"),
        options=options,
        storeys=building.spec.storeys,
        footprint=building.spec.footprint,
    )
    kept = {}
    for comp in layout.components:
        label = building.boxes[comp.box_index] if comp.box_index is not None else None
        if label is None or label.style is None or label.material is None:
            continue
        if (label.category, label.style) in GRAMMAR_STYLES_KEPT:
            style = Style(family=label.style, material=label.material, source="grammar", rationale=GRAMMAR_RATIONALE)
            kept[comp.id] = comp.model_copy(update={"style": style})
    return layout.model_copy(update={"components": [kept.get(c.id, c) for c in layout.components]})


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

    settings = sampler_settings(options)
    model = layout_model(options)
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


def completed_layout(source: MetricLayout, options: BuildOptions) -> RuleLayout:
    """A user's boxes held fixed and completed by the model (the verifier's best of
    `options.candidates`), settled around them."""
    from bb_usd.candidates import best_completion

    settings = sampler_settings(options)
    model = layout_model(options)
    held = rescale_metric(list(source.boxes), options.height_m, options.storeys, parse_prompt(source.prompt).function)
    chosen = best_completion(
        model, held, source.prompt, candidates=options.candidates, seed=source.seed or 0, settings=settings
    )
    generator = Generator(
        source="model", model=f"bb-usd-layout/{model.family}+completion", checkpoint=model.sha256[:12]
    )
    return _chosen_layout(chosen, prompt=source.prompt, seed=source.seed, generator=generator, storeys=options.storeys)


LAYOUT_SOURCES: dict[str, Callable[[str, int, BuildOptions], RuleLayout]] = {
    "model": model_layout,
    "procedural": procedural_layout,
}
