"""Training batches from a Blocks dataset split: slot arrays with padding redrawn every load.

Each building is normalised into the unit cube once and its 8 augmentations (4 quarter turns
about z x mirror) are precomputed. A batch draws buildings, an augmentation and one of the
building's descriptions at random; padding slots are filled fresh each time: PadReal copies l
and s of the building's own real boxes (class `empty`), zero padding (DiffuScene's) leaves them
at 0.

Every draw then shuffles all slots, padding included, for every family. The grammar writes a
building's boxes in one canonical order (outer walls first, then floors, doors, windows); left
in that order, slot i carries its category, and any model with a per-slot embedding (the
DiffuScene-style U-Net) reads the order instead of the boxes.

Each draw also carries the attribute indices the prompt parser reads from the drawn description
(`bb_usd.model.attributes`), with attributes dropped for classifier-free guidance: each one on
its own with probability `attribute_drop`, and all together with probability
`attributes_drop` (the denoiser drops them with the text, too).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import torch

from bb_usd.layout import EMPTY_INDEX, SLOT_DIM, BoxLayout
from bb_usd.model.attributes import NOT_STATED, attribute_indices
from bb_usd.model.diffusion import Condition
from bb_usd.model.text import pad_tokens
from bb_usd.prompt import parse_prompt

Padding = Literal["real", "zero"]


@dataclass(frozen=True)
class TrainingBuilding:
    slots: tuple[np.ndarray, ...]  # 8 augmentations, each (n_real, 20) in network space
    texts: tuple[str, ...]


def prepare(records, n_slots: int) -> list[TrainingBuilding]:
    """Records of `bb_usd.dataset.build.load_split` -> normalised, augmented slot arrays."""
    buildings = []
    for record in records:
        unit = BoxLayout.from_metric([b.to_box() for b in record.boxes])
        if len(unit.boxes) > n_slots:
            continue
        n = len(unit.boxes)
        slots = tuple(unit.augmented(k).to_array(n, padding="zero")[:n] for k in range(8))
        buildings.append(TrainingBuilding(slots=slots, texts=tuple(record.texts)))
    return buildings


class LayoutBatches:
    """An endless stream of (x0, condition) batches, reproducible from `seed`."""

    def __init__(
        self,
        buildings: list[TrainingBuilding],
        tokens: dict[str, torch.Tensor],
        *,
        n_slots: int,
        padding: Padding,
        seed: int,
        augment: bool = True,
        attribute_drop: float = 0.0,
        attributes_drop: float = 0.0,
    ):
        if not buildings:
            raise ValueError("no training buildings")
        self.buildings = buildings
        self.tokens = tokens
        self.n_slots = n_slots
        self.padding = padding
        self.augment = augment
        self.attribute_drop = attribute_drop
        self.attributes_drop = attributes_drop
        self.attributes = {text: attribute_indices(parse_prompt(text)) for b in buildings for text in b.texts}
        self.rng = np.random.default_rng(seed)

    def slots(self, building: TrainingBuilding, k: int) -> np.ndarray:
        real = building.slots[k]
        n = real.shape[0]
        out = np.zeros((self.n_slots, SLOT_DIM), dtype=np.float32)
        out[:, 6:] = -1.0
        out[:n] = real
        out[n:, 6 + EMPTY_INDEX] = 1.0
        if self.padding == "real" and n < self.n_slots:
            donors = self.rng.integers(0, n, size=self.n_slots - n)
            out[n:, :6] = real[donors, :6]
        return out[self.rng.permutation(self.n_slots)]

    def dropped(self, indices: np.ndarray) -> np.ndarray:
        keep = self.rng.random(indices.shape) >= self.attribute_drop
        if self.rng.random() < self.attributes_drop:
            keep[:] = False
        return np.where(keep, indices, NOT_STATED)

    def next(self, batch_size: int) -> tuple[torch.Tensor, Condition]:
        picks = self.rng.integers(0, len(self.buildings), size=batch_size)
        augs = self.rng.integers(0, 8, size=batch_size) if self.augment else np.zeros(batch_size, dtype=int)
        x0, texts, attributes = [], [], []
        for i, k in zip(picks, augs):
            building = self.buildings[i]
            x0.append(self.slots(building, int(k)))
            text = building.texts[int(self.rng.integers(0, len(building.texts)))]
            texts.append(text)
            attributes.append(self.dropped(self.attributes[text]))
        text_cond = pad_tokens([self.tokens[t] for t in texts])
        return torch.from_numpy(np.stack(x0)), Condition(
            tokens=text_cond.tokens, mask=text_cond.mask, attributes=torch.from_numpy(np.stack(attributes))
        )

    def state(self) -> Mapping[str, Any]:
        return self.rng.bit_generator.state

    def restore(self, state: dict) -> None:
        self.rng.bit_generator.state = state
