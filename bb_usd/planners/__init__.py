"""Style planners: `plan(prompt, rule_layout) -> styled rule_layout`, every choice with a rationale.

All planners take their allowed values from the asset library (bb_usd.asset_library), so a new
asset style extends every planner. `get_planner(name)` is the one place that maps a name to an
implementation.
"""

from __future__ import annotations

from typing import Protocol

from bb_usd.asset_library import AssetLibrary
from bb_usd.errors import InputError
from bb_usd.layout import RuleLayout


class Planner(Protocol):
    name: str

    def plan(self, prompt: str, layout: RuleLayout) -> RuleLayout: ...


PLANNERS = ("keyword", "openai")
# The offline planner: what get_planner() gives by default and what `openai` falls back to when
# its server fails. The issue names `embedding` for that role; until it exists, `keyword` stands
# in, and switching is this one line.
DEFAULT_PLANNER = "keyword"


def get_planner(name: str = DEFAULT_PLANNER, *, llm_base_url: str | None = None,
                llm_model: str | None = None) -> Planner:
    """The planner called `name`. The llm_* settings reach only the `openai` planner, which
    otherwise reads BB_LLM_BASE_URL / BB_LLM_MODEL (and BB_LLM_API_KEY, which has no flag so it
    never lands in shell history)."""
    if name == "keyword":
        from bb_usd.planners.keyword import KeywordPlanner

        return KeywordPlanner()
    if name == "openai":
        from bb_usd.planners.openai_chat import OpenAIPlanner

        return OpenAIPlanner(base_url=llm_base_url, model=llm_model)
    raise InputError(f"--planner: unknown planner {name!r} (available: {', '.join(PLANNERS)})")


def check_styles(layout: RuleLayout, library: AssetLibrary) -> None:
    """Every given style must name a library style of its category and one of its materials."""
    for comp in layout.components:
        if comp.style is None:
            continue
        style = library.styles(comp.category)
        names = [s.name for s in style]
        if comp.style.family not in names:
            raise InputError(f"component {comp.id}: style.family: {comp.style.family!r} is not a "
                             f"{comp.category} style (allowed: {', '.join(names)})")
        allowed = library.materials(comp.category)
        if comp.style.material not in allowed:
            raise InputError(f"component {comp.id}: style.material: {comp.style.material!r} is not a "
                             f"{comp.category} material (allowed: {', '.join(allowed)})")


def plan_layout(planner_name: str, layout: RuleLayout, library: AssetLibrary, **planner_settings) -> RuleLayout:
    """Styles for every component: a style given in the layout is kept (after checking it
    against the library); the planner fills in the rest."""
    planner = get_planner(planner_name, **planner_settings)
    check_styles(layout, library)
    if all(c.style is not None for c in layout.components):
        return layout
    planned = planner.plan(layout.prompt, layout)
    given = {c.id: c for c in layout.components if c.style is not None}
    components = [given.get(c.id, c) for c in planned.components]
    for i, comp in enumerate(components):
        if comp.id in given and not comp.subcomponents:
            subcomponents = list(library.style(comp.category, comp.style.family).subcomponents)
            components[i] = comp.model_copy(update={"subcomponents": subcomponents})
    return planned.model_copy(update={"components": components})
