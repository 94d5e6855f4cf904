"""Oriented slots: a box's plan size as (along, across) and which way it runs, instead of (x, y).

The axis-aligned slot (`bb_usd.layout.BoxLayout.to_array`, 20 channels: centre, size x y z,
class) is what the data, the metrics and the energies speak. In it a window's width and depth
trade places with its wall's direction, and the D4 augmentation shows every wall both ways; a
denoiser unsure which way a wall runs predicts the mean of the two, so the sampled window is
narrower than any in the data and deeper than its wall (measured on the shipped model over 40
val prompts, `docs/eval/tuning/oriented/widths.json`: median width along the wall 0.54x the
data's, depth across it 1.97x, 40 % deeper than wide).

An oriented slot (21 channels) holds the plan size as (along = the larger extent, across = the
smaller) and appends one orientation channel, +1 where the box runs along x and -1 along y.
Doubt about direction then lands in that one channel, whose sign decides. Measured at 2000
steps it fixed the walls but not the windows (the model card), so no shipped config uses it. A
diffusion over oriented slots (`GaussianDiffusion(oriented=True)`) converts at its boundary:
data and known slots in, axis-aligned slots out; its losses and energies read the axis-aligned
view.
"""

from __future__ import annotations

import torch

from bb_usd.layout import SLOT_DIM

ORIENTED_DIM = SLOT_DIM + 1
ORIENTATION = SLOT_DIM  # the appended channel


def oriented(x: torch.Tensor) -> torch.Tensor:
    """Axis-aligned slots (..., 20) -> oriented slots (..., 21). A square plan runs along x."""
    sx, sy = x[..., 3], x[..., 4]
    along_x = sx >= sy
    direction = torch.where(along_x, 1.0, -1.0).to(x.dtype)
    return torch.cat(
        [
            x[..., :3],
            torch.maximum(sx, sy)[..., None],
            torch.minimum(sx, sy)[..., None],
            x[..., 5:],
            direction[..., None],
        ],
        dim=-1,
    )


def axis_aligned(x: torch.Tensor, *, hard: bool) -> torch.Tensor:
    """Oriented slots (..., 21) -> axis-aligned slots (..., 20). `hard` reads the orientation by
    its sign (what a sample decodes to); otherwise the plan sizes mix by how sure it is, (1 + o) / 2
    along x, so a loss on the result reaches the orientation channel too."""
    o = x[..., ORIENTATION].clamp(-1, 1)
    w = (o >= 0).to(x.dtype) if hard else (1 + o) / 2
    along, across = x[..., 3], x[..., 4]
    sx, sy = w * along + (1 - w) * across, (1 - w) * along + w * across
    return torch.cat([x[..., :3], sx[..., None], sy[..., None], x[..., 5:ORIENTATION]], dim=-1)


def reoriented(x: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """Axis-aligned slots (..., 20) back into oriented slots with the orientation channel of
    `like` (..., 21): the inverse of `axis_aligned(like, hard=True)`, so a box the caller left
    alone comes back unchanged."""
    o = like[..., ORIENTATION]
    along_x = o >= 0
    sx, sy = x[..., 3], x[..., 4]
    along, across = torch.where(along_x, sx, sy), torch.where(along_x, sy, sx)
    return torch.cat([x[..., :3], along[..., None], across[..., None], x[..., 5:], o[..., None]], dim=-1)
