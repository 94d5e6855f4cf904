"""The `openai` planner against a real OpenAI-compatible server, not a mock: llama.cpp's server
(xllamacpp) serving Gemma 3 270M, started once per session by the `real_llm` fixture
(tests/llm_server.py), or the server BB_LLM_TEST_BASE_URL names.

A base 270M model chooses poorly: these tests check the protocol (the request is accepted, the
structured output validates against the library, the choices land in styles.usda), not the taste.
"""

import json
import logging
import urllib.request

import pytest
from pxr import Sdf

import bb_usd  # noqa: F401
from bb_usd.assets.library import load_library
from bb_usd.layout import RuleLayout
from bb_usd.planners import check_styles
from bb_usd.planners.openai_chat import OpenAIPlanner
from bb_usd.usd import schemas as S
from bb_usd.usd.classes import choices_path
from bb_usd.usd.stage import MATERIAL_SET, STYLE_SET, write_styles_layer

from planner_helpers import small_house, unset_llm_environment

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

# Generous: one answer takes ~10-60 s on two shared cores, and a retry may follow.
TIMEOUT_S = 600.0


@pytest.fixture(scope="module")
def house() -> RuleLayout:
    return small_house()


@pytest.fixture(autouse=True)
def no_proxy_no_env(monkeypatch):
    """The server is local: no proxy in between, and no LLM settings from the environment."""
    unset_llm_environment(monkeypatch)


def chat(base_url: str, body: dict) -> dict:
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    request = urllib.request.Request(
        f"{base_url}/chat/completions",
        data=json.dumps(body).encode(),
        headers={"Content-Type": "application/json"},
        method="POST",
    )
    with opener.open(request, timeout=TIMEOUT_S) as response:
        return json.loads(response.read())


def test_the_server_honours_a_json_schema(real_llm):
    """The server constrains its output to response_format's schema (unconstrained, this base
    model answers such a question by echoing it, not with JSON)."""
    base_url, model = real_llm
    colours = ["red", "green", "blue"]
    schema = {
        "type": "object",
        "properties": {"colour": {"type": "string", "enum": colours}},
        "required": ["colour"],
        "additionalProperties": False,
    }
    reply = chat(
        base_url,
        {
            "model": model,
            "temperature": 0,
            "max_tokens": 64,
            "messages": [
                {"role": "system", "content": "Answer with JSON only."},
                {"role": "user", "content": "Which colour is a fire engine?"},
            ],
            "response_format": {
                "type": "json_schema",
                "json_schema": {"name": "colour", "strict": True, "schema": schema},
            },
        },
    )
    content = reply["choices"][0]["message"]["content"]
    assert json.loads(content)["colour"] in colours, content


def test_the_planner_styles_a_house_through_the_real_server(real_llm, house, caplog, tmp_path):
    base_url, model = real_llm
    planner = OpenAIPlanner(base_url=base_url, model=model, timeout_s=TIMEOUT_S, retries=2)
    answers = []
    post = planner._post

    def recording_post(body, timeout_s):
        answers.append(post(body, timeout_s))
        return answers[-1]

    planner._post = recording_post
    with caplog.at_level(logging.WARNING):
        styled = planner.plan(house.prompt, house)

    print(f"{len(answers)} attempt(s); the last answer: {answers[-1] if answers else None}")
    # The answer validated: no fallback to the offline planner.
    messages = [r.getMessage() for r in caplog.records]
    assert not any("falling back" in m for m in messages), (messages, answers)
    library = load_library()
    RuleLayout.model_validate(styled.model_dump())
    check_styles(styled)
    assert [c.id for c in styled.components] == [c.id for c in house.components]
    for comp in styled.components:
        assert comp.style.source == "openai", comp
        assert comp.style.rationale.strip(), comp
        assert comp.subcomponents == list(library.style(comp.category, comp.style.family).subcomponents)
    # One palette per building: every component of a category has the same choice.
    by_category = {}
    for comp in styled.components:
        by_category.setdefault(comp.category, set()).add((comp.style.family, comp.style.material))
    assert all(len(choices) == 1 for choices in by_category.values()), by_category

    # ... and the choices land in the stage's styles layer.
    styles = Sdf.Layer.FindOrOpen(str(write_styles_layer(tmp_path / "styles.usda", styled)))
    for comp in styled.components:
        spec = styles.GetPrimAtPath(choices_path(comp.id))
        assert spec.variantSelections[STYLE_SET] == comp.style.family
        assert spec.variantSelections[MATERIAL_SET] == comp.style.material
        assert spec.attributes[S.ATTR_STYLE_SOURCE].default == "openai"
        assert spec.attributes[S.ATTR_STYLE_RATIONALE].default == comp.style.rationale


def test_an_edit_instruction_through_the_real_server(real_llm, caplog):
    """The instruction protocol end to end: the server accepts the flat-operation schema and
    answers under it. A base 270M model often loops until the array bound and picks values that
    do not fit; then the answer is refused and the embedding reading is used, after one warning
    line. Either way, what comes back is a valid reading of this building."""
    from bb_usd.layout import Box, Generator
    from bb_usd.planners.embedding import EmbeddingPlanner
    from bb_usd.rules import build_rule_layout

    # Three components: the answer's bound (two operations each) keeps a looping answer short.
    layout = build_rule_layout(
        [
            Box(category="wall", center=(0, 0, 1.5), size=(8, 0.3, 3)),
            Box(category="roof", center=(0, 2, 3.5), size=(8, 4, 1)),
            Box(category="chimney", center=(2, 2, 4.5), size=(0.7, 0.7, 1.2)),
        ],
        prompt="a small house",
        seed=0,
        generator=Generator(source="user"),
    )
    base_url, model = real_llm
    planner = OpenAIPlanner(base_url=base_url, model=model, timeout_s=TIMEOUT_S, retries=0)
    answers = []
    post = planner._post
    planner._post = lambda body, timeout_s: answers.append(post(body, timeout_s)) or answers[-1]
    with caplog.at_level(logging.WARNING):
        reading = planner.instruct("remove the chimney", layout)

    assert len(answers) == 1 and answers[0].lstrip().startswith("{"), answers  # the server answered
    warnings = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    ids = {c.id for c in layout.components}
    if warnings:
        (warning,) = warnings
        assert warning.startswith("bb-usd: warning: LLM planner failed (answer") and "\n" not in warning
        assert reading == EmbeddingPlanner().instruct("remove the chimney", layout)
    else:
        assert reading.ops or reading.regenerate
        assert all((getattr(op, "target", None) or op.on) in ids for op in reading.ops)
    print(f"answer: {answers[0][:300]!r}; warnings: {warnings}")
