"""`bb-usd sample`: prompts in, one JSON line per sampled layout out, in metres.

Line format (what `bb-usd build` reads): {"boxes": [{"category", "center", "size"}...],
"scale_m", "prompt", "seed"}. A sample that decodes to no box is written with an empty box list
(build refuses it with a clear error) so that line k always belongs to sample k.

With `candidates` K, each line is instead the verifier's best of K samples, settled by the
attachment step (`bb_usd.candidates`), as `generate` builds it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from bb_usd.errors import InputError
from bb_usd.model.checkpoint import load_checkpoint, shipped_checkpoint
from bb_usd.model.defaults import Sampler
from bb_usd.model.sample import SamplerSettings, sample_layouts
from bb_usd.rules import metric_scale, recover_metres


def read_prompts(path: Path) -> list[str]:
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not UTF-8 text") from None
    prompts = [line.strip() for line in lines if line.strip()]
    if not prompts:
        raise InputError(f"{path}: holds no prompt (one per line)")
    return prompts


def write_samples(
    out: Path,
    *,
    prompts: list[str] | None,
    prompts_file: Path | None,
    n: int,
    seed: int,
    checkpoint: Path | None,
    sampler: Sampler,
    steps: int,
    guidance: float,
    storeys: int | None = None,
    height_m: float | None = None,
    energy_guidance: bool = True,
    candidates: int | None = None,
) -> int:
    if (prompts is None) == (prompts_file is None):
        raise InputError("give either a PROMPT or --prompts FILE")
    if prompts is None:
        assert prompts_file is not None  # exactly one of the two is given (checked above)
        prompts = read_prompts(prompts_file)
    settings = SamplerSettings(sampler=sampler, steps=steps, guidance=guidance, energy_guidance=energy_guidance)
    settings.check()
    if candidates is not None and candidates < 1:
        raise InputError(f"--candidates: must be at least 1, got {candidates}")
    model = load_checkpoint(checkpoint or shipped_checkpoint())
    if candidates is None:
        rows = [
            [_row(unit, height_m, storeys) for unit in group]
            for group in sample_layouts(model, prompts, n_per_prompt=n, seed=seed, settings=settings)
        ]
    else:
        from bb_usd.candidates import best_layouts

        chosen = best_layouts(
            model,
            [p for p in prompts for _ in range(n)],
            candidates=candidates,
            seed=seed,
            settings=settings,
            height_m=height_m,
            storeys=storeys,
        )
        rows = [[(_boxes(c.settled.boxes), None) for c in chosen[i * n : (i + 1) * n]] for i in range(len(prompts))]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    count = 0
    with tmp.open("w", encoding="utf-8") as f:
        for prompt, group in zip(prompts, rows):
            for boxes, scale in group:
                f.write(json.dumps({"boxes": boxes, "scale_m": scale, "prompt": prompt, "seed": seed}) + "\n")
                count += 1
    os.replace(tmp, out)
    return count


def _boxes(boxes) -> list[dict]:
    return [
        {"category": b.category, "center": [round(v, 4) for v in b.center], "size": [round(v, 4) for v in b.size]}
        for b in boxes
    ]


def _row(unit, height_m: float | None, storeys: int | None) -> tuple[list[dict], float | None]:
    """A raw sample's boxes in metres and its metric scale; ([], None) for an empty sample."""
    if not unit.boxes:
        return [], None
    return _boxes(recover_metres(unit, height_m, storeys)), metric_scale(unit, height_m, storeys)
