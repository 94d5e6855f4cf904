"""Style planners: `plan(prompt, rule_layout) -> styled rule_layout`, every choice with a rationale.

All planners take their allowed values from the category templates (bb_usd.assets.templates, built from
the asset library), so a new asset style extends every planner. `get_planner(name)` is the one
place that maps a name to an implementation.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from bb_usd.assets.templates import templates
from bb_usd.errors import InputError
from bb_usd.layout import RuleLayout

if TYPE_CHECKING:
    from bb_usd.planners.instructions import Instruction


class Planner(Protocol):
    name: str

    def plan(self, prompt: str, layout: RuleLayout) -> RuleLayout: ...

    def instruct(self, instruction: str, layout: RuleLayout) -> "Instruction":
        """An edit instruction in words -> edit operations, plus what could not be mapped."""


PLANNERS = ("embedding", "openai")
# The offline planner: what get_planner() gives by default and what `openai` falls back to when
# its server fails.
DEFAULT_PLANNER = "embedding"


def get_planner(
    name: str = DEFAULT_PLANNER, *, llm_base_url: str | None = None, llm_model: str | None = None
) -> Planner:
    """The planner called `name`. The llm_* settings reach only the `openai` planner, which
    otherwise reads BB_LLM_BASE_URL / BB_LLM_MODEL (and BB_LLM_API_KEY, which has no flag so it
    never lands in shell history)."""
    if name == "embedding":
        from bb_usd.planners.embedding import EmbeddingPlanner

        return EmbeddingPlanner()
    if name == "openai":
        from bb_usd.planners.openai_chat import OpenAIPlanner

        return OpenAIPlanner(base_url=llm_base_url, model=llm_model)
    raise InputError(f"--planner: unknown planner {name!r} (available: {', '.join(PLANNERS)})")


def check_styles(layout: RuleLayout) -> None:
    """Every given style must name a style of its category's template and one of its materials."""
    for comp in layout.components:
        if comp.style is None:
            continue
        template = templates()[comp.category]
        template.check("style", comp.style.family, f"component {comp.id}: style.family")
        template.check("material", comp.style.material, f"component {comp.id}: style.material")


def plan_layout(planner_name: str, layout: RuleLayout, **planner_settings) -> RuleLayout:
    """Styles for every component: a style given in the layout is kept (after checking it
    against the templates); the planner fills in the rest."""
    check_styles(layout)
    if all(c.style is not None for c in layout.components):
        return layout
    planned = get_planner(planner_name, **planner_settings).plan(layout.prompt, layout)
    given = {c.id: c for c in layout.components if c.style is not None}
    components = [given.get(c.id, c) for c in planned.components]
    for i, comp in enumerate(components):
        if comp.id in given and not comp.subcomponents:
            assert comp.style is not None  # comp is the given component, kept for its style
            subcomponents = list(templates()[comp.category].subcomponents[comp.style.family])
            components[i] = comp.model_copy(update={"subcomponents": subcomponents})
    return planned.model_copy(update={"components": components})
