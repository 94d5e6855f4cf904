"""What the prompt states, as conditioning tokens for the denoiser (beyond the paper).

The prompt parser (`bb_usd.prompt.parse_prompt`) reads storeys, roof kind, function, footprint,
balconies, chimneys, porch and stair. Each becomes one integer index per attribute, with index 0
meaning "not stated"; the denoiser embeds every index as one extra cross-attention token beside
the MiniLM tokens.

- Training reads the attributes from the training description with the same parser, so the
  model learns exactly what inference will give it: a user types text, nothing else.
- Dropping an attribute is writing its index 0, so a dropped attribute and a not-stated one are
  the same token by construction (tested).
- Counts are clamped into their vocabulary (more than MAX_STOREYS storeys reads as
  MAX_STOREYS): the top bucket means "that many or more".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from bb_usd.prompt import FOOTPRINTS, FUNCTIONS, ROOF_KINDS, PromptAttributes, parse_prompt

NOT_STATED = 0
MAX_STOREYS = 16
MAX_COUNT = 8  # balconies, chimneys

# name -> number of indices, "not stated" included.
VOCAB: dict[str, int] = {
    "storeys": 1 + MAX_STOREYS,  # 1..16
    "roof": 1 + len(ROOF_KINDS),
    "function": 1 + len(FUNCTIONS),
    "footprint": 1 + len(FOOTPRINTS),
    "balconies": 2 + MAX_COUNT,  # 0..8: "no balconies" is stated, unlike None
    "chimneys": 2 + MAX_COUNT,
    "has_porch": 3,  # false, true
    "has_stair": 3,
}
NAMES: tuple[str, ...] = tuple(VOCAB)


def _index(name: str, value: int | str | None) -> int:
    if value is None:
        return NOT_STATED
    if name == "storeys":
        return min(int(value), MAX_STOREYS)
    if name in ("balconies", "chimneys"):
        return 1 + min(int(value), MAX_COUNT)
    if name in ("has_porch", "has_stair"):
        return 1 + int(bool(value))
    vocabulary = {"roof": ROOF_KINDS, "function": FUNCTIONS, "footprint": FOOTPRINTS}[name]
    return 1 + vocabulary.index(value)


def attribute_indices(attributes: PromptAttributes) -> np.ndarray:
    """(len(NAMES),) int64 indices of one prompt's stated attributes."""
    return np.array([_index(name, getattr(attributes, name)) for name in NAMES], dtype=np.int64)


def prompt_attribute_indices(prompts: Sequence[str]) -> torch.Tensor:
    """(B, len(NAMES)) indices for prompts, read by the prompt parser alone."""
    if not prompts:
        return torch.zeros(0, len(NAMES), dtype=torch.long)
    return torch.from_numpy(np.stack([attribute_indices(parse_prompt(p)) for p in prompts]))
