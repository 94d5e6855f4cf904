"""Training curves of a run, as the PNG a model card shows: was it still improving when it stopped?

Reads a run's train.jsonl (see `bb_usd.model.train`) and draws three panels against the step:
the training loss groups (averaged over each log interval), the fixed-batch val losses, and the
structure of the layouts the EMA model sampled for the first val prompts. Needs matplotlib
(the `eval` extra); it is imported here only.
"""

from __future__ import annotations

import json
from pathlib import Path

from bb_usd.errors import InputError

LOSS_KEYS = ("total", "box", "class", "attach", "iou")
STRUCTURE_KEYS = (
    ("floating_openings", "openings floating"),
    ("openings_inside_slab", "openings inside a slab"),
    ("wall_ends_meeting", "wall ends meeting"),
    ("roof_cover", "roof cover"),
    ("storeys_pm1", "storeys ±1"),
)


def read_log(path: Path) -> list[dict]:
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise InputError(f"{path}: training log not found") from None
    try:
        entries = [json.loads(line) for line in lines if line.strip()]
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not a train.jsonl log (line {exc.lineno}: {exc.msg})") from None
    if not any("total" in e for e in entries):
        raise InputError(f"{path}: holds no logged training step")
    # A resumed run logs again from its last checkpoint: the later line for a step wins.
    by_step: dict[tuple[int, str], dict] = {}
    for entry in entries:
        kind = "structure" if "val_structure" in entry else "loss" if "total" in entry else "other"
        by_step[(int(entry["step"]), kind)] = entry
    return [by_step[k] for k in sorted(by_step)]


def plot_training_curves(log_path: Path, out: Path, title: str = "") -> Path:
    try:
        import matplotlib
    except ImportError:
        raise InputError("training curves need matplotlib (pip install 'bb-usd[eval]')") from None
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    entries = read_log(log_path)
    losses = [e for e in entries if "total" in e]
    vals = [e for e in losses if "val_total" in e]
    structure = [e for e in entries if "val_structure" in e]
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5), dpi=100)
    for key in LOSS_KEYS:
        points = [(e["step"], e[key]) for e in losses if e.get(key)]
        if points:
            axes[0].plot(*zip(*points), label=key, linewidth=1)
    axes[0].set(title="training loss (per log interval)", xlabel="step", yscale="log")
    for key in LOSS_KEYS:
        points = [(e["step"], e[f"val_{key}"]) for e in vals if e.get(f"val_{key}")]
        if points:
            axes[1].plot(*zip(*points), label=f"val {key}", marker=".", linewidth=1)
    axes[1].set(title="val loss (fixed batch, EMA weights)", xlabel="step", yscale="log")
    for key, label in STRUCTURE_KEYS:
        points = [(e["step"], e["val_structure"][key]) for e in structure if e["val_structure"].get(key) is not None]
        if points:
            axes[2].plot(*zip(*points), label=label, marker="o", linewidth=1)
    axes[2].set(title="sampled val layouts (EMA, DDIM-25)", xlabel="step", ylim=(0, 1))
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(out)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(out)
    return out
