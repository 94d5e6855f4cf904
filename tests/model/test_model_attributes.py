"""The prompt's attributes as conditioning tokens: indices follow the parser, "not stated" is
index 0, and a not-stated attribute is exactly a dropped one."""

import torch

import bb_usd  # noqa: F401
from bb_usd.model.attributes import MAX_STOREYS, NAMES, NOT_STATED, VOCAB, attribute_indices, prompt_attribute_indices
from bb_usd.model.transformer import LayoutDenoiser
from bb_usd.prompt import ROOF_KINDS, PromptAttributes, parse_prompt

from model_helpers import randomised, text_condition


def test_indices_follow_the_parser():
    prompt = "a three-storey brick townhouse with a gable roof, two balconies and no chimney"
    stated = parse_prompt(prompt)
    row = dict(zip(NAMES, prompt_attribute_indices([prompt])[0].tolist()))
    assert row["storeys"] == stated.storeys == 3
    assert row["roof"] == 1 + ROOF_KINDS.index("gable")
    assert row["balconies"] == 1 + 2 and row["chimneys"] == 1 + 0  # "no chimney" is stated, not absent
    assert row["footprint"] == NOT_STATED and row["has_porch"] == NOT_STATED


def test_every_index_fits_its_vocabulary():
    full = PromptAttributes(
        function="church",
        footprint="courtyard",
        storeys=40,
        roof="dome",
        balconies=30,
        chimneys=9,
        has_porch=True,
        has_stair=False,
    )
    row = attribute_indices(full)
    assert all(0 < i < VOCAB[name] for name, i in zip(NAMES, row))
    assert row[NAMES.index("storeys")] == MAX_STOREYS  # the top bucket: that many or more
    assert list(attribute_indices(PromptAttributes())) == [NOT_STATED] * len(NAMES)


def _net() -> LayoutDenoiser:
    return randomised(LayoutDenoiser(width=32, depth=2, heads=4, attributes=True))


def test_a_not_stated_attribute_equals_dropping_it():
    net, x, t, cond = _net(), torch.randn(2, 16, 20).clamp(-1, 1), torch.tensor([5, 600]), text_condition(2)
    stated = prompt_attribute_indices(["a five-storey office with a flat roof"] * 2)
    unstated = prompt_attribute_indices(["an office with a flat roof"] * 2)  # storeys not stated
    dropped = stated.clone()
    dropped[:, NAMES.index("storeys")] = NOT_STATED
    out = lambda a: net(x, t, cond.tokens, cond.mask, attributes=a)  # noqa: E731
    assert torch.equal(out(unstated), out(dropped))
    assert not torch.allclose(out(stated), out(dropped))  # and the attribute does matter
    assert torch.equal(out(None), out(torch.zeros_like(stated)))  # none given = none stated


def test_a_dropped_text_drops_the_attributes_with_it():
    net, x, t, cond = _net(), torch.randn(2, 16, 20).clamp(-1, 1), torch.tensor([5, 600]), text_condition(2)
    a = prompt_attribute_indices(["a five-storey office with a flat roof"] * 2)
    b = prompt_attribute_indices(["a two-storey house with a gable roof"] * 2)
    drop = torch.tensor([True, True])
    assert torch.equal(
        net(x, t, cond.tokens, cond.mask, drop, attributes=a), net(x, t, cond.tokens, cond.mask, drop, attributes=b)
    )


def test_attribute_tokens_keep_the_denoiser_permutation_equivariant():
    net, x, t, cond = _net(), torch.randn(1, 16, 20).clamp(-1, 1), torch.tensor([300]), text_condition(1)
    a = prompt_attribute_indices(["a four-storey apartment block with balconies"])
    perm = torch.randperm(16, generator=torch.Generator().manual_seed(1))
    out = net(x, t, cond.tokens, cond.mask, attributes=a)
    assert torch.allclose(net(x[:, perm], t, cond.tokens, cond.mask, attributes=a), out[:, perm], atol=1e-5)
