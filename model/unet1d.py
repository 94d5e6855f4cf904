"""The DiffuScene-style baseline denoiser: a 1D U-Net over box slots built from 1×1 convolutions.

Same contract as LayoutDenoiser: model(x_t (B, N, 20), t (B,), text (B, L, text_dim),
text_mask (B, L), drop_text (B,) | None) -> prediction (B, N, 20), trained and sampled by the same
GaussianDiffusion. Following DiffuScene (Tang et al., CVPR 2024, `Unet1D` in its denoise_net.py):

- Every convolution has kernel size 1, so the slot count N never changes: a U-Net "level" changes
  the channel width (base width × channel_mults[i]), not the resolution. The skip connections,
  ResNet blocks and final residual to the input features are the usual U-Net ones.
- A learned per-slot instance embedding, nn.Embedding(n_slots, width) indexed by slot position,
  is added to the input features. It is what makes DiffuScene's denoiser NOT permutation-
  equivariant (slot i always means "the i-th object"), which is the point of this baseline.
  Initialised N(0, 1), like DiffuScene's randn positional embedding.
- Time enters every ResNet block as a scale/shift after its first GroupNorm (lucidrains'
  denoising-diffusion-pytorch 1D U-Net, which DiffuScene builds on). The pooled text (masked mean
  of the tokens) is projected and added to the time embedding.
- Attention over slots: efficient LINEAR attention (softmax over features for q, over slots for
  k; cost O(N)) in every down and up level; the middle block uses full softmax attention, as
  DiffuScene's does. No slot mask: with zero padding, padding slots are part of the data.
- Text: cross-attention to the projected text tokens in every level and in the middle block.
- Classifier-free guidance: a dropped row sees one learned null token instead of its text (for
  both the cross-attention and the pooled text), exactly as LayoutDenoiser does it.
- Norms are GroupNorm (statistics over a channel group and all slots, as in DiffuScene), convs
  are plain (no weight standardisation). The output convolution is zero-initialised, so the
  untrained model predicts zero.

Default size (width 128, channel_mults (1, 2, 2), time embedding 4 × width): 7.3M parameters and
27.5 GFLOP per forward at batch 64, N = 64, L = 24, the same FLOPs as LayoutDenoiser(width=192,
depth=6, heads=6) (27.6 GFLOP, 5.8M parameters). The extra parameters are mostly the per-block
time projections, which run once per sample, not per slot. Matching parameters instead:
channel_mults (1, 1, 2) gives 5.7M parameters and 19.1 GFLOP.
"""

from __future__ import annotations

import torch
from torch import nn

from bb_usd.layout import DEFAULT_SLOTS, SLOT_DIM
from bb_usd.model.transformer import timestep_embedding


def conv1x1(c_in: int, c_out: int, bias: bool = True) -> nn.Conv1d:
    return nn.Conv1d(c_in, c_out, kernel_size=1, bias=bias)


class ResnetBlock(nn.Module):
    """conv1×1 -> GroupNorm -> time scale/shift -> SiLU -> conv1×1 -> GroupNorm -> SiLU, + residual."""

    def __init__(self, c_in: int, c_out: int, time_dim: int, groups: int):
        super().__init__()
        self.time = nn.Sequential(nn.SiLU(), nn.Linear(time_dim, 2 * c_out))
        self.conv1, self.norm1 = conv1x1(c_in, c_out), nn.GroupNorm(groups, c_out)
        self.conv2, self.norm2 = conv1x1(c_out, c_out), nn.GroupNorm(groups, c_out)
        self.act = nn.SiLU()
        self.skip = conv1x1(c_in, c_out) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor, temb: torch.Tensor) -> torch.Tensor:
        scale, shift = self.time(temb)[..., None].chunk(2, dim=1)
        h = self.act(self.norm1(self.conv1(x)) * (1 + scale) + shift)
        h = self.act(self.norm2(self.conv2(h)))
        return h + self.skip(x)


class LinearAttention(nn.Module):
    """Pre-normed residual linear attention over slots (Shen et al.; the DiffuScene/lucidrains form)."""

    def __init__(self, channels: int, heads: int, dim_head: int):
        super().__init__()
        self.heads, self.scale = heads, dim_head**-0.5
        hidden = heads * dim_head
        self.norm = nn.GroupNorm(1, channels)
        self.to_qkv = conv1x1(channels, 3 * hidden, bias=False)
        self.to_out = nn.Sequential(conv1x1(hidden, channels), nn.GroupNorm(1, channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, _, n = x.shape
        q, k, v = (part.reshape(b, self.heads, -1, n) for part in self.to_qkv(self.norm(x)).chunk(3, dim=1))
        q = q.softmax(dim=-2) * self.scale  # over features
        k = k.softmax(dim=-1)  # over slots
        context = torch.einsum("bhdn,bhen->bhde", k, v)
        out = torch.einsum("bhde,bhdn->bhen", context, q).reshape(b, -1, n)
        return x + self.to_out(out)


class Attention(nn.Module):
    """Pre-normed residual attention on (B, C, N) features: self-attention over slots, or
    cross-attention to context tokens (B, L, context_dim) when context_dim is given."""

    def __init__(self, channels: int, heads: int, context_dim: int | None = None):
        super().__init__()
        self.norm = nn.GroupNorm(1, channels)
        self.attn = nn.MultiheadAttention(channels, heads, batch_first=True, kdim=context_dim, vdim=context_dim)

    def forward(
        self, x: torch.Tensor, context: torch.Tensor | None = None, context_pad: torch.Tensor | None = None
    ) -> torch.Tensor:
        h = self.norm(x).transpose(1, 2)
        kv = h if context is None else context
        out = self.attn(h, kv, kv, key_padding_mask=context_pad, need_weights=False)[0]
        return x + out.transpose(1, 2)


class Level(nn.Module):
    """One U-Net level: ResNet block, cross-attention to text, ResNet block, linear attention."""

    def __init__(self, c_in: int, c_out: int, time_dim: int, text_width: int, heads: int, dim_head: int, groups: int):
        super().__init__()
        self.res1 = ResnetBlock(c_in, c_out, time_dim, groups)
        self.cross = Attention(c_out, heads, context_dim=text_width)
        self.res2 = ResnetBlock(c_out, c_out, time_dim, groups)
        self.attn = LinearAttention(c_out, heads, dim_head)

    def forward(self, x, temb, text, text_pad, skip: torch.Tensor | None = None):
        x = self.res1(x if skip is None else torch.cat([x, skip], dim=1), temb)
        x = self.cross(x, text, text_pad)
        return self.attn(self.res2(x, temb))


class DiffuSceneDenoiser(nn.Module):
    """1×1-conv 1D U-Net denoiser with a per-slot instance embedding (not permutation-equivariant)."""

    def __init__(
        self,
        n_slots: int = DEFAULT_SLOTS,
        width: int = 128,
        channel_mults: tuple[int, ...] = (1, 2, 2),
        heads: int = 4,
        dim_head: int = 32,
        groups: int = 8,
        text_dim: int = 384,
        text_width: int = 256,
        slot_dim: int = SLOT_DIM,
    ):
        super().__init__()
        if n_slots < 1:
            raise ValueError(f"n_slots must be >= 1, got {n_slots}")
        if width < 1 or not channel_mults or any(int(m) != m or m < 1 for m in channel_mults):
            raise ValueError(f"width must be >= 1 and channel_mults positive integers, got {width}, {channel_mults}")
        channels = [width * int(m) for m in channel_mults]
        if any(c % groups for c in channels) or any(c % heads for c in channels):
            raise ValueError(f"every level width {channels} must be divisible by groups={groups} and heads={heads}")
        self.n_slots, self.slot_dim = n_slots, slot_dim
        time_dim = 4 * width

        self.input_conv = conv1x1(slot_dim, width)
        self.instance_embed = nn.Embedding(n_slots, width)  # N(0, 1), DiffuScene's randn
        self.time_embed = nn.Sequential(nn.Linear(width, time_dim), nn.GELU(), nn.Linear(time_dim, time_dim))
        self.text_proj = nn.Linear(text_dim, text_width)
        self.text_pool = nn.Sequential(nn.Linear(text_dim, time_dim), nn.GELU(), nn.Linear(time_dim, time_dim))
        self.null_text = nn.Parameter(torch.zeros(1, 1, text_dim))

        args = dict(time_dim=time_dim, text_width=text_width, heads=heads, dim_head=dim_head, groups=groups)
        # Down: level i works at channels[i-1] (width for i = 0) and ends with a 1×1 change to
        # channels[i]. Each level leaves one skip at its own width for the matching up level.
        ins = [width] + channels[:-1]
        self.downs = nn.ModuleList([Level(c, c, **args) for c in ins])
        self.down_convs = nn.ModuleList([conv1x1(c_in, c_out) for c_in, c_out in zip(ins, channels)])
        mid = channels[-1]
        self.mid_res1 = ResnetBlock(mid, mid, time_dim, groups)
        self.mid_cross = Attention(mid, heads, context_dim=text_width)
        self.mid_attn = Attention(mid, heads)
        self.mid_res2 = ResnetBlock(mid, mid, time_dim, groups)
        # Up: mirror of down; each level takes the concatenation with its skip.
        self.up_convs = nn.ModuleList([conv1x1(c_out, c_in) for c_in, c_out in zip(ins, channels)][::-1])
        self.ups = nn.ModuleList([Level(2 * c, c, **args) for c in ins][::-1])
        self.final_res = ResnetBlock(2 * width, width, time_dim, groups)
        self.output_conv = conv1x1(width, slot_dim)
        nn.init.zeros_(self.output_conv.weight)
        assert self.output_conv.bias is not None  # conv1x1 keeps its bias by default
        nn.init.zeros_(self.output_conv.bias)

    def forward(
        self,
        x_t: torch.Tensor,
        t: torch.Tensor,
        text: torch.Tensor,
        text_mask: torch.Tensor,
        drop_text: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """x_t (B, N, 20) with N <= n_slots; t (B,); text (B, L, text_dim); text_mask (B, L) True
        for real tokens; drop_text (B,) bool: use the null condition for these rows."""
        n = x_t.shape[1]
        if n > self.n_slots:
            raise ValueError(f"got {n} slots, this model was built for at most n_slots={self.n_slots}")
        if drop_text is not None and bool(drop_text.any()):
            keep = ~drop_text[:, None, None]
            text = torch.where(keep, text, self.null_text.expand(text.shape[0], text.shape[1], -1))
            first = torch.zeros_like(text_mask)
            first[:, 0] = True
            text_mask = torch.where(drop_text[:, None], first, text_mask)
        weights = text_mask.to(text.dtype)[..., None]
        pooled = (text * weights).sum(1) / weights.sum(1).clamp(min=1)
        width = self.input_conv.out_channels
        temb = self.time_embed(timestep_embedding(t, width).to(text.dtype)) + self.text_pool(pooled)
        tokens, text_pad = self.text_proj(text), ~text_mask

        slots = torch.arange(n, device=x_t.device)
        x = self.input_conv(x_t.transpose(1, 2)) + self.instance_embed(slots).T[None]
        first = x
        skips = []
        for level, down in zip(self.downs, self.down_convs):
            x = level(x, temb, tokens, text_pad)
            skips.append(x)
            x = down(x)
        x = self.mid_res1(x, temb)
        x = self.mid_cross(x, tokens, text_pad)
        x = self.mid_attn(x)
        x = self.mid_res2(x, temb)
        for level, up in zip(self.ups, self.up_convs):
            x = level(up(x), temb, tokens, text_pad, skip=skips.pop())
        x = self.final_res(torch.cat([x, first], dim=1), temb)
        return self.output_conv(x).transpose(1, 2)
