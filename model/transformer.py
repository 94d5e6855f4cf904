"""The layout denoiser: a Point·E-style Transformer over box slots, conditioned DiT-style.

Input: noised slots x_t (B, N, 20) in network space ([-1, 1] for l and s, ±1 for classes), the
diffusion step t (B,), and text token embeddings (B, L, text_dim) with their mask. Output: the
prediction (B, N, 20), ε or v depending on the diffusion's parameterisation.

Design choices, stated where they are made:
- No positional encoding anywhere over slots, so the network is permutation-equivariant: a box
  layout is a set. (Tested: permuting input slots permutes the output.)
- Time enters through adaLN-Zero (DiT): each block's LayerNorms are modulated by scale/shift
  and each residual branch is gated, all regressed from the time embedding by a linear layer
  initialised to zero, so every block starts as the identity.
- Text enters through cross-attention after self-attention in every block.
- With `attributes=True`, what the prompt parser read (`bb_usd.model.attributes`) enters as one
  extra cross-attention token per attribute beside the text tokens: a learned embedding per
  attribute value, index 0 ("not stated") included, initialised N(0, 0.02) like the time MLP.
  A row whose text is dropped for classifier-free guidance has its attributes dropped too.
- Spatial encoding (BuildingBlock): a one-hidden-layer MLP of the noised box corners l ± s/2,
  computed in [0, 1] space and clamped there, added to the slot tokens.
- The output projection is zero-initialised, so the untrained model predicts zero.
- With `self_condition=True` (Chen et al., "Analog Bits"), the network also reads its own x̂0
  from the sampler's previous step, through a linear layer initialised to zero, so it starts as
  the network without it and learns how far to trust its last estimate. A slot can then be
  placed against where the other boxes are about to land, not against their noised positions.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import cast

import torch
import torch.nn.functional as F
from torch import nn

from bb_usd.layout import SLOT_DIM
from bb_usd.model.attributes import NOT_STATED, VOCAB
from bb_usd.model.slots import ORIENTED_DIM, axis_aligned


def timestep_embedding(t: torch.Tensor, dim: int, max_period: float = 10_000.0) -> torch.Tensor:
    """Sinusoidal embedding of (possibly fractional) diffusion steps, (B,) -> (B, dim)."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, device=t.device, dtype=torch.float32) / half)
    args = t.float()[:, None] * freqs[None]
    return torch.cat([torch.cos(args), torch.sin(args)], dim=-1)


def box_corners(x: torch.Tensor) -> torch.Tensor:
    """Min and max corners of each slot's box in [0, 1] space: (B, N, 20) -> (B, N, 6)."""
    centre = ((x[..., 0:3] + 1) / 2).clamp(0, 1)
    size = ((x[..., 3:6] + 1) / 2).clamp(0, 1)
    return torch.cat([(centre - size / 2).clamp(0, 1), (centre + size / 2).clamp(0, 1)], dim=-1)


def modulate(x: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """x * (1 + scale) + shift in one pass; shift and scale are (B, 1, W)."""
    return torch.addcmul(shift, x, 1 + scale)


def split_heads(x: torch.Tensor, heads: int) -> torch.Tensor:
    """(B, N, W) -> (B, heads, N, W / heads), a view."""
    batch, n, width = x.shape
    return x.view(batch, n, heads, width // heads).transpose(1, 2)


def merge_heads(x: torch.Tensor) -> torch.Tensor:
    """(B, heads, N, D) -> (B, N, heads * D)."""
    batch, heads, n, dim = x.shape
    return x.transpose(1, 2).reshape(batch, n, heads * dim)


@dataclass(frozen=True)
class TextContext:
    """What the cross-attention of every block reads of the condition: its keys and values,
    (B, heads, L, D) per block, and which of the L tokens are real, (B, 1, 1, L). It does not
    change over a sampling chain, so the samplers compute it once instead of once per step."""

    keys: tuple[torch.Tensor, ...]
    values: tuple[torch.Tensor, ...]
    mask: torch.Tensor


class Block(nn.Module):
    """Self-attention, cross-attention to text, MLP; each branch adaLN-modulated and gated.

    The attentions keep `nn.MultiheadAttention`'s parameters (and so its checkpoints) but run
    through `scaled_dot_product_attention` directly: the module's own path re-projects the
    text's keys and values at every call and copies its inputs, 40 % of a sampling step here
    (BENCHMARKS.md). `tests/model/test_model_fast_sampling.py` holds the two equal."""

    def __init__(self, width: int, heads: int, mlp_ratio: float = 4.0):
        super().__init__()
        self.heads = heads
        self.norm1 = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.self_attn = nn.MultiheadAttention(width, heads, batch_first=True)
        self.norm2 = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.cross_attn = nn.MultiheadAttention(width, heads, batch_first=True)
        self.norm3 = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        hidden = int(width * mlp_ratio)
        self.mlp = nn.Sequential(nn.Linear(width, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, width))
        # adaLN-Zero: 3 branches x (shift, scale, gate), regressed from the time embedding.
        self.modulation = nn.Sequential(nn.SiLU(), nn.Linear(width, 9 * width))
        modulation = cast(nn.Linear, self.modulation[1])  # nn.Sequential hands its layers out as plain Modules
        nn.init.zeros_(modulation.weight)
        nn.init.zeros_(modulation.bias)

    def text_keys_values(self, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The cross-attention's keys and values of text tokens (B, L, W), each (B, heads, L, D)."""
        width = tokens.shape[-1]
        keys, values = F.linear(
            tokens, self.cross_attn.in_proj_weight[width:], self.cross_attn.in_proj_bias[width:]
        ).chunk(2, dim=-1)
        return split_heads(keys, self.heads), split_heads(values, self.heads)

    def forward(
        self, x: torch.Tensor, c: torch.Tensor, keys: torch.Tensor, values: torch.Tensor, text_mask: torch.Tensor
    ) -> torch.Tensor:
        (s1, sc1, g1, s2, sc2, g2, s3, sc3, g3) = self.modulation(c)[:, None].chunk(9, dim=-1)
        h = modulate(self.norm1(x), s1, sc1)
        q, k, v = F.linear(h, self.self_attn.in_proj_weight, self.self_attn.in_proj_bias).chunk(3, dim=-1)
        attended = F.scaled_dot_product_attention(
            split_heads(q, self.heads), split_heads(k, self.heads), split_heads(v, self.heads)
        )
        x = torch.addcmul(x, g1, self.self_attn.out_proj(merge_heads(attended)))
        h = modulate(self.norm2(x), s2, sc2)
        width = x.shape[-1]
        q = F.linear(h, self.cross_attn.in_proj_weight[:width], self.cross_attn.in_proj_bias[:width])
        attended = F.scaled_dot_product_attention(split_heads(q, self.heads), keys, values, attn_mask=text_mask)
        x = torch.addcmul(x, g2, self.cross_attn.out_proj(merge_heads(attended)))
        h = modulate(self.norm3(x), s3, sc3)
        return torch.addcmul(x, g3, self.mlp(h))


class LayoutDenoiser(nn.Module):
    """Permutation-equivariant Transformer denoiser for box layouts."""

    def __init__(
        self,
        width: int = 256,
        depth: int = 8,
        heads: int = 8,
        text_dim: int = 384,
        spatial_encoding: bool = True,
        attributes: bool = False,
        oriented: bool = False,
        self_condition: bool = False,
    ):
        super().__init__()
        # Oriented slots (bb_usd.model.slots) carry one more channel; the spatial encoding reads
        # their axis-aligned view, so it sees the same corners either way.
        self.oriented = oriented
        slot_dim = self.slot_dim = ORIENTED_DIM if oriented else SLOT_DIM
        self.takes_attributes = attributes
        self.attribute_embeds = (
            nn.ModuleList([nn.Embedding(size, width) for size in VOCAB.values()]) if attributes else None
        )
        self.input_proj = nn.Linear(slot_dim, width)
        self.takes_self_condition = self_condition
        self.previous_proj = nn.Linear(slot_dim, width) if self_condition else None
        self.spatial = (
            nn.Sequential(nn.Linear(6, width), nn.GELU(approximate="tanh"), nn.Linear(width, width))
            if spatial_encoding
            else None
        )
        self.time_embed = nn.Sequential(nn.Linear(width, width), nn.SiLU(), nn.Linear(width, width))
        self.text_proj = nn.Linear(text_dim, width)
        # Classifier-free guidance: a dropped condition is this one learned token instead of text.
        self.null_text = nn.Parameter(torch.zeros(1, 1, text_dim))
        self.blocks = nn.ModuleList([Block(width, heads) for _ in range(depth)])
        self.final_norm = nn.LayerNorm(width, elementwise_affine=False, eps=1e-6)
        self.final_modulation = nn.Sequential(nn.SiLU(), nn.Linear(width, 2 * width))
        self.output_proj = nn.Linear(width, slot_dim)
        self._init_weights()

    def _init_weights(self) -> None:
        # Xavier for the token-wise linears (DiT), then zero the modulations and the output so the
        # initial network is the identity on its residual stream and predicts zero.
        for module in self.modules():
            if isinstance(module, nn.Linear):
                nn.init.xavier_uniform_(module.weight)
                if module.bias is not None:
                    nn.init.zeros_(module.bias)
        # nn.Sequential and nn.ModuleList hand their items out as plain Modules; the casts name what
        # __init__ put there.
        for block in cast("Iterable[Block]", self.blocks):
            modulation = cast(nn.Linear, block.modulation[1])
            nn.init.zeros_(modulation.weight)
            nn.init.zeros_(modulation.bias)
        nn.init.normal_(cast(nn.Linear, self.time_embed[0]).weight, std=0.02)
        nn.init.normal_(cast(nn.Linear, self.time_embed[2]).weight, std=0.02)
        for embedding in cast("Iterable[nn.Embedding]", self.attribute_embeds or ()):
            nn.init.normal_(embedding.weight, std=0.02)
        zeroed = [cast(nn.Linear, self.final_modulation[1]), self.output_proj] + (
            [self.previous_proj] if self.previous_proj else []
        )
        for layer in zeroed:
            nn.init.zeros_(layer.weight)
            nn.init.zeros_(layer.bias)

    def forward(
        self,
        x_t: torch.Tensor,
        t: torch.Tensor,
        text: torch.Tensor,
        text_mask: torch.Tensor,
        drop_text: torch.Tensor | None = None,
        attributes: torch.Tensor | None = None,
        previous: torch.Tensor | None = None,
        context: TextContext | None = None,
    ) -> torch.Tensor:
        """x_t (B, N, 20), or 21 oriented; t (B,); text (B, L, text_dim); text_mask (B, L) True for real tokens;
        drop_text (B,) bool: use the null condition for these rows (CFG training and sampling);
        attributes (B, A) indices, None meaning none stated (only with `attributes=True`);
        previous: the x̂0 of the step before, shaped like x_t, None meaning none yet (all zero;
        only with `self_condition=True`); context: `text_context` of the same text, mask, drop
        and attributes, which it then stands for (a sampler computes it once per chain)."""
        h = self.input_proj(x_t)
        if self.previous_proj is not None:
            h = h + self.previous_proj(torch.zeros_like(x_t) if previous is None else previous.to(x_t.dtype))
        if self.spatial is not None:
            h = h + self.spatial(box_corners(axis_aligned(x_t, hard=False) if self.oriented else x_t))
        c = self.time_embed(timestep_embedding(t, h.shape[-1]))
        if context is None:
            context = self.text_context(text, text_mask, drop_text, attributes)
        for block, keys, values in zip(self.blocks, context.keys, context.values):
            h = block(h, c, keys, values, context.mask)
        shift, scale = self.final_modulation(c)[:, None].chunk(2, dim=-1)
        return self.output_proj(modulate(self.final_norm(h), shift, scale))

    def text_context(
        self,
        text: torch.Tensor,
        text_mask: torch.Tensor,
        drop_text: torch.Tensor | None = None,
        attributes: torch.Tensor | None = None,
    ) -> TextContext:
        """Every block's cross-attention keys and values of the condition (`forward`'s arguments
        of the same names)."""
        if drop_text is not None and bool(drop_text.any()):
            null = self.null_text.expand(text.shape[0], text.shape[1], -1)
            keep = ~drop_text[:, None, None]
            text = torch.where(keep, text, null)
            # A dropped row attends to exactly one null token.
            first = torch.zeros_like(text_mask)
            first[:, 0] = True
            text_mask = torch.where(drop_text[:, None], first, text_mask)
        tokens = self.text_proj(text)
        if self.attribute_embeds is not None:
            tokens, text_mask = self._with_attribute_tokens(tokens, text_mask, attributes, drop_text)
        blocks = cast("Iterable[Block]", self.blocks)  # nn.ModuleList hands its items out as plain Modules
        keys, values = zip(*(block.text_keys_values(tokens) for block in blocks))
        return TextContext(keys=keys, values=values, mask=text_mask[:, None, None, :])

    def _with_attribute_tokens(
        self, tokens: torch.Tensor, mask: torch.Tensor, attributes: torch.Tensor | None, drop_text: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        assert self.attribute_embeds is not None  # called only for a model that takes attributes
        batch = tokens.shape[0]
        if attributes is None:
            attributes = torch.full(
                (batch, len(self.attribute_embeds)), NOT_STATED, dtype=torch.long, device=tokens.device
            )
        if drop_text is not None:
            attributes = torch.where(drop_text[:, None], torch.full_like(attributes, NOT_STATED), attributes)
        extra = torch.stack([embed(attributes[:, i]) for i, embed in enumerate(self.attribute_embeds)], dim=1)
        return (
            torch.cat([tokens, extra.to(tokens.dtype)], dim=1),
            torch.cat([mask, torch.ones(batch, extra.shape[1], dtype=torch.bool, device=mask.device)], dim=1),
        )
