"""Style planners: `plan(prompt, rule_layout) -> styled rule_layout`, every choice with a rationale.

All planners take their allowed values from the asset library (bb_usd.asset_library), so a new
asset style extends every planner. `get_planner(name)` is the one place that maps a name to an
implementation.
"""

from __future__ import annotations

from typing import Protocol

from bb_usd.errors import InputError
from bb_usd.layout import RuleLayout


class Planner(Protocol):
    name: str

    def plan(self, prompt: str, layout: RuleLayout) -> RuleLayout: ...


def get_planner(name: str) -> Planner:
    if name == "keyword":
        from bb_usd.planners.keyword import KeywordPlanner

        return KeywordPlanner()
    raise InputError(f"--planner: unknown planner {name!r} (available: keyword)")
