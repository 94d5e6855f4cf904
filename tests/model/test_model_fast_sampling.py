"""The Transformer's sampling path against the plain one it replaced, to float tolerance.

The plain path is written here with torch's own `nn.MultiheadAttention` forward on the same
weights, re-projecting the text at every call; the shipped path runs the attentions through
`scaled_dot_product_attention` and computes the text's keys and values once per chain."""

import pytest
import torch
from torch import nn

from bb_usd.model.attributes import VOCAB
from bb_usd.model.diffusion import Condition, GaussianDiffusion, chain_condition
from bb_usd.model.transformer import LayoutDenoiser, box_corners, modulate, timestep_embedding

from model_helpers import randomised, text_condition

TOLERANCE = dict(rtol=1e-4, atol=1e-5)


def _network(**options) -> LayoutDenoiser:
    return randomised(LayoutDenoiser(width=32, depth=2, heads=4, attributes=True, **options), seed=3)


def _attributes(batch: int) -> torch.Tensor:
    return torch.randint(0, 2, (batch, len(VOCAB)), generator=torch.Generator().manual_seed(1))


def _plain_block(block, x, c, tokens, text_pad):
    (s1, sc1, g1, s2, sc2, g2, s3, sc3, g3) = block.modulation(c)[:, None].chunk(9, dim=-1)
    h = block.norm1(x) * (1 + sc1) + s1
    x = x + g1 * block.self_attn(h, h, h, need_weights=False)[0]
    h = block.norm2(x) * (1 + sc2) + s2
    x = x + g2 * block.cross_attn(h, tokens, tokens, key_padding_mask=text_pad, need_weights=False)[0]
    h = block.norm3(x) * (1 + sc3) + s3
    return x + g3 * block.mlp(h)


def _plain_forward(net: LayoutDenoiser, x_t, t, text, text_mask, drop_text, attributes):
    """The denoiser as written before the sampling path: every block re-projects the text."""
    h = net.input_proj(x_t) + net.spatial(box_corners(x_t))
    c = net.time_embed(timestep_embedding(t, h.shape[-1]))
    if drop_text is not None:
        text = torch.where(drop_text[:, None, None], net.null_text.expand_as(text), text)
        first = torch.zeros_like(text_mask)
        first[:, 0] = True
        text_mask = torch.where(drop_text[:, None], first, text_mask)
    tokens, text_mask = net._with_attribute_tokens(net.text_proj(text), text_mask, attributes, drop_text)
    for block in net.blocks:
        h = _plain_block(block, h, c, tokens, ~text_mask)
    shift, scale = net.final_modulation(c)[:, None].chunk(2, dim=-1)
    return net.output_proj(net.final_norm(h) * (1 + scale) + shift)


class _Plain(nn.Module):
    """A denoiser with no `text_context`, so the samplers call it whole at every step."""

    takes_attributes = True

    def __init__(self, net: LayoutDenoiser):
        super().__init__()
        self.net = net

    def forward(self, x_t, t, text, text_mask, drop_text=None, attributes=None):
        return _plain_forward(self.net, x_t, t, text, text_mask, drop_text, attributes)


def _condition(batch: int) -> Condition:
    cond = text_condition(batch)
    return Condition(tokens=cond.tokens, mask=cond.mask, attributes=_attributes(batch))


def test_modulate_is_scale_then_shift():
    x, shift, scale = torch.randn(2, 5, 8), torch.randn(2, 1, 8), torch.randn(2, 1, 8)
    torch.testing.assert_close(modulate(x, shift, scale), x * (1 + scale) + shift)


@pytest.mark.parametrize("dropped", [None, [False, True, False]])
def test_one_call_equals_the_plain_forward(dropped):
    net = _network()
    cond = _condition(3)
    drop = None if dropped is None else torch.tensor(dropped)
    x_t, t = torch.randn(3, 12, 20), torch.tensor([3, 400, 999])
    with torch.no_grad():
        expected = _plain_forward(net, x_t, t, cond.tokens, cond.mask, drop, cond.attributes)
        whole = net(x_t, t, cond.tokens, cond.mask, drop, attributes=cond.attributes)
        context = net.text_context(cond.tokens, cond.mask, drop, cond.attributes)
        cached = net(x_t, t, cond.tokens, cond.mask, drop, attributes=cond.attributes, context=context)
    torch.testing.assert_close(whole, expected, **TOLERANCE)
    torch.testing.assert_close(cached, expected, **TOLERANCE)


@pytest.mark.parametrize("guidance", [1.0, 2.5])
@pytest.mark.parametrize("sampler", ["ddim", "ddpm"])
def test_the_sampler_equals_the_plain_one(sampler, guidance):
    net = _network()
    diffusion = GaussianDiffusion(steps=40, prediction="v")
    cond = _condition(3)

    def sample(model):
        generator = torch.Generator().manual_seed(7)
        if sampler == "ddim":
            return diffusion.sample_ddim(model, (3, 12, 20), cond, steps=10, guidance=guidance, generator=generator)
        return diffusion.sample_ddpm(model, (3, 12, 20), cond, guidance=guidance, generator=generator)

    torch.testing.assert_close(sample(net), sample(_Plain(net)), **TOLERANCE)


def test_the_chain_condition_doubles_the_batch_for_guidance_only():
    net = _network()
    cond = _condition(3)
    plain = chain_condition(net, cond, 1.0)
    guided = chain_condition(net, cond, 2.0)
    assert plain.drop is None and plain.context.keys[0].shape[0] == 3
    assert guided.drop.tolist() == [False] * 3 + [True] * 3
    assert guided.context.keys[0].shape[0] == 6
    assert chain_condition(_Plain(net), cond, 1.0).context is None
