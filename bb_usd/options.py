"""What a build is asked to do: `BuildOptions`, the one frozen set of choices the CLI, the API
and the city fill in (planner, scale, slots, the model's sampling), its checks, and the
sampler settings it implies."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from bb_usd.errors import InputError
from bb_usd.layout import DEFAULT_SLOTS, MAX_SLOTS
from bb_usd.model import defaults
from bb_usd.planners import DEFAULT_PLANNER

if TYPE_CHECKING:
    from bb_usd.model.sample import SamplerSettings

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


def check_options(options: BuildOptions) -> None:
    """A one-line InputError naming the flag, for any option out of its range."""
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


def sampler_settings(options: BuildOptions) -> SamplerSettings:
    """The layout model's sampler settings the options ask for, checked (one line naming the flag)."""
    from bb_usd.model.sample import Sampler, SamplerSettings

    settings = SamplerSettings(
        # Unchecked until check() below, which rejects any other sampler with its own message.
        sampler=cast(Sampler, options.sampler),
        steps=options.steps,
        guidance=options.guidance,
        energy_guidance=options.energy_guidance,
    )
    settings.check()
    return settings
