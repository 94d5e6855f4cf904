"""Checkpoints: building a model from its config, saving it, and loading it back safely.

A checkpoint is a torch file holding {format, family, model (constructor kwargs), diffusion
(schedule kwargs), state_dict, step, meta}. Floating-point weights are stored in float16, which
halves the file (the shipped model must stay under 25 MB) at a relative rounding error of about
5e-4; `load_state_dict` copies them back into the float32 network. Loading checks each of those and turns any failure
(a corrupted file, another format, a state that does not fit the config) into one InputError
line that names the file.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Literal

import torch
from torch import nn

from bb_usd.errors import BBError, InputError
from bb_usd.files import replacing
from bb_usd.model.diffusion import GaussianDiffusion

FORMAT = "bb-usd-layout-model/1"
SHIPPED = "layout_model.pt"
Family = Literal["transformer", "diffuscene", "atiss"]
FAMILIES = ("transformer", "diffuscene", "atiss")


def shipped_checkpoint() -> Path:
    """The checkpoint that ships in the package (model/layout_model.pt)."""
    path = Path(str(resources.files("bb_usd.model"))) / SHIPPED
    if not path.is_file():
        raise BBError(
            f"no shipped layout model at {path}; train one with `bb-usd train --config "
            f"model/configs/transformer.toml` or pass --checkpoint"
        )
    return path


def build_network(family: str, kwargs: dict) -> nn.Module:
    if family == "transformer":
        from bb_usd.model.transformer import LayoutDenoiser

        return LayoutDenoiser(**kwargs)
    if family == "diffuscene":
        from bb_usd.model.unet1d import DiffuSceneDenoiser

        return DiffuSceneDenoiser(**kwargs)
    if family == "atiss":
        from bb_usd.model.atiss import ATISSModel

        return ATISSModel(**kwargs)
    raise InputError(f"family: unknown model family {family!r} (expected one of {', '.join(FAMILIES)})")


@dataclass
class LoadedModel:
    family: str
    network: nn.Module
    diffusion: GaussianDiffusion | None  # None for the autoregressive ATISS baseline
    step: int
    meta: dict
    path: Path
    sha256: str

    @property
    def n_slots(self) -> int:
        return int(self.meta["n_slots"])


def _storage(tensor: torch.Tensor) -> torch.Tensor:
    tensor = tensor.detach().cpu()
    return tensor.half() if tensor.is_floating_point() else tensor


def save_checkpoint(
    path: Path,
    *,
    family: str,
    network: nn.Module,
    model_kwargs: dict,
    diffusion_kwargs: dict | None,
    step: int,
    meta: dict,
) -> Path:
    """Write atomically: a half-written checkpoint never replaces a good one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": FORMAT,
        "family": family,
        "model": model_kwargs,
        "diffusion": diffusion_kwargs,
        "state_dict": {k: _storage(v) for k, v in network.state_dict().items()},
        "step": int(step),
        "meta": meta,
    }
    with replacing(path) as tmp:
        torch.save(payload, tmp)
    return path


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_checkpoint(path: Path, device: str = "cpu") -> LoadedModel:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: checkpoint not found")
    try:
        payload = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # torch raises many types for a damaged file
        raise InputError(f"{path}: not a readable checkpoint ({type(exc).__name__})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise InputError(f"{path}: not a bb-usd layout model checkpoint (expected format {FORMAT})")
    for key in ("family", "model", "state_dict", "step", "meta"):
        if key not in payload:
            raise InputError(f"{path}: checkpoint lacks {key!r}")
    if payload["family"] not in FAMILIES:
        raise InputError(f"{path}: unknown model family {payload['family']!r}")
    try:
        network = build_network(payload["family"], dict(payload["model"]))
    except TypeError as exc:
        raise InputError(f"{path}: model config does not fit this code: {exc}") from None
    try:
        result = network.load_state_dict(payload["state_dict"], strict=False)
    except RuntimeError as exc:  # shapes that do not fit
        raise InputError(
            f"{path}: weights do not match the model config ({str(exc).splitlines()[-1].strip()})"
        ) from None
    if result.missing_keys or result.unexpected_keys:
        detail = (result.missing_keys or result.unexpected_keys)[0]
        raise InputError(f"{path}: weights do not match the model config (e.g. {detail!r})")
    network.to(device).eval()
    diffusion = GaussianDiffusion(**payload["diffusion"]) if payload.get("diffusion") else None
    return LoadedModel(
        family=payload["family"],
        network=network,
        diffusion=diffusion,
        step=int(payload["step"]),
        meta=dict(payload["meta"]),
        path=path,
        sha256=file_sha256(path),
    )
