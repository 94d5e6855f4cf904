"""Training: one loop for the Transformer, the DiffuScene-style and the ATISS-style models.

`bb-usd train --config CONFIG.toml` runs `train(load_config(path))`. The run folder holds
train.jsonl, the resume state (everything needed to resume: weights, EMA, optimizer, data and
torch RNG states, elapsed wall time) and, at the end, model.pt (the EMA weights as a shippable
checkpoint). Re-running the same command resumes from the resume state. That state is written
as parts of at most STATE_PART_BYTES (last-STEP.part0, .part1, ...) and a small last.json that
names them and their sha256, written last: so every file stays under the repository's 25 MB
limit for tracked files, a run can be committed between sittings, and a crash while writing
leaves the previous state whole.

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
import hashlib
import io
import json
import math
import os
import time
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator
from torch import distributed as dist
from torch import nn
from tqdm import tqdm

from bb_usd.errors import InputError
from bb_usd.layout import DEFAULT_SLOTS, MAX_SLOTS
from bb_usd.model.attributes import attribute_indices
from bb_usd.model.checkpoint import LoadedModel, build_network, save_checkpoint
from bb_usd.model.data import LayoutBatches, prepare
from bb_usd.model.diffusion import Condition, GaussianDiffusion
from bb_usd.model.sample import SamplerSettings, decode, run_sampler
from bb_usd.model.slots import ORIENTED_DIM
from bb_usd.model.text import ENCODER_ID, TEXT_DIM, cached_token_embeddings, pad_tokens
from bb_usd.prompt import parse_prompt

if TYPE_CHECKING:
    from bb_usd.model.atiss import ATISSModel

STATE_FORMAT = "bb-usd-train-state/2"
STATE_PART_BYTES = 20 * 1024 * 1024
VAL_BATCH = 64
STRUCTURE_PROMPTS = 24
# Raw, as the model samples: the energies (on by default since this probe was written) would hide
# what training does to floating openings. The text-only run's probes up to step 5,500 were
# sampled with them, so its log reads about 0 % floating where the shipped run's reads 34 %.
STRUCTURE_SAMPLER = SamplerSettings(sampler="ddim", steps=25, guidance=1.0, energy_guidance=False)
BF16_MIN_SPEEDUP = 1.2  # bf16 must beat fp32 by this much to be worth its rounding


class TrainConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")

    data: Path
    out: Path
    family: Literal["transformer", "diffuscene", "atiss"] = "transformer"
    network: dict = Field(default_factory=dict)  # constructor kwargs of the family
    prediction: Literal["eps", "v"] = "eps"
    oriented: bool = False  # bb_usd.model.slots; transformer only
    padding: Literal["real", "zero"] = "real"
    n_slots: int = Field(DEFAULT_SLOTS, ge=8, le=MAX_SLOTS)
    steps: int = Field(6000, ge=1)
    batch: int = Field(64, ge=1)
    lr: float = Field(3e-4, gt=0)
    warmup: int = Field(200, ge=0)
    ema: float = Field(0.999, ge=0, lt=1)
    precision: Literal["auto", "fp32", "bf16"] = "auto"
    cond_drop: float = Field(0.1, ge=0, le=1)
    attribute_drop: float = Field(0.15, ge=0, le=1)  # each attribute on its own
    attributes_drop: float = Field(0.1, ge=0, le=1)  # all attributes together (text kept)
    box_weight: float = 1.0
    class_weight: float = 1.0
    iou_weight: float = 0.1
    attach_weight: float = Field(0.0, ge=0)
    opening_size_weight: float = Field(0.0, ge=0)
    seed: int = 0
    log_every: int = Field(25, ge=1)
    val_every: int = Field(250, ge=0)  # 0: no val loss
    structure_every: int = Field(2000, ge=0)  # 0: no sampled val structure
    checkpoint_every: int = Field(250, ge=1)
    threads: int | None = None

    @field_validator("oriented")
    @classmethod
    def _oriented_transformer(cls, value: bool, info) -> bool:
        if value and info.data.get("family") != "transformer":
            raise ValueError("only the transformer family samples oriented slots")
        return value


def load_config(path: Path, **overrides) -> TrainConfig:
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: config not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: malformed TOML: {exc}") from None
    for key in ("data", "out"):  # relative paths are relative to the config
        if key in raw and not Path(raw[key]).is_absolute():
            raw[key] = str((path.parent / raw[key]).resolve())
    raw.update({k: str(v) if isinstance(v, Path) else v for k, v in overrides.items() if v is not None})
    try:
        return TrainConfig.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        field = ".".join(str(p) for p in first["loc"])
        raise InputError(f"{path}: {field}: {first['msg']}") from None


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


def learning_rate(config: TrainConfig, step: int) -> float:
    """Linear warm-up, then cosine decay to a tenth."""
    if step < config.warmup:
        return config.lr * (step + 1) / config.warmup
    progress = (step - config.warmup) / max(1, config.steps - config.warmup)
    return config.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(progress, 1.0))))


def _distributed() -> tuple[int, int]:
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    return (dist.get_rank(), world) if world > 1 else (0, 1)


def model_kwargs(config: TrainConfig) -> dict:
    kwargs = dict(config.network)
    kwargs.setdefault("text_dim", TEXT_DIM)
    if config.oriented:
        kwargs["oriented"] = True
    if config.family == "diffuscene":
        kwargs.setdefault("n_slots", config.n_slots)
    return kwargs


def diffusion_kwargs(config: TrainConfig) -> dict | None:
    if config.family == "atiss":
        return None
    return {"steps": 1000, "prediction": config.prediction, **({"oriented": True} if config.oriented else {})}


def _resumable(config: dict | None) -> dict | None:
    """What must match to resume: everything but the step budget (a run may be extended or cut
    short), the thread count (a machine detail) and the run folder itself (it may be moved). A
    run saved before a field existed reads as that field's default."""
    if config is None:
        return None
    defaults = {
        name: field.get_default(call_default_factory=True)
        for name, field in TrainConfig.model_fields.items()
        if not field.is_required()
    }
    return {k: v for k, v in {**defaults, **config}.items() if k not in ("steps", "threads", "out")}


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


def save_resume_state(out: Path, state: dict) -> None:
    """Writes `state` into `out` as last-STEP.part0, .part1, ... of at most STATE_PART_BYTES, then
    last.json (format, step, parts, sha256) by an atomic replace: the commit point. Parts of
    earlier states are removed only after it."""
    buffer = io.BytesIO()
    torch.save(state, buffer)
    data = buffer.getvalue()
    parts = []
    for index, start in enumerate(range(0, len(data), STATE_PART_BYTES)):
        name = f"last-{state['step']:06d}.part{index}"
        (out / name).write_bytes(data[start : start + STATE_PART_BYTES])
        parts.append(name)
    manifest = {
        "format": STATE_FORMAT,
        "step": state["step"],
        "parts": parts,
        "sha256": hashlib.sha256(data).hexdigest(),
    }
    tmp = out / ".last.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=1) + "\n")
    os.replace(tmp, out / "last.json")
    for stale in out.glob("last-*.part*"):
        if stale.name not in parts:
            stale.unlink()


def load_resume_state(out: Path, device: str) -> dict | None:
    """The state `save_resume_state` wrote into `out`, or None for a new run. A part that is
    missing or does not match the manifest's sha256 is an InputError naming the file."""
    manifest_path = out / "last.json"
    if not manifest_path.is_file():
        return None
    try:
        manifest = json.loads(manifest_path.read_text())
        parts = [out / name for name in manifest["parts"]]
        expected = manifest["sha256"]
    except (ValueError, KeyError, TypeError):
        raise InputError(f"{manifest_path}: not a bb-usd resume state") from None
    if manifest.get("format") != STATE_FORMAT:
        raise InputError(
            f"{manifest_path}: resume state format {manifest.get('format')!r}, "
            f"this version reads {STATE_FORMAT!r}; use another `out`"
        )
    missing = [p for p in parts if not p.is_file()]
    if missing:
        raise InputError(f"{missing[0]}: part of the resume state is missing")
    data = b"".join(p.read_bytes() for p in parts)
    if hashlib.sha256(data).hexdigest() != expected:
        raise InputError(f"{manifest_path}: its parts do not match its sha256 (truncated, or a Git LFS pointer?)")
    return torch.load(io.BytesIO(data), map_location=device, weights_only=False)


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
        if _resumable(state.get("config")) != _resumable(config.model_dump(mode="json")):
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
