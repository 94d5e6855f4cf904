"""Sampling layouts from a trained model: batched across prompts, reproducible from a seed.

The decoded layouts are in the unit cube (`BoxLayout` with scale 1); `bb_usd.rules.recover_metres`
turns them into metres by the metric-scale rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np
import torch

from bb_usd.errors import InputError
from bb_usd.layout import BoxLayout
from bb_usd.model import defaults
from bb_usd.model.attributes import prompt_attribute_indices
from bb_usd.model.checkpoint import LoadedModel
from bb_usd.model.defaults import Sampler
from bb_usd.model.diffusion import Condition, Inpaint
from bb_usd.model.energies import EnergyGuidance
from bb_usd.model.text import text_encoder

if TYPE_CHECKING:
    from bb_usd.model.atiss import ATISSModel


@dataclass(frozen=True)
class SamplerSettings:
    sampler: Sampler = defaults.SAMPLER
    steps: int = defaults.STEPS
    guidance: float = defaults.GUIDANCE
    energy_guidance: bool = defaults.ENERGY_GUIDANCE
    temperature: float = 1.0  # ATISS only

    def energy(self) -> EnergyGuidance | None:
        if not self.energy_guidance:
            return None
        return EnergyGuidance(
            weights=dict(defaults.ENERGY_WEIGHTS), span=defaults.ENERGY_SPAN, iterations=defaults.ENERGY_ITERATIONS
        )

    def check(self) -> None:
        if self.sampler not in ("ddpm", "ddim"):
            raise InputError(f"--sampler: must be ddpm or ddim, got {self.sampler!r}")
        if not 1 <= self.steps <= 1000:
            raise InputError(f"--steps: must be between 1 and 1000, got {self.steps}")
        if not (np.isfinite(self.guidance) and 0 <= self.guidance <= 20):
            raise InputError(f"--guidance: must be between 0 and 20, got {self.guidance}")


def prompt_condition(model: LoadedModel, prompts: list[str]) -> Condition:
    """The prompts' text tokens and, for a model that takes them, the attributes the prompt
    parser reads from the same text: a user types text, nothing else."""
    text = text_encoder().encode(prompts)
    if not getattr(model.network, "takes_attributes", False):
        return text
    return Condition(tokens=text.tokens, mask=text.mask, attributes=prompt_attribute_indices(prompts))


def run_sampler(
    model: LoadedModel,
    cond: Condition,
    settings: SamplerSettings,
    generator: torch.Generator,
    inpaint: Inpaint | None = None,
) -> torch.Tensor:
    shape = (cond.tokens.shape[0], model.n_slots, 20)
    if model.diffusion is None:
        if inpaint is not None:
            raise InputError("inpainting needs a diffusion model, not the autoregressive baseline")
        # The one family without a diffusion is the autoregressive ATISS baseline.
        return cast("ATISSModel", model.network).sample(
            cond, model.n_slots, generator=generator, temperature=settings.temperature
        )
    if settings.sampler == "ddpm":
        return model.diffusion.sample_ddpm(
            model.network,
            shape,
            cond,
            guidance=settings.guidance,
            energy=settings.energy(),
            inpaint=inpaint,
            generator=generator,
        )
    return model.diffusion.sample_ddim(
        model.network,
        shape,
        cond,
        steps=settings.steps,
        guidance=settings.guidance,
        energy=settings.energy(),
        inpaint=inpaint,
        generator=generator,
    )


def decode(slots: torch.Tensor) -> list[BoxLayout]:
    return [BoxLayout.from_array(row.float().numpy(), scale_m=1.0, origin_m=(0.5, 0.5, 0.5)) for row in slots]


def sample_layouts(
    model: LoadedModel,
    prompts: list[str],
    *,
    n_per_prompt: int = 1,
    seed: int = 0,
    settings: SamplerSettings = SamplerSettings(),
    batch_size: int = 64,
) -> list[list[BoxLayout]]:
    """`n_per_prompt` layouts for every prompt, batched across prompts."""
    settings.check()
    generator = torch.Generator().manual_seed(seed)
    flat = [p for p in prompts for _ in range(n_per_prompt)]
    layouts: list[BoxLayout] = []
    for start in range(0, len(flat), batch_size):
        chunk = flat[start : start + batch_size]
        layouts.extend(decode(run_sampler(model, prompt_condition(model, chunk), settings, generator)))
    return [layouts[i * n_per_prompt : (i + 1) * n_per_prompt] for i in range(len(prompts))]


def regenerate(
    model: LoadedModel,
    layout: BoxLayout,
    keep: list[int],
    prompt: str,
    *,
    seed: int = 0,
    settings: SamplerSettings = SamplerSettings(),
    n: int = 1,
) -> list[BoxLayout]:
    """Inpainting: hold the boxes at indices `keep` fixed and sample everything else, `n` times
    in one batch, in the layout's own normalised frame (completion, "regenerate the windows").
    The held boxes come first in each result, in the order of `keep`."""
    settings.check()
    if len(layout.boxes) > model.n_slots:
        raise InputError(f"layout: {len(layout.boxes)} boxes do not fit in {model.n_slots} slots")
    for index in keep:
        if not 0 <= index < len(layout.boxes):
            raise InputError(f"keep: box index {index} is out of range 0..{len(layout.boxes) - 1}")
    held = BoxLayout(boxes=[layout.boxes[i] for i in keep], scale_m=layout.scale_m, origin_m=layout.origin_m)
    known = torch.zeros(n, model.n_slots, dtype=torch.bool)
    known[:, : len(keep)] = True
    x0 = torch.from_numpy(held.to_array(model.n_slots, padding="zero"))[None].expand(n, -1, -1).contiguous()
    generator = torch.Generator().manual_seed(seed)
    slots = run_sampler(model, prompt_condition(model, [prompt] * n), settings, generator, Inpaint(x0=x0, known=known))
    return [
        BoxLayout(boxes=decoded.boxes, scale_m=layout.scale_m, origin_m=layout.origin_m) for decoded in decode(slots)
    ]
