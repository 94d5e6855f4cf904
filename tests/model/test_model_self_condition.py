"""Self-conditioning: the denoiser reads its own x̂0 from the step before."""

import pytest
import torch

import bb_usd  # noqa: F401
from bb_usd.model.diffusion import GaussianDiffusion
from bb_usd.model.transformer import LayoutDenoiser

from model_helpers import randomised, text_condition


def _slots(batch: int = 2, n: int = 12, seed: int = 0) -> torch.Tensor:
    return torch.randn(batch, n, 20, generator=torch.Generator().manual_seed(seed)).clamp(-1, 1)


def test_a_fresh_network_ignores_its_previous_estimate():
    # Zero-initialised, so training starts from the network without self-conditioning.
    net = LayoutDenoiser(width=32, depth=2, heads=4, self_condition=True)
    torch.nn.init.normal_(net.output_proj.weight)
    x, cond, t = _slots(), text_condition(2), torch.tensor([5, 600])
    assert torch.equal(net(x, t, cond.tokens, cond.mask), net(x, t, cond.tokens, cond.mask, previous=_slots(seed=1)))


def test_no_previous_estimate_reads_as_an_all_zero_one_and_another_moves_the_output():
    net = randomised(LayoutDenoiser(width=32, depth=2, heads=4, self_condition=True))
    x, cond, t = _slots(), text_condition(2), torch.tensor([5, 600])
    none = net(x, t, cond.tokens, cond.mask)
    assert torch.allclose(none, net(x, t, cond.tokens, cond.mask, previous=torch.zeros_like(x)))
    assert not torch.allclose(none, net(x, t, cond.tokens, cond.mask, previous=_slots(seed=1)))


def test_the_loss_trains_the_previous_estimate_path():
    net = randomised(LayoutDenoiser(width=32, depth=2, heads=4, self_condition=True)).train()
    # A fixed batch (t given) self-conditions every row, as the sampler does after its first step.
    losses = GaussianDiffusion(prediction="v").loss(
        net,
        _slots(batch=4),
        text_condition(4),
        t=torch.tensor([10, 200, 500, 900]),
        generator=torch.Generator().manual_seed(0),
    )
    losses["total"].backward()
    assert net.previous_proj.weight.grad.abs().sum() > 0


class _Recorder(torch.nn.Module):
    """A self-conditioning denoiser that predicts a fixed v and records what it was given."""

    takes_self_condition = True

    def __init__(self):
        super().__init__()
        self.seen: list[torch.Tensor | None] = []

    def forward(self, x_t, t, tokens, mask, drop=None, previous=None):
        self.seen.append(None if previous is None else previous.clone())
        return torch.full_like(x_t, 0.3)


@pytest.mark.parametrize("sampler", ["ddim", "ddpm"])
def test_each_sampler_step_after_the_first_reads_the_clamped_estimate_before(sampler):
    diffusion = GaussianDiffusion(steps=20, prediction="v")
    recorder = _Recorder()
    shape, cond = (1, 6, 20), text_condition(1)
    estimates = []
    original = diffusion.x0_and_eps

    def recording(x_t, t, out):
        x0, eps = original(x_t, t, out)
        estimates.append(x0.clamp(-1, 1))
        return x0, eps

    diffusion.x0_and_eps = recording
    if sampler == "ddim":
        diffusion.sample_ddim(recorder, shape, cond, steps=5, generator=torch.Generator().manual_seed(0))
    else:
        diffusion.sample_ddpm(recorder, shape, cond, generator=torch.Generator().manual_seed(0))
    assert recorder.seen[0] is None
    assert len(recorder.seen) == len(estimates) > 1
    for seen, estimate in zip(recorder.seen[1:], estimates):
        assert torch.equal(seen, estimate)
