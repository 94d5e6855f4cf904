"""Helpers shared by the model tests (tests/ is on pytest's pythonpath)."""

import torch

from bb_usd.model.diffusion import Condition


def randomised(net: torch.nn.Module, seed: int = 0) -> torch.nn.Module:
    """Undo the zero initialisations so that the network computes something non-trivial."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in net.parameters():
            if torch.count_nonzero(p) == 0:
                p.copy_(torch.randn(p.shape, generator=g) * 0.1)
    return net.eval()


def text_condition(batch: int, tokens: int = 7, seed: int = 0) -> Condition:
    """Random token embeddings with a padded first row, in place of MiniLM's."""
    g = torch.Generator().manual_seed(seed)
    mask = torch.ones(batch, tokens, dtype=torch.bool)
    mask[0, 5:] = False
    return Condition(tokens=torch.randn(batch, tokens, 384, generator=g), mask=mask)
