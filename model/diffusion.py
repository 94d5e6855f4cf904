"""Gaussian diffusion over box-layout slots: the schedule, the training loss and the samplers.

- DDPM with T = 1000 linear betas 1e-4..0.02; the network predicts ε or v.
- Loss: per-group MSE on the network's target (box dims 0:6 and class dims 6:20 weighted
  separately) plus the BuildingBlock IoU loss on the predicted x̂0, weighted 0.1·ᾱ_t, over pairs
  of distinct non-empty slots, excluding wall-vs-other pairs (openings live inside walls).
- Samplers: ancestral DDPM, DDIM with any number of steps, both with classifier-free guidance
  and RePaint-style inpainting (known slots are re-noised to the current step and written
  over the sample at every step, and written exactly at the end).

Every denoiser called here has the signature
    model(x_t, t, text, text_mask, drop_text) -> prediction, all shaped like x_t.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from bb_usd.layout import CATEGORIES, EMPTY_INDEX

WALL_INDEX = CATEGORIES.index("wall")
Prediction = Literal["eps", "v"]


@dataclass(frozen=True)
class Condition:
    """Text condition of a batch: token embeddings (B, L, D) and their mask (B, L)."""

    tokens: torch.Tensor
    mask: torch.Tensor


@dataclass(frozen=True)
class Inpaint:
    """Slots to hold fixed: x0 values (B, N, C) and a mask (B, N) True where known."""

    x0: torch.Tensor
    known: torch.Tensor


def box_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """3D IoU of every pair: a (B, N, 6), b (B, M, 6) as [centre, size] -> (B, N, M)."""
    a_lo, a_hi = a[..., None, :3] - a[..., None, 3:] / 2, a[..., None, :3] + a[..., None, 3:] / 2
    b_lo, b_hi = b[..., None, :, :3] - b[..., None, :, 3:] / 2, b[..., None, :, :3] + b[..., None, :, 3:] / 2
    inter = (torch.minimum(a_hi, b_hi) - torch.maximum(a_lo, b_lo)).clamp(min=0).prod(-1)
    vol_a = a[..., 3:].clamp(min=0).prod(-1)[..., :, None]
    vol_b = b[..., 3:].clamp(min=0).prod(-1)[..., None, :]
    return inter / (vol_a + vol_b - inter).clamp(min=1e-8)


def iou_pair_mask(classes: torch.Tensor) -> torch.Tensor:
    """Pairs the IoU loss penalises: distinct, both non-empty, and not a wall with a non-wall.
    classes (B, N) category indices -> (B, N, N) bool."""
    real = classes != EMPTY_INDEX
    wall = classes == WALL_INDEX
    pairs = real[:, :, None] & real[:, None, :]
    wall_vs_other = wall[:, :, None] ^ wall[:, None, :]
    diagonal = torch.eye(classes.shape[1], dtype=torch.bool, device=classes.device)[None]
    return pairs & ~wall_vs_other & ~diagonal


class GaussianDiffusion:
    def __init__(self, steps: int = 1000, beta_start: float = 1e-4, beta_end: float = 0.02,
                 prediction: Prediction = "eps"):
        if prediction not in ("eps", "v"):
            raise ValueError(f"prediction must be 'eps' or 'v', got {prediction!r}")
        self.steps = steps
        self.prediction = prediction
        betas = torch.linspace(beta_start, beta_end, steps, dtype=torch.float64)
        alphas_cumprod = torch.cumprod(1 - betas, dim=0)
        prev = torch.cat([torch.ones(1, dtype=torch.float64), alphas_cumprod[:-1]])
        self.betas = betas.float()
        self.alphas_cumprod = alphas_cumprod.float()
        self.posterior_variance = (betas * (1 - prev) / (1 - alphas_cumprod)).float()
        self.posterior_log_variance = torch.log(torch.cat([self.posterior_variance[1:2], self.posterior_variance[1:]]))
        self.posterior_mean_x0 = (betas * prev.sqrt() / (1 - alphas_cumprod)).float()
        self.posterior_mean_xt = ((1 - prev) * (1 - betas).sqrt() / (1 - alphas_cumprod)).float()

    @staticmethod
    def _at(values: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return values.to(t.device)[t][:, None, None]

    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        a = self._at(self.alphas_cumprod, t)
        return a.sqrt() * x0 + (1 - a).sqrt() * noise

    def target(self, x0: torch.Tensor, noise: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        if self.prediction == "eps":
            return noise
        a = self._at(self.alphas_cumprod, t)
        return a.sqrt() * noise - (1 - a).sqrt() * x0

    def x0_and_eps(self, x_t: torch.Tensor, t: torch.Tensor, out: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        a = self._at(self.alphas_cumprod, t)
        if self.prediction == "eps":
            x0 = (x_t - (1 - a).sqrt() * out) / a.sqrt()
            return x0, out
        x0 = a.sqrt() * x_t - (1 - a).sqrt() * out
        eps = (1 - a).sqrt() * x_t + a.sqrt() * out
        return x0, eps

    # --- training ---------------------------------------------------------------------------

    def loss(self, model, x0: torch.Tensor, cond: Condition, *, box_weight: float = 1.0,
             class_weight: float = 1.0, iou_weight: float = 0.1, cond_drop: float = 0.1,
             generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
        batch = x0.shape[0]
        t = torch.randint(0, self.steps, (batch,), device=x0.device, generator=generator)
        noise = torch.randn(x0.shape, device=x0.device, generator=generator)
        x_t = self.q_sample(x0, t, noise)
        drop = torch.rand(batch, device=x0.device, generator=generator) < cond_drop
        out = model(x_t, t, cond.tokens, cond.mask, drop)
        err = (out.float() - self.target(x0, noise, t)) ** 2
        box = err[..., :6].mean()
        cls = err[..., 6:].mean()
        losses = {"box": box, "class": cls}
        total = box_weight * box + class_weight * cls
        if iou_weight > 0:
            x0_hat, _ = self.x0_and_eps(x_t, t, out.float())
            boxes = (x0_hat[..., :6].clamp(-1, 1) + 1) / 2
            mask = iou_pair_mask(x0[..., 6:].argmax(-1))
            iou = box_iou(boxes, boxes)
            per_sample = (iou * mask).sum((1, 2)) / mask.sum((1, 2)).clamp(min=1)
            # Weighted by ᾱ_t: x̂0 is only meaningful at low noise. iou_weight = 0.1 is the paper's.
            iou_loss = (iou_weight * self.alphas_cumprod.to(x0.device)[t] * per_sample).mean()
            losses["iou"] = iou_loss
            total = total + iou_loss
        losses["total"] = total
        return losses

    # --- sampling ---------------------------------------------------------------------------

    def _predict(self, model, x_t: torch.Tensor, t: torch.Tensor, cond: Condition, guidance: float) -> torch.Tensor:
        """The network output, with classifier-free guidance when guidance != 1."""
        batch = x_t.shape[0]
        t_batch = torch.full((batch,), int(t), device=x_t.device, dtype=torch.long)
        if guidance == 1.0:
            return model(x_t, t_batch, cond.tokens, cond.mask, None).float()
        both = model(torch.cat([x_t, x_t]), torch.cat([t_batch, t_batch]),
                     torch.cat([cond.tokens, cond.tokens]), torch.cat([cond.mask, cond.mask]),
                     torch.cat([torch.zeros(batch, dtype=torch.bool, device=x_t.device),
                                torch.ones(batch, dtype=torch.bool, device=x_t.device)])).float()
        conditional, unconditional = both[:batch], both[batch:]
        return unconditional + guidance * (conditional - unconditional)

    def _impose(self, x: torch.Tensor, inpaint: Inpaint | None, t: int | None,
                generator: torch.Generator | None) -> torch.Tensor:
        """RePaint: overwrite the known slots with the known x0 noised to step t (exact at None)."""
        if inpaint is None:
            return x
        if t is None:
            known = inpaint.x0
        else:
            noise = torch.randn(x.shape, device=x.device, generator=generator)
            known = self.q_sample(inpaint.x0, torch.full((x.shape[0],), t, device=x.device, dtype=torch.long), noise)
        return torch.where(inpaint.known[..., None], known, x)

    @torch.no_grad()
    def sample_ddpm(self, model, shape: tuple[int, int, int], cond: Condition, *, guidance: float = 1.0,
                    inpaint: Inpaint | None = None, generator: torch.Generator | None = None,
                    device: torch.device | str = "cpu") -> torch.Tensor:
        x = torch.randn(shape, device=device, generator=generator)
        for step in range(self.steps - 1, -1, -1):
            x = self._impose(x, inpaint, step, generator)
            t = torch.full((shape[0],), step, device=device, dtype=torch.long)
            x0, _ = self.x0_and_eps(x, t, self._predict(model, x, step, cond, guidance))
            x0 = x0.clamp(-1, 1)
            mean = self._at(self.posterior_mean_x0, t) * x0 + self._at(self.posterior_mean_xt, t) * x
            if step > 0:
                noise = torch.randn(shape, device=device, generator=generator)
                x = mean + (0.5 * self._at(self.posterior_log_variance, t)).exp() * noise
            else:
                x = mean
        return self._impose(x, inpaint, None, generator)

    def ddim_timesteps(self, steps: int) -> list[int]:
        if not 1 <= steps <= self.steps:
            raise ValueError(f"steps must be in 1..{self.steps}, got {steps}")
        return sorted({round(i * (self.steps - 1) / max(steps - 1, 1)) for i in range(steps)}, reverse=True) \
            if steps > 1 else [self.steps - 1]

    @torch.no_grad()
    def sample_ddim(self, model, shape: tuple[int, int, int], cond: Condition, *, steps: int = 50,
                    guidance: float = 1.0, eta: float = 0.0, inpaint: Inpaint | None = None,
                    generator: torch.Generator | None = None, device: torch.device | str = "cpu") -> torch.Tensor:
        schedule = self.ddim_timesteps(steps)
        x = torch.randn(shape, device=device, generator=generator)
        abar = self.alphas_cumprod.to(device)
        for i, step in enumerate(schedule):
            x = self._impose(x, inpaint, step, generator)
            t = torch.full((shape[0],), step, device=device, dtype=torch.long)
            x0, _ = self.x0_and_eps(x, t, self._predict(model, x, step, cond, guidance))
            x0 = x0.clamp(-1, 1)
            a = abar[step]
            a_prev = abar[schedule[i + 1]] if i + 1 < len(schedule) else torch.tensor(1.0, device=device)
            # Re-derive ε from the clamped x0 so the update stays consistent with it.
            eps = (x - a.sqrt() * x0) / (1 - a).sqrt()
            sigma = eta * ((1 - a_prev) / (1 - a) * (1 - a / a_prev)).clamp(min=0).sqrt()
            direction = (1 - a_prev - sigma ** 2).clamp(min=0).sqrt() * eps
            x = a_prev.sqrt() * x0 + direction
            if eta > 0 and i + 1 < len(schedule):
                x = x + sigma * torch.randn(shape, device=device, generator=generator)
        return self._impose(x, inpaint, None, generator)
