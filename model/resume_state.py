"""A training run's resume state on disk: everything needed to resume (weights, EMA, optimizer,
data and torch RNG states, elapsed wall time) written as parts of at most STATE_PART_BYTES
(last-STEP.part0, .part1, ...) and a small last.json that names them and their sha256, written
last. So every file stays under the repository's 25 MB limit for tracked files, a run can be
committed between sittings, and a crash while writing leaves the previous state whole."""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path

import torch

from bb_usd.errors import InputError
from bb_usd.files import write_atomically

STATE_FORMAT = "bb-usd-train-state/2"
STATE_PART_BYTES = 20 * 1024 * 1024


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
    write_atomically(out / "last.json", json.dumps(manifest, indent=1) + "\n")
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
