"""The walk of a prompt through `generate` passes each stage once, in the order of the data flow
(ARCHITECTURE §1), and never goes back: layout (the prompt read, sampled, settled and chosen)
-> rules -> styles -> geometry -> stage -> pictures."""

import pytest

import bb_usd.candidates as candidates
import bb_usd.layout_sources as layout_sources
import bb_usd.pipeline as pipeline
from bb_usd.options import BuildOptions
from bb_usd.pipeline import generate

pytestmark = pytest.mark.slow  # samples the shipped model

# (module, function, stage) in the order the data flows through them.
STAGES = [
    (candidates, "best_layouts", "layout"),
    (layout_sources, "build_rule_layout", "rules"),
    (pipeline, "plan_layout", "styles"),
    (pipeline, "build_geometry", "geometry"),
    (pipeline, "write_stage", "stage"),
    (pipeline, "save_layout_png", "pictures"),
    (pipeline, "write_preview", "pictures"),
]


def recorded_walk(monkeypatch, run) -> list[tuple[str, str]]:
    """Every entry into and exit from a stage while `run()` runs, as ("enter"|"exit", stage)."""
    events: list[tuple[str, str]] = []
    for module, name, stage in STAGES:
        original = getattr(module, name)

        def recorder(*args, _original=original, _stage=stage, **kwargs):
            events.append(("enter", _stage))
            try:
                return _original(*args, **kwargs)
            finally:
                events.append(("exit", _stage))

        monkeypatch.setattr(module, name, recorder)
    run()
    return events


def test_generate_passes_each_stage_once_in_order_without_going_back(tmp_path, monkeypatch):
    options = BuildOptions(candidates=2, passes=1, steps=4, bake_all=False)
    events = recorded_walk(
        monkeypatch, lambda: generate("a two storey brick house", tmp_path / "house", options=options)
    )
    # Stages never nest: each is left before the next is entered.
    assert all(events[i][0] == "enter" and events[i + 1] == ("exit", events[i][1]) for i in range(0, len(events), 2))
    walk = [stage for kind, stage in events if kind == "enter"]
    order = [stage for _, _, stage in STAGES]
    assert walk == ["layout", "rules", "styles", "geometry", "stage", "pictures", "pictures"]
    assert all(order.index(a) <= order.index(b) for a, b in zip(walk, walk[1:]))  # never back upstream
