"""`bb-usd sample`: prompts in, one JSON line per sampled layout out, in metres.

Line format (what `bb-usd build` reads): {"boxes": [{"category", "center", "size"}...],
"scale_m", "prompt", "seed"}. A sample that decodes to no box is written with an empty box list
(build refuses it with a clear error) so that line k always belongs to sample k.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from bb_usd.errors import InputError
from bb_usd.model.checkpoint import load_checkpoint, shipped_checkpoint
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


def write_samples(out: Path, *, prompts: list[str] | None, prompts_file: Path | None, n: int, seed: int,
                  checkpoint: Path | None, sampler: str, steps: int, guidance: float,
                  storeys: int | None = None, height_m: float | None = None) -> int:
    if (prompts is None) == (prompts_file is None):
        raise InputError("give either a PROMPT or --prompts FILE")
    prompts = prompts if prompts is not None else read_prompts(prompts_file)
    settings = SamplerSettings(sampler=sampler, steps=steps, guidance=guidance)
    settings.check()
    model = load_checkpoint(checkpoint or shipped_checkpoint())
    layouts = sample_layouts(model, prompts, n_per_prompt=n, seed=seed, settings=settings)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    count = 0
    with tmp.open("w", encoding="utf-8") as f:
        for prompt, group in zip(prompts, layouts):
            for unit in group:
                boxes, scale = [], None
                if unit.boxes:
                    scale = metric_scale(unit, height_m, storeys)
                    boxes = [{"category": b.category, "center": [round(v, 4) for v in b.center],
                              "size": [round(v, 4) for v in b.size]} for b in recover_metres(unit, height_m, storeys)]
                f.write(json.dumps({"boxes": boxes, "scale_m": scale, "prompt": prompt, "seed": seed}) + "\n")
                count += 1
    os.replace(tmp, out)
    return count
