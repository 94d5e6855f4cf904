"""The guidance energies: zero on the grammar's buildings, positive where a box is out of place,
and lowered by their own correction step."""

import numpy as np
import pytest
import torch

from bb_usd.dataset.grammar import generate_building, sample_spec
from bb_usd.layout import Box, BoxLayout
from bb_usd.model.energies import ENERGY_NAMES, EnergyGuidance, metres_per_unit, slot_energies


def _slots(boxes: list[Box]) -> tuple[torch.Tensor, torch.Tensor]:
    layout = BoxLayout.from_metric(boxes)
    slots = torch.from_numpy(layout.to_array(64, padding="zero"))[None]
    return slots, torch.tensor([layout.scale_m], dtype=torch.float32)


def _grammar(i: int) -> list[Box]:
    rng = np.random.default_rng([11, i])
    return [
        Box(category=b.category, center=b.center, size=b.size)
        for b in generate_building(sample_spec(rng, None), rng).boxes
    ]


def _house(*extra: Box) -> list[Box]:
    return [
        Box(category="wall", center=(0, -4, 3), size=(10, 0.3, 6)),
        Box(category="wall", center=(0, 4, 3), size=(10, 0.3, 6)),
        Box(category="wall", center=(-5, 0, 3), size=(0.3, 8, 6)),
        Box(category="wall", center=(5, 0, 3), size=(0.3, 8, 6)),
        Box(category="roof", center=(0, 0, 6.2), size=(10.4, 8.4, 0.4)),
        Box(category="door", center=(-2, -4, 1.05), size=(1.0, 0.3, 2.1)),
        *extra,
    ]


@pytest.mark.parametrize("i", range(40))
def test_energies_vanish_on_grammar_buildings(i):
    slots, scale = _slots(_grammar(i))
    energies = slot_energies(slots, scale)
    for name in ENERGY_NAMES:
        assert energies[name].item() < 1e-4, (name, energies[name].item())


def test_a_window_in_front_of_its_facade_costs_its_distance_squared():
    slots, scale = _slots(_house(Box(category="window", center=(2, -6, 3.5), size=(1.2, 0.3, 1.4))))
    attachment = slot_energies(slots, scale)["attachment"].item()
    # 2 m out of the slab's centre, 0.15 m of half-thickness and the 2 cm tolerance inside it.
    assert attachment == pytest.approx((2 - 0.15 - 0.02) ** 2, rel=1e-3)


def test_a_hovering_chimney_and_an_interpenetrating_pair_cost_something():
    hovering = Box(category="chimney", center=(3, 0, 9.0), size=(0.8, 0.8, 1.5))
    slots, scale = _slots(_house(hovering))
    assert slot_energies(slots, scale)["support"].item() > 1.0
    balcony = Box(category="balcony", center=(2, -4.9, 3.0), size=(3, 1.5, 0.2))
    clash = Box(category="awning", center=(2.2, -4.9, 3.0), size=(3, 1.5, 0.4))
    slots, scale = _slots(_house(balcony, clash))
    # They interpenetrate 0.2 m deep along z (the balcony slab's thickness), their shallowest axis.
    assert slot_energies(slots, scale)["overlap"].item() == pytest.approx((0.2 - 0.02) ** 2, rel=1e-3)


def test_the_scale_comes_from_the_doors():
    slots, scale = _slots(_house())
    assert metres_per_unit(slots).item() == pytest.approx(scale.item(), rel=1e-3)


def test_the_correction_step_lowers_every_energy_and_keeps_known_slots():
    torch.manual_seed(0)
    slots, scale = _slots(_grammar(3))
    real = slots[..., 6:].argmax(-1) != 13
    noisy = slots.clone()
    noisy[..., :6] += 0.02 * torch.randn_like(noisy[..., :6]) * real[..., None]
    before = slot_energies(noisy)
    known = torch.zeros(real.shape, dtype=torch.bool)
    known[0, :4] = True
    corrected = EnergyGuidance(iterations=4).correct(noisy, known)
    after = slot_energies(corrected)
    assert all(before[name].item() > 0 for name in ENERGY_NAMES)
    for name in ENERGY_NAMES:
        assert after[name].item() < before[name].item() or before[name].item() == 0, name
    assert torch.equal(corrected[0, :4], noisy[0, :4])
    assert torch.equal(corrected[..., 6:], noisy[..., 6:])


@pytest.mark.parametrize("sampler", ["ddim", "ddpm"])
def test_guided_sampling_lowers_the_energies_and_keeps_inpainted_slots(sampler):
    from bb_usd.model.diffusion import GaussianDiffusion, Inpaint
    from bb_usd.model.transformer import LayoutDenoiser

    from model_helpers import randomised, text_condition

    net = randomised(LayoutDenoiser(width=32, depth=1, heads=4))
    diffusion = GaussianDiffusion(steps=50) if sampler == "ddpm" else GaussianDiffusion()
    slots, _ = _slots(_grammar(5))
    x0 = slots[:, :16].expand(4, -1, -1).contiguous()
    known = torch.zeros(4, 16, dtype=torch.bool)
    known[:, :3] = True
    energy = EnergyGuidance(span=0.5, iterations=3)

    def run(guide):
        kwargs = {
            "inpaint": Inpaint(x0=x0, known=known),
            "energy": guide,
            "generator": torch.Generator().manual_seed(3),
        }
        if sampler == "ddpm":
            return diffusion.sample_ddpm(net, (4, 16, 20), text_condition(4), **kwargs)
        return diffusion.sample_ddim(net, (4, 16, 20), text_condition(4), steps=20, **kwargs)

    plain, guided = run(None), run(energy)
    assert torch.equal(guided[known], x0[known])
    total = lambda out: sum(v.sum() for v in slot_energies(out).values()).item()  # noqa: E731
    assert total(guided) < total(plain)
