"""Gaussian diffusion over box-layout slots: the schedule, the training loss and the samplers.

- DDPM with T = 1000 linear betas 1e-4..0.02; the network predicts ε or v.
- Loss: per-group MSE on the network's target (box dims 0:6 and class dims 6:20 weighted
  separately) plus the BuildingBlock IoU loss on the predicted x̂0, weighted 0.1·ᾱ_t, over pairs
  of distinct non-empty slots, excluding wall-vs-other pairs (openings live inside walls) and
  every pair that overlaps in the ground truth (wall corners, roof with chimney, balcony with
  railing: the data has them, so penalising them fights the data). An optional attachment term
  pulls each opening's x̂0 centre, along its host wall's normal, to where the ground truth has
  it relative to the wall (the host is the wall it overlaps most in the ground truth); an
  optional opening-size term does the same for its plan size across and along that wall.
- Self-conditioning, for a denoiser that takes it: in training, half the rows first get the
  network's own x̂0 (no gradient) as `previous`, the other half none; a fixed val batch (`t`
  given) always gets it, as every sampler step after the first does.
- Samplers: ancestral DDPM, DDIM with any number of steps, both with classifier-free guidance,
  RePaint-style inpainting (known slots are re-noised to the current step and written
  over the sample at every step, and written exactly at the end) and energy guidance
  (`bb_usd.model.energies`: x̂0 moved down attachment, support and overlap energies over the
  last part of the schedule, known slots held).

- Slots: axis-aligned (20 channels), or oriented (`bb_usd.model.slots`: plan size as along and
  across plus an orientation channel), which the chain runs in while its inputs, outputs, losses
  on x̂0 and energies stay axis-aligned.

Every denoiser called here has the signature
    model(x_t, t, text, text_mask, drop_text) -> prediction, all shaped like x_t,
and a denoiser with `takes_attributes = True` also takes `attributes=` (B, A) prompt-attribute
indices (`bb_usd.model.attributes`); `denoise` passes them only to such a denoiser.

Why one file past 450 lines: the loss and both samplers are read off one schedule (the same
q(x_t | x_0), x̂0 and ε/v conversions), as in DiT's and improved-diffusion's
`gaussian_diffusion.py`; split apart, each half would re-derive or import the other's algebra.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import torch

from bb_usd.layout import CATEGORIES, EMPTY_INDEX, SLOT_DIM
from bb_usd.model.energies import EnergyGuidance
from bb_usd.model.slots import ORIENTED_DIM, axis_aligned, oriented, reoriented

WALL_INDEX = CATEGORIES.index("wall")
OPENING_INDICES = (CATEGORIES.index("door"), CATEGORIES.index("window"))
# The attachment term's scale in network units (2 = the building's largest extent): about 0.1 m
# on a 21 m building, so an opening a wall's thickness off costs about 3 before weighting.
ATTACH_SCALE = 0.01
Prediction = Literal["eps", "v"]


@dataclass(frozen=True)
class Condition:
    """The condition of a batch: text token embeddings (B, L, D), their mask (B, L), and the
    prompt's attribute indices (B, A), or None for a model conditioned on text alone."""

    tokens: torch.Tensor
    mask: torch.Tensor
    attributes: torch.Tensor | None = None
    # For a denoiser with `text_context`: what it computes of the fields above (and the row
    # drops of `drop`) once for a whole sampling chain; `chain_condition` fills it.
    context: object | None = None
    drop: torch.Tensor | None = None


def denoise(
    model,
    x_t: torch.Tensor,
    t: torch.Tensor,
    cond: Condition,
    drop: torch.Tensor | None,
    previous: torch.Tensor | None = None,
) -> torch.Tensor:
    """One network call; attributes, and the x̂0 of the step before, go only to a denoiser that
    takes them."""
    extra: dict[str, object] = {}
    if getattr(model, "takes_attributes", False):
        extra["attributes"] = cond.attributes
    if getattr(model, "takes_self_condition", False):
        extra["previous"] = previous
    if cond.context is not None:
        extra["context"] = cond.context
    return model(x_t, t, cond.tokens, cond.mask, drop, **extra)


def chain_condition(model, cond: Condition, guidance: float) -> Condition:
    """The condition every step of a sampling chain reads: for classifier-free guidance, the
    batch twice over with its second half dropped, so both passes run as one network call; and
    for a denoiser that has `text_context` (the Transformer), its cross-attention keys and
    values, computed here once instead of at every step."""
    if guidance != 1.0:
        batch = cond.tokens.shape[0]
        cond = Condition(
            tokens=torch.cat([cond.tokens, cond.tokens]),
            mask=torch.cat([cond.mask, cond.mask]),
            attributes=None if cond.attributes is None else torch.cat([cond.attributes] * 2),
            drop=torch.arange(2 * batch, device=cond.tokens.device) >= batch,
        )
    if hasattr(model, "text_context"):
        attributes = cond.attributes if getattr(model, "takes_attributes", False) else None
        cond = replace(cond, context=model.text_context(cond.tokens, cond.mask, cond.drop, attributes))
    return cond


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


def iou_pair_mask(classes: torch.Tensor, boxes: torch.Tensor | None = None) -> torch.Tensor:
    """Pairs the IoU loss penalises: distinct, both non-empty, not a wall with a non-wall and,
    given the ground-truth boxes (B, N, 6) as [centre, size], not overlapping in them.
    classes (B, N) category indices -> (B, N, N) bool."""
    real = classes != EMPTY_INDEX
    wall = classes == WALL_INDEX
    pairs = real[:, :, None] & real[:, None, :]
    wall_vs_other = wall[:, :, None] ^ wall[:, None, :]
    diagonal = torch.eye(classes.shape[1], dtype=torch.bool, device=classes.device)[None]
    mask = pairs & ~wall_vs_other & ~diagonal
    if boxes is not None:
        mask = mask & ~(box_iou(boxes, boxes) > 0)
    return mask


def host_walls(classes: torch.Tensor, boxes: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """For each opening slot, the wall slot it overlaps most in `boxes` (B, N, 6).
    Returns (host index (B, N), has_host (B, N) bool: an opening that overlaps some wall)."""
    lo, hi = boxes[..., :3] - boxes[..., 3:] / 2, boxes[..., :3] + boxes[..., 3:] / 2
    inter = (
        (torch.minimum(hi[:, :, None], hi[:, None]) - torch.maximum(lo[:, :, None], lo[:, None])).clamp(min=0).prod(-1)
    )
    opening = (classes[..., None] == torch.tensor(OPENING_INDICES, device=classes.device)).any(-1)
    inter = inter * (classes == WALL_INDEX)[:, None, :]
    best, host = inter.max(-1)
    return host, opening & (best > 0)


def normal_axis(sizes: torch.Tensor) -> torch.Tensor:
    """A wall's normal: its thinner horizontal axis (0 = x, 1 = y), from sizes (..., 3)."""
    return (sizes[..., 1] < sizes[..., 0]).long()


def attachment_error(x0_hat: torch.Tensor, x0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per opening slot, the error of its centre along its host wall's normal, relative to the
    wall, in x̂0 against the ground truth x0 (both network space). Returns (error (B, N),
    mask (B, N) of openings that have a host)."""
    classes = x0[..., 6:].argmax(-1)
    host, has_host = host_walls(classes, (x0[..., :6] + 1) / 2)  # sizes are sizes in [0, 1] only
    axis = normal_axis(x0[..., 3:6].gather(1, host[..., None].expand(-1, -1, 3)))

    def offset(x: torch.Tensor) -> torch.Tensor:
        wall_centre = x[..., :3].gather(1, host[..., None].expand(-1, -1, 3))
        return (x[..., :3] - wall_centre).gather(-1, axis[..., None])[..., 0]

    return offset(x0_hat) - offset(x0), has_host


def opening_size_error(x0_hat: torch.Tensor, x0: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per opening slot, the error of its plan size across and along its host wall (the wall it
    overlaps most in the ground truth, whose normal the ground truth gives), in x̂0 against the
    ground truth x0 (network space). Returns (error (B, N, 2), mask (B, N) of openings with a host)."""
    classes = x0[..., 6:].argmax(-1)
    host, has_host = host_walls(classes, (x0[..., :6] + 1) / 2)
    across = normal_axis(x0[..., 3:6].gather(1, host[..., None].expand(-1, -1, 3)))
    axes = torch.stack([across, 1 - across], dim=-1) + 3  # size channels: across, along
    return x0_hat.gather(-1, axes) - x0.gather(-1, axes), has_host


def _opening_loss(error: torch.Tensor, has_host: torch.Tensor, abar: torch.Tensor) -> torch.Tensor:
    """Smooth L1 of an opening term's error (B, N) or (B, N, K) in units of ATTACH_SCALE
    (quadratic within 0.1 m, linear beyond, so a wildly wrong x̂0 at moderate noise cannot
    dominate the batch), weighted by ᾱ_t (B,), averaged over the openings that have a host."""
    per_opening = torch.nn.functional.smooth_l1_loss(error / ATTACH_SCALE, torch.zeros_like(error), reduction="none")
    if per_opening.dim() == 3:
        per_opening = per_opening.sum(-1)
    return (abar[:, None] * per_opening * has_host).sum() / has_host.sum().clamp(min=1)


class GaussianDiffusion:
    def __init__(
        self,
        steps: int = 1000,
        beta_start: float = 1e-4,
        beta_end: float = 0.02,
        prediction: Prediction = "eps",
        oriented: bool = False,
    ):
        if prediction not in ("eps", "v"):
            raise ValueError(f"prediction must be 'eps' or 'v', got {prediction!r}")
        self.steps = steps
        self.prediction = prediction
        # Oriented slots (`bb_usd.model.slots`): the chain runs in them, everything outside it
        # (data, known slots, energies, losses on x̂0, samples) stays axis-aligned.
        self.oriented = oriented
        self.slot_dim = ORIENTED_DIM if oriented else SLOT_DIM
        betas = torch.linspace(beta_start, beta_end, steps, dtype=torch.float64)
        alphas_cumprod = torch.cumprod(1 - betas, dim=0)
        prev = torch.cat([torch.ones(1, dtype=torch.float64), alphas_cumprod[:-1]])
        self.betas = betas.float()
        self.alphas_cumprod = alphas_cumprod.float()
        self.posterior_variance = (betas * (1 - prev) / (1 - alphas_cumprod)).float()
        self.posterior_log_variance = torch.log(torch.cat([self.posterior_variance[1:2], self.posterior_variance[1:]]))
        self.posterior_mean_x0 = (betas * prev.sqrt() / (1 - alphas_cumprod)).float()
        self.posterior_mean_xt = ((1 - prev) * (1 - betas).sqrt() / (1 - alphas_cumprod)).float()

    def chain_slots(self, x: torch.Tensor) -> torch.Tensor:
        """Axis-aligned slots (..., 20) as the chain holds them."""
        return oriented(x) if self.oriented else x

    def axis_slots(self, x: torch.Tensor, *, hard: bool) -> torch.Tensor:
        """Chain slots as axis-aligned ones (`hard`: orientation by its sign, as a sample decodes)."""
        return axis_aligned(x, hard=hard) if self.oriented else x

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

    def loss(
        self,
        model,
        x0: torch.Tensor,
        cond: Condition,
        *,
        box_weight: float = 1.0,
        class_weight: float = 1.0,
        iou_weight: float = 0.1,
        attach_weight: float = 0.0,
        opening_size_weight: float = 0.0,
        cond_drop: float = 0.1,
        generator: torch.Generator | None = None,
        t: torch.Tensor | None = None,
        noise: torch.Tensor | None = None,
    ) -> dict[str, torch.Tensor]:
        """The training losses of one batch of axis-aligned slots `x0`. `t` and `noise` (shaped
        like the chain's slots) may be given to score a fixed val batch the same way every time;
        otherwise they are drawn."""
        batch = x0.shape[0]
        target_x0 = self.chain_slots(x0)
        fixed = t is not None
        if t is None:
            t = torch.randint(0, self.steps, (batch,), device=x0.device, generator=generator)
        if noise is None:
            noise = torch.randn(target_x0.shape, device=x0.device, generator=generator)
        x_t = self.q_sample(target_x0, t, noise)
        drop = (
            torch.rand(batch, device=x0.device, generator=generator) < cond_drop
            if cond_drop > 0
            else torch.zeros(batch, dtype=torch.bool, device=x0.device)
        )
        out = denoise(model, x_t, t, cond, drop, self._previous_estimate(model, x_t, t, cond, drop, fixed, generator))
        err = (out.float() - self.target(target_x0, noise, t)) ** 2
        box = torch.cat([err[..., :6], err[..., SLOT_DIM:]], dim=-1).mean()  # the orientation is box
        cls = err[..., 6:SLOT_DIM].mean()
        losses = {"box": box, "class": cls}
        total = box_weight * box + class_weight * cls
        # Both x̂0 terms are weighted by ᾱ_t: x̂0 is only meaningful at low noise.
        abar = self.alphas_cumprod.to(x0.device)[t]
        x0_hat = (
            self.axis_slots(self.x0_and_eps(x_t, t, out.float())[0], hard=False)
            if iou_weight > 0 or attach_weight > 0 or opening_size_weight > 0
            else None
        )
        if iou_weight > 0:
            assert x0_hat is not None  # taken above whenever a term on it is weighted
            boxes = (x0_hat[..., :6].clamp(-1, 1) + 1) / 2
            mask = iou_pair_mask(x0[..., 6:].argmax(-1), (x0[..., :6] + 1) / 2)
            iou = box_iou(boxes, boxes)
            per_sample = (iou * mask).sum((1, 2)) / mask.sum((1, 2)).clamp(min=1)
            iou_loss = (iou_weight * abar * per_sample).mean()  # iou_weight = 0.1 is the paper's
            losses["iou"] = iou_loss
            total = total + iou_loss
        # The opening terms: the centre across the host wall, and the plan size across and along
        # it (a denoiser unsure which way the wall runs otherwise averages the two).
        for name, weight, error_of in (
            ("attach", attach_weight, attachment_error),
            ("opening_size", opening_size_weight, opening_size_error),
        ):
            if weight > 0:
                assert x0_hat is not None  # taken above whenever a term on it is weighted
                error, has_host = error_of(x0_hat, x0)
                losses[name] = weight * _opening_loss(error, has_host, abar)
                total = total + losses[name]
        losses["total"] = total
        return losses

    def _previous_estimate(
        self,
        model,
        x_t: torch.Tensor,
        t: torch.Tensor,
        cond: Condition,
        drop: torch.Tensor,
        fixed: bool,
        generator: torch.Generator | None,
    ) -> torch.Tensor | None:
        """Self-conditioning's `previous` for a training batch: the network's clamped x̂0 on
        every row of a fixed batch, else on a random half and zero on the rest; None for a
        denoiser that does not take it."""
        if not getattr(model, "takes_self_condition", False):
            return None
        with torch.no_grad():
            estimate = self.x0_and_eps(x_t, t, denoise(model, x_t, t, cond, drop).float())[0].clamp(-1, 1)
        if fixed:
            return estimate
        keep = torch.rand(x_t.shape[0], device=x_t.device, generator=generator) < 0.5
        return torch.where(keep[:, None, None], estimate, torch.zeros_like(estimate))

    # --- sampling ---------------------------------------------------------------------------

    def _predict(
        self, model, x_t: torch.Tensor, t: int, cond: Condition, guidance: float, previous: torch.Tensor | None
    ) -> torch.Tensor:
        """The network output for `cond` from `chain_condition`, with classifier-free guidance
        when guidance != 1; `previous` is the step before's x̂0 (None at the first step), for a
        self-conditioning denoiser."""
        batch = x_t.shape[0]
        t_batch = torch.full((batch,), int(t), device=x_t.device, dtype=torch.long)
        if guidance == 1.0:
            return denoise(model, x_t, t_batch, cond, None, previous).float()
        both = denoise(
            model,
            torch.cat([x_t, x_t]),
            torch.cat([t_batch, t_batch]),
            cond,
            cond.drop,
            None if previous is None else torch.cat([previous, previous]),
        ).float()
        conditional, unconditional = both[:batch], both[batch:]
        return unconditional + guidance * (conditional - unconditional)

    def _impose(
        self, x: torch.Tensor, inpaint: Inpaint | None, t: int | None, generator: torch.Generator | None
    ) -> torch.Tensor:
        """RePaint: overwrite the known slots with the known x0 noised to step t (exact at None)."""
        if inpaint is None:
            return x
        known = self.chain_slots(inpaint.x0)
        if t is not None:
            noise = torch.randn(x.shape, device=x.device, generator=generator)
            known = self.q_sample(known, torch.full((x.shape[0],), t, device=x.device, dtype=torch.long), noise)
        return torch.where(inpaint.known[..., None], known, x)

    def _guide(
        self, x0: torch.Tensor, step: int, energy: EnergyGuidance | None, inpaint: Inpaint | None
    ) -> torch.Tensor:
        """x̂0 moved down the layout energies, over the guidance's span of the schedule."""
        if energy is None or not energy.active(step, self.steps):
            return x0
        known = None if inpaint is None else inpaint.known
        if not self.oriented:
            return energy.correct(x0, known)
        return reoriented(energy.correct(self.axis_slots(x0, hard=True), known), x0)

    @torch.no_grad()
    def sample_ddpm(
        self,
        model,
        shape: tuple[int, int, int],
        cond: Condition,
        *,
        guidance: float = 1.0,
        energy: EnergyGuidance | None = None,
        inpaint: Inpaint | None = None,
        generator: torch.Generator | None = None,
        device: torch.device | str = "cpu",
    ) -> torch.Tensor:
        """Axis-aligned slots `shape` (B, N, 20) by ancestral sampling."""
        shape = (*shape[:-1], self.slot_dim)
        x = torch.randn(shape, device=device, generator=generator)
        cond = chain_condition(model, cond, guidance)
        previous = None
        for step in range(self.steps - 1, -1, -1):
            x = self._impose(x, inpaint, step, generator)
            t = torch.full((shape[0],), step, device=device, dtype=torch.long)
            x0, _ = self.x0_and_eps(x, t, self._predict(model, x, step, cond, guidance, previous))
            previous = x0 = x0.clamp(-1, 1)  # self-conditioning reads x̂0 as trained: before the energies
            x0 = self._guide(x0, step, energy, inpaint)
            mean = self._at(self.posterior_mean_x0, t) * x0 + self._at(self.posterior_mean_xt, t) * x
            if step > 0:
                noise = torch.randn(shape, device=device, generator=generator)
                x = mean + (0.5 * self._at(self.posterior_log_variance, t)).exp() * noise
            else:
                x = mean
        return self.axis_slots(self._impose(x, inpaint, None, generator), hard=True)

    def ddim_timesteps(self, steps: int) -> list[int]:
        if not 1 <= steps <= self.steps:
            raise ValueError(f"steps must be in 1..{self.steps}, got {steps}")
        return (
            sorted({round(i * (self.steps - 1) / max(steps - 1, 1)) for i in range(steps)}, reverse=True)
            if steps > 1
            else [self.steps - 1]
        )

    @torch.no_grad()
    def sample_ddim(
        self,
        model,
        shape: tuple[int, int, int],
        cond: Condition,
        *,
        steps: int = 50,
        guidance: float = 1.0,
        energy: EnergyGuidance | None = None,
        eta: float = 0.0,
        inpaint: Inpaint | None = None,
        generator: torch.Generator | None = None,
        device: torch.device | str = "cpu",
    ) -> torch.Tensor:
        """Axis-aligned slots `shape` (B, N, 20) by DDIM over `steps` of the schedule."""
        schedule = self.ddim_timesteps(steps)
        shape = (*shape[:-1], self.slot_dim)
        x = torch.randn(shape, device=device, generator=generator)
        abar = self.alphas_cumprod.to(device)
        cond = chain_condition(model, cond, guidance)
        previous = None
        for i, step in enumerate(schedule):
            x = self._impose(x, inpaint, step, generator)
            t = torch.full((shape[0],), step, device=device, dtype=torch.long)
            x0, _ = self.x0_and_eps(x, t, self._predict(model, x, step, cond, guidance, previous))
            previous = x0 = x0.clamp(-1, 1)
            a = abar[step]
            a_prev = abar[schedule[i + 1]] if i + 1 < len(schedule) else torch.tensor(1.0, device=device)
            # Re-derive ε from the clamped x0 so the update stays consistent with it; the energy
            # correction comes after, so it moves the sample rather than being undone by ε.
            eps = (x - a.sqrt() * x0) / (1 - a).sqrt()
            x0 = self._guide(x0, step, energy, inpaint)
            sigma = eta * ((1 - a_prev) / (1 - a) * (1 - a / a_prev)).clamp(min=0).sqrt()
            direction = (1 - a_prev - sigma**2).clamp(min=0).sqrt() * eps
            x = a_prev.sqrt() * x0 + direction
            if eta > 0 and i + 1 < len(schedule):
                x = x + sigma * torch.randn(shape, device=device, generator=generator)
        return self.axis_slots(self._impose(x, inpaint, None, generator), hard=True)
