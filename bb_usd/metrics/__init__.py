"""Evaluation metrics (ARCHITECTURE §8): layout-space and image FD / KID, structure, text faithfulness.

    distances      frechet_distance, kernel_inception_distance          (numpy only)
    structure      set_structure, layout_structure, histogram_distances (numpy + rules)
    faithfulness   faithfulness, check_layout
    layout_encoder train_layout_encoder, load_layout_encoder, layout_features (torch)
    image          efficientnet_features (EfficientNet-Lite0 on the top-view renders),
                   inception_features (user-supplied TorchScript Inception)  (torch)
    report         evaluate, markdown_table

Names are imported lazily, so `import bb_usd.metrics` (or a numpy-only submodule) does not
import torch, and no network is loaded until features are asked for.
"""

from importlib import import_module

_EXPORTS = {
    "frechet_distance": "distances",
    "kernel_inception_distance": "distances",
    "check_layout": "faithfulness",
    "faithfulness": "faithfulness",
    "efficientnet_features": "image",
    "inception_features": "image",
    "load_efficientnet": "image",
    "LayoutEncoder": "layout_encoder",
    "check_disjoint": "layout_encoder",
    "layout_features": "layout_encoder",
    "load_layout_encoder": "layout_encoder",
    "train_layout_encoder": "layout_encoder",
    "evaluate": "report",
    "markdown_table": "report",
    "histogram_distances": "structure",
    "layout_structure": "structure",
    "set_structure": "structure",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(import_module(f"bb_usd.metrics.{_EXPORTS[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'bb_usd.metrics' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
