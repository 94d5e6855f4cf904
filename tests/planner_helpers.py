"""Helpers shared by the planner tests (tests/ is on pytest's pythonpath)."""

import json
from pathlib import Path

from bb_usd.layout import Box, Generator, RuleLayout
from bb_usd.rules import build_rule_layout

SMALL_HOUSE = Path(__file__).parent / "data" / "small_house_boxes.json"
# A local server needs no proxy in between, and no LLM settings may leak in from the environment.
LOCAL_ONLY_UNSET = ("http_proxy", "HTTP_PROXY", "https_proxy", "HTTPS_PROXY", "all_proxy", "ALL_PROXY",
                    "BB_LLM_BASE_URL", "BB_LLM_MODEL", "BB_LLM_API_KEY")


def small_house() -> RuleLayout:
    data = json.loads(SMALL_HOUSE.read_text())
    return build_rule_layout([Box(**b) for b in data["boxes"]], prompt=data["prompt"], seed=data["seed"],
                             generator=Generator(source="user"))


def unset_llm_environment(monkeypatch) -> None:
    for name in LOCAL_ONLY_UNSET:
        monkeypatch.delenv(name, raising=False)
