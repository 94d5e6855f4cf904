"""Writes the model card (model/MODEL_CARD.md) from a checkpoint's own metadata.

Everything the card states about training (data, config, steps, wall time, machine, command)
comes from the checkpoint, so the card cannot drift from the weights it describes. Metrics come
from an eval.md/eval.json pair (beside the checkpoint, or the folder given as `report`), and
only when that report scored this very file (its sha256 is in the report's protocol); otherwise
the card says there is no report for it yet. Given the run's train.jsonl, the card also shows
its training curves (`training_curves.png`, written beside the card).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from bb_usd.model.checkpoint import LoadedModel
from bb_usd.model.evaluate import portable

ATTRIBUTE_TOKENS = (
    "; plus one token per prompt attribute the parser reads (storeys, roof, function, footprint, "
    "balconies, chimneys, porch, stair), dropped for guidance"
)


def _count_parameters(model: LoadedModel) -> int:
    return sum(p.numel() for p in model.network.parameters())


def model_card(
    model: LoadedModel,
    *,
    command: str,
    machine: str,
    eval_markdown: str | None,
    notes: str = "",
    report_name: str = "eval.md",
    curves: str | None = None,
) -> str:
    meta = model.meta
    config = meta.get("config", {})
    lines = [
        "# bb-usd layout model",
        "",
        f"- **File:** `{model.path.name}` ({model.path.stat().st_size / 1e6:.1f} MB, sha256 `{model.sha256[:16]}…`)",
        f"- **Family:** {model.family}: {_count_parameters(model) / 1e6:.2f} M parameters, "
        f"network {json.dumps(config.get('network', {}))}",
        f"- **Diffusion:** DDPM T = 1000, linear betas 1e-4..0.02, {config.get('prediction', 'eps')}-prediction; "
        f"classifier-free guidance with condition dropout {config.get('cond_drop')}",
        f"- **Slots:** {meta.get('n_slots')}, padding `{meta.get('padding')}` "
        "(PadReal: padding slots copy real boxes' l and s, class empty), "
        + (
            "oriented (plan size as along and across plus an orientation channel, `model/slots.py`)"
            if config.get("oriented")
            else "axis-aligned"
        ),
        f"- **Text encoder:** {meta.get('text_encoder')}, token embeddings through cross-attention"
        + (ATTRIBUTE_TOKENS if config.get("network", {}).get("attributes") else ""),
        f"- **Data:** the procedural Blocks dataset, train split only (`{portable(config.get('data', ''))}`), "
        "8-fold D4 augmentation",
        f"- **Training:** {meta.get('steps')} steps at batch {config.get('batch')}, lr {config.get('lr')} "
        f"(warm-up {config.get('warmup')}, cosine to 1/10), EMA {config.get('ema')}, "
        f"precision {meta.get('precision', 'bf16 autocast' if config.get('bf16') else 'fp32')}"
        f"{' (' + meta['precision_reason'] + ')' if meta.get('precision_reason') else ''}, "
        f"IoU-loss weight {config.get('iou_weight')}, attachment-term weight {config.get('attach_weight', 0)}, "
        f"seed {config.get('seed')}",
        f"- **Wall time:** {meta.get('wall_time_s', 0) / 60:.1f} min on {machine} "
        f"({meta.get('world_size', 1)} process, device {meta.get('device')})",
        f"- **Command:** `{command}`",
        "",
    ]
    if eval_markdown is None:
        lines += ["## Metrics", "", "No eval report beside this checkpoint has scored it yet.", ""]
    else:
        lines += [
            "## Metrics",
            "",
            f"The `bb-usd eval` report that scored this checkpoint (`{report_name}`; raw "
            "values, KID standard deviations and the full protocol in the `eval.json` beside it).",
            "",
            eval_markdown.replace("## Evaluation", "### Evaluation").strip(),
            "",
        ]
    if curves:
        lines += [
            "## Training curves",
            "",
            f"![training and val losses, and the structure of sampled val layouts]({curves})",
            "",
        ]
    if notes:
        lines += ["## Notes", "", notes.strip(), ""]
    return "\n".join(lines)


def _matching_report(model: LoadedModel, folder: Path) -> str | None:
    if not (folder / "eval.json").is_file() or not (folder / "eval.md").is_file():
        return None
    scored = json.loads((folder / "eval.json").read_text())["protocol"]["checkpoints"]
    if model.sha256 not in {entry["sha256"] for entry in scored.values()}:
        return None
    return (folder / "eval.md").read_text(encoding="utf-8")


def write_card(
    model: LoadedModel, path: Path, *, report: Path | None = None, curves: Path | None = None, **kwargs
) -> Path:
    """Write the card atomically: a failed write never leaves half a card."""
    folder = Path(report) if report is not None else model.path.parent
    picture = None
    if curves is not None:
        from bb_usd.model.curves import plot_training_curves

        picture = plot_training_curves(
            curves, path.parent / "training_curves.png", title=f"{model.family}, {model.step} steps"
        ).name
    report_name = os.path.relpath(folder / "eval.md", path.parent)
    text = model_card(
        model, eval_markdown=_matching_report(model, folder), report_name=report_name, curves=picture, **kwargs
    )
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path
