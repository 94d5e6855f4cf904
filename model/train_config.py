"""A training run's configuration: the TOML file `bb-usd train --config` reads, validated into
`TrainConfig` (one line naming the file and the field on a bad value), and what it implies:
the network's and the diffusion's constructor arguments, the learning-rate schedule, and the
fields a resumed run must match."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from bb_usd.errors import InputError
from bb_usd.layout import DEFAULT_SLOTS, MAX_SLOTS
from bb_usd.model.text import TEXT_DIM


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


def learning_rate(config: TrainConfig, step: int) -> float:
    """Linear warm-up, then cosine decay to a tenth."""
    if step < config.warmup:
        return config.lr * (step + 1) / config.warmup
    progress = (step - config.warmup) / max(1, config.steps - config.warmup)
    return config.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * min(progress, 1.0))))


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


def resumable_fields(config: dict | None) -> dict | None:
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
