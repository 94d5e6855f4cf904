"""The ATISS-style baseline: an autoregressive set transformer that emits boxes until END.

Following ATISS (Paschalidou et al., NeurIPS 2021), a layout is an unordered set generated one
object at a time: the next box is predicted from the text and the SET of boxes placed so far.

- Set encoder: each placed box is embedded (a class embedding plus an MLP of sinusoidal
  features of its centre and size) and a learned query token is prepended; pre-LN Transformer
  blocks (self-attention over [query, boxes], cross-attention to the text tokens, MLP) with NO
  positional encoding over the boxes, so the query's output is a permutation-invariant function
  of the placed set. Not-yet-placed slots are masked out of the self-attention.
- Output, factorised as ATISS does: p(class) · p(centre | class) · p(size | class, centre).
  - class: 14-way softmax over the 13 categories plus END, which reuses index 13 (`empty`).
  - centre and size: instead of ATISS's mixtures of logistics, each of the 6 coordinates gets a
    DISCRETISED distribution, `bins` (default 128) equal bins over [-1, 1] in network space
    (bin width 2/128, i.e. 1/128 of the building's largest extent), trained by categorical
    cross-entropy; the 3 centre coordinates are independent given (query, class), and the 3
    sizes independent given (query, class, centre). Sampling returns the chosen bin's centre
    (boxes that fall into the same bin share a coordinate exactly, which keeps facades aligned).
  - Training is teacher-forced: the centre head sees the true class, the size head the true
    class and centre.
- Training as ATISS: per building, a random permutation of its real boxes and a random prefix
  length k in [0, n]; the target is box k+1 of that order, or END when k == n. One prefix per
  building per step, all buildings in one batched forward.
- Text: cross-attention to the projected text tokens; a learned null token stands in for dropped
  rows (condition dropout is optional, `cond_drop` in loss(); guidance is not used).

Default size (width 256, depth 4, 8 heads, 128 bins): 4.9M parameters; a training step at batch
64, N = 64, L = 24 encodes 65 tokens per building, 33 GFLOP forward (LayoutDenoiser(192, 6, 6):
27.6). Sampling re-encodes the growing set once per box (no cache is possible: the set encoder
is bidirectional), so a layout of n boxes costs n encoder passes.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from bb_usd.layout import CATEGORIES, EMPTY_INDEX, NUM_CLASSES, SLOT_DIM
from bb_usd.model.diffusion import Condition

END = EMPTY_INDEX  # the END token reuses the `empty` class index, 13


def fourier_features(v: torch.Tensor, frequencies: int) -> torch.Tensor:
    """Sinusoidal features of coordinates in [-1, 1]: (..., D) -> (..., D * 2 * frequencies)."""
    freqs = (2.0 ** torch.arange(frequencies, device=v.device, dtype=v.dtype)) * math.pi
    args = v[..., None] * freqs
    return torch.cat([torch.sin(args), torch.cos(args)], dim=-1).flatten(-2)


def mlp(c_in: int, hidden: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(c_in, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, c_out))


class Block(nn.Module):
    """Pre-LN self-attention over the set, cross-attention to text, MLP."""

    def __init__(self, width: int, heads: int, mlp_ratio: float = 4.0):
        super().__init__()
        self.norm1, self.self_attn = nn.LayerNorm(width), nn.MultiheadAttention(width, heads, batch_first=True)
        self.norm2, self.cross_attn = nn.LayerNorm(width), nn.MultiheadAttention(width, heads, batch_first=True)
        self.norm3, self.mlp = nn.LayerNorm(width), mlp(width, int(width * mlp_ratio), width)

    def forward(self, x, pad, text, text_pad):
        h = self.norm1(x)
        x = x + self.self_attn(h, h, h, key_padding_mask=pad, need_weights=False)[0]
        h = self.norm2(x)
        x = x + self.cross_attn(h, text, text, key_padding_mask=text_pad, need_weights=False)[0]
        return x + self.mlp(self.norm3(x))


class ATISSModel(nn.Module):
    """Autoregressive set transformer over boxes, conditioned on text tokens."""

    def __init__(
        self,
        width: int = 256,
        depth: int = 4,
        heads: int = 8,
        bins: int = 128,
        frequencies: int = 16,
        text_dim: int = 384,
    ):
        super().__init__()
        if width < 1 or depth < 1 or heads < 1 or width % heads:
            raise ValueError(
                f"need width, depth, heads >= 1 and width divisible by heads, got {width}, {depth}, {heads}"
            )
        if bins < 2:
            raise ValueError(f"bins must be >= 2, got {bins}")
        if frequencies < 1:
            raise ValueError(f"frequencies must be >= 1, got {frequencies}")
        self.bins, self.frequencies = bins, frequencies
        feat = 2 * frequencies
        self.class_embed = nn.Embedding(len(CATEGORIES), width)
        self.box_embed = mlp(6 * feat, width, width)
        self.query = nn.Parameter(torch.randn(1, 1, width) * 0.02)
        self.text_proj = nn.Linear(text_dim, width)
        self.null_text = nn.Parameter(torch.zeros(1, 1, text_dim))
        self.blocks = nn.ModuleList([Block(width, heads) for _ in range(depth)])
        self.final_norm = nn.LayerNorm(width)
        self.class_head = nn.Linear(width, NUM_CLASSES)
        # The attribute heads see the query feature and the (true or sampled) class embedding;
        # the size head also the centre's features.
        self.head_class_embed = nn.Embedding(len(CATEGORIES), width)
        self.centre_head = mlp(2 * width, width, 3 * bins)
        self.size_head = mlp(2 * width + 3 * feat, width, 3 * bins)

    # --- pieces -----------------------------------------------------------------------------

    def _text(self, cond: Condition, drop: torch.Tensor | None):
        text, mask = cond.tokens, cond.mask
        if drop is not None and bool(drop.any()):
            text = torch.where(drop[:, None, None], self.null_text.expand(text.shape[0], text.shape[1], -1), text)
            first = torch.zeros_like(mask)
            first[:, 0] = True
            mask = torch.where(drop[:, None], first, mask)
        return self.text_proj(text), ~mask

    def encode(
        self, boxes: torch.Tensor, placed: torch.Tensor, cond: Condition, drop: torch.Tensor | None = None
    ) -> torch.Tensor:
        """The query feature (B, width) from the placed boxes: boxes (B, K, 20) network-space
        slots, placed (B, K) True for boxes in the set (order and the rest are ignored)."""
        classes = boxes[..., 6:].argmax(-1).clamp(max=len(CATEGORIES) - 1)
        h = self.class_embed(classes) + self.box_embed(fourier_features(boxes[..., :6], self.frequencies))
        x = torch.cat([self.query.expand(boxes.shape[0], -1, -1), h], dim=1)
        pad = torch.cat([torch.zeros_like(placed[:, :1]), ~placed], dim=1)
        text, text_pad = self._text(cond, drop)
        for block in self.blocks:
            x = block(x, pad, text, text_pad)
        return self.final_norm(x[:, 0])

    def _centre_logits(self, f, cls):
        return self.centre_head(torch.cat([f, self.head_class_embed(cls)], -1)).view(-1, 3, self.bins)

    def _size_logits(self, f, cls, centre):
        inputs = torch.cat([f, self.head_class_embed(cls), fourier_features(centre, self.frequencies)], -1)
        return self.size_head(inputs).view(-1, 3, self.bins)

    def to_bins(self, v: torch.Tensor) -> torch.Tensor:
        return ((v.clamp(-1, 1) + 1) / 2 * self.bins).long().clamp(0, self.bins - 1)

    def from_bins(self, index: torch.Tensor) -> torch.Tensor:
        return (index.float() + 0.5) / self.bins * 2 - 1

    # --- training ---------------------------------------------------------------------------

    def loss(
        self,
        x0: torch.Tensor,
        cond: Condition,
        generator: torch.Generator | None = None,
        lengths: torch.Tensor | None = None,
        cond_drop: float = 0.0,
    ) -> dict[str, torch.Tensor]:
        """x0 (B, N, 20) network-space slots; a slot is real when its class argmax is not
        `empty` (or, when lengths (B,) is given, the first lengths[b] slots are). Real slots may
        come in any order. Returns class, centre and size cross-entropies (nats) and their sum."""
        batch, n_slots, _ = x0.shape
        device = x0.device
        if lengths is not None:
            real = torch.arange(n_slots, device=device)[None] < lengths.to(device)[:, None]
        else:
            real = x0[..., 6:].argmax(-1) != EMPTY_INDEX
        n = real.sum(1)
        # A random order of each building's real boxes, real first: sort random keys, with the
        # padding slots' keys pushed past every real one.
        keys = torch.rand(batch, n_slots, device=device, generator=generator) + (~real).float() * 2
        order = keys.argsort(dim=1)
        boxes = x0.gather(1, order[..., None].expand(-1, -1, x0.shape[-1]))
        k = (torch.rand(batch, device=device, generator=generator) * (n + 1).float()).long().clamp(max=n)
        placed = torch.arange(n_slots, device=device)[None] < k[:, None]
        drop = (torch.rand(batch, device=device, generator=generator) < cond_drop) if cond_drop > 0 else None
        f = self.encode(boxes, placed, cond, drop)

        is_end = k >= n
        target = boxes.gather(1, k.clamp(max=n_slots - 1)[:, None, None].expand(-1, 1, x0.shape[-1]))[:, 0]
        target_class = torch.where(is_end, torch.full_like(k, END), target[:, 6:].argmax(-1).clamp(max=END - 1))
        class_loss = F.cross_entropy(self.class_head(f), target_class)
        box = ~is_end
        if bool(box.any()):
            fb, cb, tb = f[box], target_class[box], target[box]
            centre_loss = F.cross_entropy(self._centre_logits(fb, cb).flatten(0, 1), self.to_bins(tb[:, 0:3]).flatten())
            size_loss = F.cross_entropy(
                self._size_logits(fb, cb, tb[:, 0:3]).flatten(0, 1), self.to_bins(tb[:, 3:6]).flatten()
            )
        else:
            centre_loss = size_loss = f.sum() * 0
        # Per coordinate, so the three parts are on the same scale.
        total = class_loss + 3 * centre_loss + 3 * size_loss
        return {"class": class_loss, "centre": centre_loss, "size": size_loss, "total": total}

    # --- sampling ---------------------------------------------------------------------------

    @staticmethod
    def _draw(logits: torch.Tensor, temperature: float, generator: torch.Generator | None) -> torch.Tensor:
        probs = torch.softmax(logits.float() / temperature, dim=-1)
        flat = probs.reshape(-1, probs.shape[-1])
        return torch.multinomial(flat, 1, generator=generator).view(probs.shape[:-1])

    @torch.no_grad()
    def sample(
        self, cond: Condition, n_slots: int, generator: torch.Generator | None = None, temperature: float = 1.0
    ) -> torch.Tensor:
        """Boxes one at a time until END or n_slots: (B, n_slots, 20) network-space slots, real
        boxes first; every later slot is empty (class `empty` +1, others -1, l and s zero).
        END is not allowed as the first token, so every layout has at least one box."""
        if n_slots < 1:
            raise ValueError(f"n_slots must be >= 1, got {n_slots}")
        if temperature <= 0:
            raise ValueError(f"temperature must be > 0, got {temperature}")
        batch, device = cond.tokens.shape[0], cond.tokens.device
        out = torch.full((batch, n_slots, SLOT_DIM), -1.0, device=device)
        out[..., :6] = 0
        out[..., 6 + EMPTY_INDEX] = 1
        done = torch.zeros(batch, dtype=torch.bool, device=device)
        placed = torch.zeros(batch, n_slots, dtype=torch.bool, device=device)
        for step in range(n_slots):
            # Slots before `step` hold every placed box (a finished row's stay unplaced). At
            # least one (masked) slot goes in: MultiheadAttention's inference fast path rejects
            # a key padding mask over a length-1 sequence.
            seen = max(step, 1)
            f = self.encode(out[:, :seen], placed[:, :seen], cond)
            logits = self.class_head(f)
            if step == 0:
                logits[:, END] = float("-inf")
            cls = self._draw(logits, temperature, generator)
            done = done | (cls == END)
            if bool(done.all()):
                break
            cls = cls.clamp(max=END - 1)
            centre = self.from_bins(self._draw(self._centre_logits(f, cls), temperature, generator))
            size = self.from_bins(self._draw(self._size_logits(f, cls, centre), temperature, generator))
            live = ~done
            row = torch.full((batch, SLOT_DIM), -1.0, device=device)
            row[:, 0:3], row[:, 3:6] = centre, size
            row[torch.arange(batch, device=device), 6 + cls] = 1
            out[:, step] = torch.where(live[:, None], row, out[:, step])
            placed[:, step] = live
        return out
