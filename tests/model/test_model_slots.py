"""Oriented slots: the codec is exact on boxes, and a diffusion over them speaks axis-aligned
slots at every boundary (samples, known slots, energies, the losses on x̂0)."""

import numpy as np
import pytest
import torch

import bb_usd  # noqa: F401
from bb_usd.layout import Box, BoxLayout
from bb_usd.model.diffusion import GaussianDiffusion, Inpaint
from bb_usd.model.energies import EnergyGuidance
from bb_usd.model.slots import ORIENTATION, axis_aligned, oriented, reoriented
from bb_usd.model.transformer import LayoutDenoiser

from model_helpers import randomised, text_condition

# A wall along x with a window in it, and the same turned a quarter: a wall along y.
HOUSE = [
    Box(category="wall", center=(0, 0, 3), size=(10, 0.3, 6)),
    Box(category="window", center=(2, 0, 1.5), size=(1.2, 0.3, 1.4)),
    Box(category="roof", center=(0, 3, 7), size=(10, 6, 2)),
]


def house_slots(n: int = 8) -> torch.Tensor:
    unit = BoxLayout.from_metric(HOUSE)
    return torch.from_numpy(
        np.stack([unit.augmented(k).to_array(n, padding="real", rng=np.random.default_rng(k)) for k in range(8)])
    )


def test_a_box_keeps_its_width_along_its_wall_whichever_way_the_wall_runs():
    x = oriented(house_slots())
    window = x[:, 1]
    assert torch.allclose(window[:, 3], window[0, 3]) and torch.allclose(window[:, 4], window[0, 4])
    assert window[0, 3] > window[0, 4]  # along: the width, across: the depth
    assert set(window[:, ORIENTATION].tolist()) == {1.0, -1.0}


def test_hard_decoding_and_reorienting_invert_the_codec_exactly():
    x = house_slots()
    chain = oriented(x)
    assert torch.equal(axis_aligned(chain, hard=True), x)
    assert torch.equal(reoriented(axis_aligned(chain, hard=True), chain), chain)


def test_an_unsure_orientation_mixes_the_plan_sizes_only_when_soft():
    chain = oriented(house_slots())[:1].clone()
    chain[..., ORIENTATION] = 0.0
    soft, hard = axis_aligned(chain, hard=False), axis_aligned(chain, hard=True)
    assert torch.allclose(soft[..., 3], soft[..., 4])
    assert torch.equal(hard[..., 3], chain[..., 3]) and torch.equal(hard[..., 4], chain[..., 4])


def oriented_pair():
    net = randomised(LayoutDenoiser(width=32, depth=1, heads=4, oriented=True))
    return net, GaussianDiffusion(prediction="v", oriented=True)


@pytest.mark.parametrize("sampler", ["ddim", "ddpm"])
def test_an_oriented_chain_samples_axis_aligned_slots_and_keeps_known_ones_exactly(sampler):
    net, diffusion = oriented_pair()
    if sampler == "ddpm":
        diffusion = GaussianDiffusion(steps=20, prediction="v", oriented=True)
    x0 = house_slots()[:1]
    known = torch.zeros(1, 8, dtype=torch.bool)
    known[0, :3] = True
    inpaint = Inpaint(x0=x0, known=known)
    energy = EnergyGuidance(span=1.0)
    kwargs = {"inpaint": inpaint, "energy": energy, "generator": torch.Generator().manual_seed(0)}
    out = (
        diffusion.sample_ddpm(net, (1, 8, 20), text_condition(1), **kwargs)
        if sampler == "ddpm"
        else diffusion.sample_ddim(net, (1, 8, 20), text_condition(1), steps=5, **kwargs)
    )
    assert out.shape == (1, 8, 20) and torch.isfinite(out).all()
    assert torch.equal(out[known], x0[known])


def test_the_oriented_loss_trains_the_orientation_channel():
    net, diffusion = oriented_pair()
    x0 = house_slots()
    losses = diffusion.loss(net, x0, text_condition(8), attach_weight=0.05, generator=torch.Generator().manual_seed(0))
    assert set(losses) == {"box", "class", "iou", "attach", "total"}
    losses["total"].backward()
    assert net.output_proj.weight.grad[ORIENTATION].abs().sum() > 0


def test_the_opening_size_term_reads_a_window_turned_across_its_wall():
    from bb_usd.model.diffusion import opening_size_error

    x0 = house_slots()
    error, has_host = opening_size_error(x0, x0)
    assert has_host[:, 1].all() and not has_host[:, 0].any()  # the window has a host, the wall none
    assert torch.equal(error, torch.zeros_like(error))
    turned = x0.clone()
    turned[:, 1, 3], turned[:, 1, 4] = x0[:, 1, 4], x0[:, 1, 3]  # its width and depth swapped
    error, _ = opening_size_error(turned, x0)
    assert (error[:, 1, 0] > 0).all() and (error[:, 1, 1] < 0).all()  # deeper across, narrower along
    net, diffusion = oriented_pair()
    losses = diffusion.loss(
        net, x0, text_condition(8), opening_size_weight=0.02, generator=torch.Generator().manual_seed(0)
    )
    assert losses["opening_size"] > 0
