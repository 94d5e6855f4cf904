"""Training: one loop for the Transformer, the DiffuScene-style and the ATISS-style models.

`bb-usd train --config CONFIG.toml` runs `train(load_config(path))` (the config:
`train_config.py`). The run folder holds train.jsonl, the resume state (`resume_state.py`) and,
at the end, model.pt (the EMA weights as a shippable checkpoint). Re-running the same command
resumes from the resume state.

train.jsonl has one line per `log_every` steps with every loss group averaged over the
interval; every `val_every` steps that line also holds the EMA model's losses on one fixed val
batch (fixed buildings, steps and noise, so the curve is comparable step to step), and every
`structure_every` steps (and once at the start of every sitting) a line holds the structure
of layouts the EMA model samples for the first STRUCTURE_PROMPTS val prompts: floating
openings, openings inside a wall's slab, wall ends that meet, roof cover, storeys within ±1.

Precision is chosen by measurement (`precision = "auto"`, the default): one forward and
backward of this run's network at a small batch, timed in float32 and under bf16 autocast;
bf16 is used only where it is measurably faster (a CPU without native bf16 emulates it, about
18x slower). The choice and its reason are printed and logged; a config may force either.

Scale-out: under `torchrun --nproc-per-node K`, each process trains on its own batches and
DistributedDataParallel averages gradients (gloo on CPU, NCCL on CUDA); rank 0 alone writes.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import torch
from torch import distributed as dist
from torch import nn
from tqdm import tqdm

from bb_usd.errors import InputError
from bb_usd.model.attributes import attribute_indices
from bb_usd.model.checkpoint import LoadedModel, build_network, save_checkpoint
from bb_usd.model.data import LayoutBatches, prepare
from bb_usd.model.diffusion import Condition, GaussianDiffusion
from bb_usd.model.resume_state import load_resume_state, save_resume_state
from bb_usd.model.sample import SamplerSettings, decode, run_sampler
from bb_usd.model.slots import ORIENTED_DIM
from bb_usd.model.text import ENCODER_ID, cached_token_embeddings, pad_tokens
from bb_usd.model.train_config import TrainConfig, diffusion_kwargs, learning_rate, model_kwargs, resumable_fields
from bb_usd.prompt import parse_prompt

if TYPE_CHECKING:
    from bb_usd.model.atiss import ATISSModel

VAL_BATCH = 64
STRUCTURE_PROMPTS = 24
# Raw, as the model samples: the energies (on by default since this probe was written) would hide
# what training does to floating openings. The text-only run's probes up to step 5,500 were
# sampled with them, so its log reads about 0 % floating where the shipped run's reads 34 %.
STRUCTURE_SAMPLER = SamplerSettings(sampler="ddim", steps=25, guidance=1.0, energy_guidance=False)
BF16_MIN_SPEEDUP = 1.2  # bf16 must beat fp32 by this much to be worth its rounding


class Objective(nn.Module):
    """The family's training loss as a module, so DDP's forward hooks see every family alike."""

    def __init__(self, config: TrainConfig, network: nn.Module, diffusion: GaussianDiffusion | None):
        super().__init__()
        self.config = config
        self.network = network
        self.diffusion = diffusion

    def forward(
        self,
        x0: torch.Tensor,
        tokens: torch.Tensor,
        mask: torch.Tensor,
        attributes: torch.Tensor | None = None,
        t: torch.Tensor | None = None,
        noise: torch.Tensor | None = None,
        cond_drop: float | None = None,
    ) -> dict[str, torch.Tensor]:
        cond = Condition(tokens=tokens, mask=mask, attributes=attributes)
        if self.diffusion is None:
            # The one family without a diffusion is the autoregressive ATISS baseline.
            return cast("ATISSModel", self.network).loss(x0, cond)
        c = self.config
        return self.diffusion.loss(
            self.network,
            x0,
            cond,
            box_weight=c.box_weight,
            class_weight=c.class_weight,
            iou_weight=c.iou_weight,
            attach_weight=c.attach_weight,
            opening_size_weight=c.opening_size_weight,
            cond_drop=c.cond_drop if cond_drop is None else cond_drop,
            t=t,
            noise=noise,
        )


def choose_precision(
    config: TrainConfig, network: nn.Module, objective: nn.Module, batches: LayoutBatches, device: str
) -> tuple[bool, str]:
    """(use bf16 autocast, why). "auto" times one forward and backward of a small batch each
    way, best of 3 after a warm-up, on this run's own network."""
    if config.precision != "auto":
        return config.precision == "bf16", f"forced by the config (precision = {config.precision!r})"
    state = copy.deepcopy(network.state_dict())
    rng = copy.deepcopy(batches.rng.bit_generator.state)
    x0, cond = batches.next(8)
    batches.rng.bit_generator.state = rng  # probing must not change the run's data

    def seconds(bf16: bool) -> float:
        best = math.inf
        for attempt in range(4):
            started = time.perf_counter()
            with torch.autocast(device_type=device, dtype=torch.bfloat16, enabled=bf16):
                losses = objective(
                    x0.to(device),
                    cond.tokens.to(device),
                    cond.mask.to(device),
                    None if cond.attributes is None else cond.attributes.to(device),
                )
            losses["total"].float().backward()
            if attempt:
                best = min(best, time.perf_counter() - started)
        network.zero_grad(set_to_none=True)
        return best

    with torch.random.fork_rng(devices=[]):
        fp32, bf16 = seconds(False), seconds(True)
    network.load_state_dict(state)
    ratio = fp32 / bf16
    if ratio >= BF16_MIN_SPEEDUP:
        return (
            True,
            f"bf16 autocast measured {ratio:.2f}x faster than fp32 here "
            f"({bf16:.3f} s against {fp32:.3f} s a probe step)",
        )
    return False, (
        f"bf16 autocast measured {1 / ratio:.2f}x the time of fp32 here ({bf16:.3f} s against "
        f"{fp32:.3f} s a probe step; bf16 needs >= {BF16_MIN_SPEEDUP}x to be used)"
    )


def _distributed() -> tuple[int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    return (dist.get_rank(), world) if world > 1 else (0, 1)


class ValProbe:
    """What a run measures on the val split while it trains: the EMA model's losses on one fixed
    batch, and the structure of layouts it samples for the first val prompts."""

    def __init__(self, config: TrainConfig, records, tokens: dict[str, torch.Tensor]):
        from bb_usd.model.evaluate import test_prompts

        self.config = config
        buildings = prepare(records, config.n_slots)
        fixed = LayoutBatches(buildings, tokens, n_slots=config.n_slots, padding=config.padding, seed=12345)
        self.x0, self.cond = fixed.next(VAL_BATCH)
        g = torch.Generator().manual_seed(54321)
        self.t = torch.linspace(0, 999, VAL_BATCH).round().long()
        chain_dim = ORIENTED_DIM if config.oriented else self.x0.shape[-1]  # the noise is the chain's
        self.noise = torch.randn((*self.x0.shape[:-1], chain_dim), generator=g)
        pairs = test_prompts(records[:STRUCTURE_PROMPTS])
        self.prompts = [text for text, _ in pairs]
        self.stated = [stated for _, stated in pairs]
        text = pad_tokens([tokens[p] for p in self.prompts])
        attributes = torch.from_numpy(np.stack([attribute_indices(parse_prompt(p)) for p in self.prompts]))
        self.prompt_cond = Condition(tokens=text.tokens, mask=text.mask, attributes=attributes)

    @torch.no_grad()
    def losses(self, objective: "Objective", device: str) -> dict[str, float]:
        cond = self.cond
        assert cond.attributes is not None  # LayoutBatches gives every batch its attribute indices
        with torch.random.fork_rng(devices=[]):  # probing must not move the run's RNG
            values = objective(
                self.x0.to(device),
                cond.tokens.to(device),
                cond.mask.to(device),
                cond.attributes.to(device),
                t=self.t.to(device),
                noise=self.noise.to(device),
                cond_drop=0.0,
            )
        return {f"val_{k}": round(float(v), 5) for k, v in values.items()}

    @torch.no_grad()
    def structure(self, model: LoadedModel) -> dict[str, float | None]:
        from bb_usd.metrics.faithfulness import faithfulness
        from bb_usd.metrics.structure import set_structure
        from bb_usd.rules import recover_metres

        cond = self.prompt_cond
        if not getattr(model.network, "takes_attributes", False):
            cond = Condition(tokens=cond.tokens, mask=cond.mask)
        with torch.random.fork_rng(devices=[]):
            slots = run_sampler(model, cond, STRUCTURE_SAMPLER, torch.Generator().manual_seed(0))
        layouts = [recover_metres(unit) if unit.boxes else [] for unit in decode(slots.cpu())]
        structure = set_structure(layouts)
        faith = faithfulness(list(zip(self.stated, layouts)), None)
        keys = (
            "floating_openings",
            "openings_inside_slab",
            "opening_gap_median_m",
            "wall_ends_meeting",
            "roof_cover",
            "mean_boxes",
        )
        out = {k: None if structure[k] is None else round(structure[k], 4) for k in keys}
        out["storeys_pm1"] = (faith.get("checks") or {}).get("storeys", {}).get("share")
        return out


def train(config: TrainConfig, progress: bool = True) -> Path:
    from bb_usd.dataset.build import load_split

    rank, world = _distributed()
    if config.threads:
        torch.set_num_threads(config.threads)
    device = "cuda" if torch.cuda.is_available() else "cpu"
    torch.manual_seed(config.seed + rank)
    out = config.out
    out.mkdir(parents=True, exist_ok=True)

    records = load_split(config.data, "train")
    buildings = prepare(records, config.n_slots)
    val_records = load_split(config.data, "val") if config.val_every or config.structure_every else []
    texts = [t for b in buildings for t in b.texts]
    val_texts = [t for r in val_records for t in r.texts]
    if rank == 0:
        tokens = cached_token_embeddings(texts, out / "text_tokens.pt")
        val_tokens = cached_token_embeddings(val_texts, out / "val_text_tokens.pt") if val_texts else {}
    if world > 1:
        dist.barrier()
        if rank != 0:
            tokens = cached_token_embeddings(texts, out / "text_tokens.pt")
            val_tokens = {}
    batches = LayoutBatches(
        buildings,
        tokens,
        n_slots=config.n_slots,
        padding=config.padding,
        seed=config.seed * 1000 + rank,
        attribute_drop=config.attribute_drop,
        attributes_drop=config.attributes_drop,
    )
    probe = ValProbe(config, val_records, val_tokens) if rank == 0 and val_records else None

    kwargs = model_kwargs(config)
    network = build_network(config.family, kwargs).to(device)
    ema = copy.deepcopy(network).eval().requires_grad_(False)
    d_kwargs = diffusion_kwargs(config)
    diffusion = GaussianDiffusion(**d_kwargs) if d_kwargs else None
    objective = Objective(config, network, diffusion)
    ema_objective = Objective(config, ema, diffusion)
    ema_model = LoadedModel(
        family=config.family,
        network=ema,
        diffusion=diffusion,
        step=0,
        meta={"n_slots": config.n_slots},
        path=out,
        sha256="",
    )
    trained = nn.parallel.DistributedDataParallel(objective, find_unused_parameters=True) if world > 1 else objective
    optimizer = torch.optim.AdamW(network.parameters(), lr=config.lr, weight_decay=0.0)

    step, elapsed = 0, 0.0
    state = load_resume_state(out, device)
    if state is not None:
        if resumable_fields(state.get("config")) != resumable_fields(config.model_dump(mode="json")):
            raise InputError(f"{out / 'last.json'}: a run with another config is in this folder; use another `out`")
        network.load_state_dict(state["network"])
        ema.load_state_dict(state["ema"])
        optimizer.load_state_dict(state["optimizer"])
        batches.restore(state["batches"][rank] if rank < len(state["batches"]) else state["batches"][0])
        torch.set_rng_state(state["torch_rng"])
        step, elapsed = int(state["step"]), float(state["elapsed_s"])

    def save_state() -> None:
        gathered: list[Mapping[str, Any] | None] = [None] * world
        if world > 1:
            dist.all_gather_object(gathered, batches.state())
        else:
            gathered = [batches.state()]
        if rank == 0:
            save_resume_state(
                out,
                {
                    "config": config.model_dump(mode="json"),
                    "network": network.state_dict(),
                    "ema": ema.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "batches": gathered,
                    "torch_rng": torch.get_rng_state(),
                    "step": step,
                    "elapsed_s": elapsed,
                },
            )

    bf16, why = choose_precision(config, network, objective, batches, device)
    log = (out / "train.jsonl").open("a") if rank == 0 else None

    def write(entry: dict) -> None:
        if log is not None:
            log.write(json.dumps(entry) + "\n")
            log.flush()

    if rank == 0:
        print(f"train: precision {'bf16 autocast' if bf16 else 'fp32'}: {why}", flush=True)
    write({"step": step, "precision": "bf16" if bf16 else "fp32", "precision_reason": why})
    if probe is not None and config.structure_every:
        write({"step": step, "val_structure": probe.structure(ema_model)})
    bar = tqdm(
        total=config.steps, initial=step, desc=f"train {config.family}", unit="step", disable=not progress or rank != 0
    )
    autocast = torch.autocast(device_type=device, dtype=torch.bfloat16, enabled=bf16)
    window: dict[str, float] = {}
    while step < config.steps:
        started = time.perf_counter()
        for group in optimizer.param_groups:
            group["lr"] = learning_rate(config, step)
        x0, cond = batches.next(config.batch)
        assert cond.attributes is not None  # LayoutBatches gives every batch its attribute indices
        with autocast:
            losses = trained(x0.to(device), cond.tokens.to(device), cond.mask.to(device), cond.attributes.to(device))
        optimizer.zero_grad(set_to_none=True)
        losses["total"].float().backward()
        nn.utils.clip_grad_norm_(network.parameters(), 1.0)
        optimizer.step()
        with torch.no_grad():
            # Warm-up of the EMA decay: a plain 0.999 would still hold 37 % of the initial
            # weights after 1000 steps.
            decay = min(config.ema, (1 + step) / (10 + step))
            for e, p in zip(ema.parameters(), network.parameters()):
                e.lerp_(p, 1 - decay)
        step += 1
        elapsed += time.perf_counter() - started
        for name, value in losses.items():
            window[name] = window.get(name, 0.0) + float(value.detach())
        bar.update(1)
        if step % config.log_every == 0 and rank == 0:
            entry = {
                "step": step,
                "lr": learning_rate(config, step - 1),
                "elapsed_s": round(elapsed, 1),
                **{k: round(v / config.log_every, 5) for k, v in window.items()},
            }
            if probe is not None and config.val_every and step % config.val_every == 0:
                with autocast:
                    entry.update(probe.losses(ema_objective, device))
            write(entry)
            bar.set_postfix(loss=f"{entry['total']:.4f}")
            window = {}
        if probe is not None and config.structure_every and step % config.structure_every == 0:
            write({"step": step, "val_structure": probe.structure(ema_model)})
        if step % config.checkpoint_every == 0 or step == config.steps:
            save_state()
    bar.close()
    final = out / "model.pt"
    if rank == 0:
        meta = {
            "n_slots": config.n_slots,
            "padding": config.padding,
            "text_encoder": ENCODER_ID,
            "steps": step,
            "wall_time_s": round(elapsed, 1),
            "world_size": world,
            "device": device,
            "precision": "bf16" if bf16 else "fp32",
            "precision_reason": why,
            "config": config.model_dump(mode="json"),
        }
        save_checkpoint(
            final,
            family=config.family,
            network=ema,
            model_kwargs=kwargs,
            diffusion_kwargs=d_kwargs,
            step=step,
            meta=meta,
        )
        assert log is not None  # opened on rank 0
        log.close()
    if world > 1:
        dist.barrier()
        dist.destroy_process_group()
    return final
