"""The `openai` planner against a small local HTTP server that plays an OpenAI-compatible one:
good answers land as styles; every failure path (bad JSON, values outside the enums, slow,
refused, HTTP errors) falls back to the offline planner after one warning, within bounded
retries; the API key appears nowhere but in the Authorization header."""

import dataclasses
import json
import socket
import subprocess
import sys
import textwrap

import pytest

import bb_usd  # noqa: F401
from bb_usd.assets.library import load_library
from bb_usd.assets.templates import templates
from bb_usd.errors import InputError
from bb_usd.layout import RuleLayout
from bb_usd.planners import check_styles, get_planner
from bb_usd.planners.embedding import EmbeddingPlanner
from bb_usd.planners.openai_chat import OpenAIPlanner

from planner_helpers import SMALL_HOUSE, FakeServer, accessorised_layout, chat, small_house, unset_llm_environment

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

DATA = SMALL_HOUSE
KEY = "sk-test-DO-NOT-LEAK-7f3a9c1e5b"


@pytest.fixture(scope="module")
def house() -> RuleLayout:
    return small_house()


@pytest.fixture(autouse=True)
def no_proxy_no_env(monkeypatch):
    """The test server is local: no proxy in between, and no LLM settings from the environment."""
    unset_llm_environment(monkeypatch)


def categories_of(layout: RuleLayout) -> list[str]:
    return list(dict.fromkeys(c.category for c in layout.components))


def unusual_answer(layout: RuleLayout) -> dict:
    """Each category's last style and its last material: not what the embedding planner picks for this house."""
    library = load_library()
    answer = {}
    for category in categories_of(layout):
        style = library.styles(category)[-1]
        answer[category] = {
            "family": style.name,
            "material": style.materials[-1],
            "rationale": f"{category} chosen by the fake model",
        }
    return answer


@pytest.fixture
def server():
    fake = FakeServer()
    yield fake
    fake.close()


def closed_port_url() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"http://127.0.0.1:{port}/v1"


def planner(base_url: str, **kwargs) -> OpenAIPlanner:
    return OpenAIPlanner(
        base_url=base_url, model="fake-model", api_key=KEY, **{"timeout_s": 2.0, "retries": 2, **kwargs}
    )


# --- Good answers --------------------------------------------------------------------------------


def test_a_good_answer_becomes_the_styles(server, house, caplog):
    answer = unusual_answer(house)
    server.reply = lambda request: chat(json.dumps(answer))
    styled = planner(server.base_url).plan(house.prompt, house)

    assert len(server.requests) == 1 and not caplog.records
    library = load_library()
    RuleLayout.model_validate(styled.model_dump())
    check_styles(styled)
    for comp in styled.components:
        chosen = answer[comp.category]
        assert (comp.style.family, comp.style.material) == (chosen["family"], chosen["material"])
        assert comp.style.source == "openai"
        assert comp.style.rationale == chosen["rationale"]
        assert comp.subcomponents == list(library.style(comp.category, chosen["family"]).subcomponents)
    assert [c.id for c in styled.components] == [c.id for c in house.components]
    assert styled != EmbeddingPlanner().plan(house.prompt, house)


def test_the_request_carries_the_schema_built_from_the_library(server, house):
    server.reply = lambda request: chat(json.dumps(unusual_answer(house)))
    planner(server.base_url).plan(house.prompt, house)

    request = server.requests[0]
    assert request["path"] == "/v1/chat/completions"
    assert request["headers"]["Authorization"] == f"Bearer {KEY}"
    body = request["body"]
    assert body["model"] == "fake-model"
    assert house.prompt in body["messages"][-1]["content"]
    response_format = body["response_format"]
    assert response_format["type"] == "json_schema"
    assert response_format["json_schema"]["strict"] is True
    schema = response_format["json_schema"]["schema"]
    library = load_library()
    assert schema["required"] == categories_of(house) == list(schema["properties"])
    assert schema["additionalProperties"] is False
    for category, choice in schema["properties"].items():
        assert choice["properties"]["family"]["enum"] == [s.name for s in library.styles(category)]
        assert choice["properties"]["material"]["enum"] == list(library.materials(category))
        assert choice["properties"]["rationale"]["type"] == "string"
        assert choice["required"] == ["family", "material", "rationale"]
        assert choice["additionalProperties"] is False


def test_no_key_sends_no_authorization_header(server, house):
    server.reply = lambda request: chat(json.dumps(unusual_answer(house)))
    OpenAIPlanner(base_url=server.base_url, model="fake-model").plan(house.prompt, house)
    assert "Authorization" not in server.requests[0]["headers"]


def test_a_bad_answer_is_retried_with_the_error_shown_to_the_model(server, house, caplog):
    replies = iter([chat("{not json"), chat(json.dumps(unusual_answer(house)))])
    server.reply = lambda request: next(replies)
    styled = planner(server.base_url).plan(house.prompt, house)

    assert len(server.requests) == 2 and not caplog.records
    assert {c.style.source for c in styled.components} == {"openai"}
    retry_messages = server.requests[1]["body"]["messages"]
    assert retry_messages[-2] == {"role": "assistant", "content": "{not json"}
    assert "invalid" in retry_messages[-1]["content"]


def test_a_key_echoed_into_a_rationale_is_redacted(server, house):
    answer = unusual_answer(house)
    answer["wall"]["rationale"] = f"your key is {KEY}"
    server.reply = lambda request: chat(json.dumps(answer))
    styled = planner(server.base_url).plan(house.prompt, house)
    assert KEY not in styled.model_dump_json()
    assert "[redacted]" in styled.components[0].style.rationale


# --- Failure paths: one warning, then the offline planner ----------------------------------------


def echo_key(request) -> str:
    """What a careless server might do: echo the credentials it was sent."""
    return request["headers"].get("Authorization", "")


def answer_with(category: str, field: str, value: str):
    def make(fake, house):
        def reply(request):
            answer = unusual_answer(house)
            answer[category][field] = f"{value} {echo_key(request)}"
            return chat(json.dumps(answer))

        return reply

    return make


def answer_without(category: str):
    def make(fake, house):
        answer = unusual_answer(house)
        del answer[category]
        return lambda request: chat(json.dumps(answer))

    return make


def content(text: str):
    return lambda fake, house: lambda request: chat(text + echo_key(request))


def http_error(status: int, text: str):
    return lambda fake, house: lambda request: (status, {"error": {"message": f"{text} {echo_key(request)}"}})


def not_a_chat_completion(fake, house):
    return lambda request: (200, {"echo": echo_key(request)})


def slower_than_the_timeout(fake, house):
    def reply(request):
        fake.release.wait(5)
        return chat("{}")

    return reply


FAILURES = [  # (reply, requests the server should see, what the warning says)
    pytest.param(content("{not json "), 3, ("Invalid JSON",), id="malformed_json"),
    pytest.param(
        answer_with("wall", "family", "gothic_revival"), 3, ("wall.family", "[redacted]"), id="family_outside_enum"
    ),
    pytest.param(answer_with("roof", "material", "unobtainium"), 3, ("roof.material",), id="material_outside_enum"),
    pytest.param(answer_without("roof"), 3, ("roof: missing",), id="missing_category"),
    pytest.param(not_a_chat_completion, 3, ("not a chat completion",), id="not_a_chat_completion"),
    pytest.param(http_error(500, "boom for"), 3, ("HTTP 500", "[redacted]", "attempt 3 of 3"), id="http_500"),
    pytest.param(http_error(401, "bad key"), 1, ("HTTP 401", "[redacted]", "not retried"), id="http_401"),
    pytest.param(slower_than_the_timeout, 1, ("no answer", "timeout_s=0.3 used up"), id="slow"),
]


def assert_fell_back(styled, house, caplog, *reasons: str):
    assert styled == EmbeddingPlanner().plan(house.prompt, house)
    warnings = [r for r in caplog.records if r.levelname == "WARNING"]  # from any logger
    assert len(warnings) == 1, [r.getMessage() for r in warnings]
    message = warnings[0].getMessage()
    assert "\n" not in message
    assert message.startswith("bb-usd: warning: LLM planner failed (")
    assert message.endswith("); falling back to the embedding planner")
    for reason in reasons:
        assert reason in message


@pytest.mark.parametrize("make_reply, expected_requests, reasons", FAILURES)
def test_failures_fall_back_after_one_warning_within_bounded_retries(
    make_reply, expected_requests, reasons, server, house, caplog, capfd
):
    server.reply = make_reply(server, house)
    timeout_s = 0.3 if make_reply is slower_than_the_timeout else 2.0
    styled = planner(server.base_url, timeout_s=timeout_s).plan(house.prompt, house)

    assert_fell_back(styled, house, caplog, *reasons)
    assert len(server.requests) == expected_requests
    assert all(r["headers"]["Authorization"] == f"Bearer {KEY}" for r in server.requests)
    out, err = capfd.readouterr()
    for text in (caplog.text, out, err, styled.model_dump_json()):
        assert KEY not in text


def test_a_material_outside_the_chosen_family_is_refused(server, house, caplog):
    """The schema's material enum is the category's union; the pairing is checked afterwards.
    The shipped library gives every wall style every wall material, so one style is narrowed."""
    wall = templates()["wall"]
    narrowed = dataclasses.replace(wall, style_materials={**wall.style_materials, "curtain": ("glass",)})

    answer = unusual_answer(house)
    answer["wall"] = {"family": "curtain", "material": "brick_red", "rationale": "red curtain"}
    server.reply = lambda request: chat(json.dumps(answer))
    chosen = planner(server.base_url)
    chosen.templates = {**chosen.templates, "wall": narrowed}
    styled = chosen.plan(house.prompt, house)
    assert_fell_back(styled, house, caplog, "wall.material: 'brick_red' is not a material of wall style curtain")
    assert len(server.requests) == 3


def test_a_refused_connection_falls_back(house, caplog, capfd):
    styled = planner(closed_port_url()).plan(house.prompt, house)
    assert_fell_back(styled, house, caplog, "cannot reach", "attempt 3 of 3")
    out, err = capfd.readouterr()
    for text in (caplog.text, out, err, styled.model_dump_json()):
        assert KEY not in text


def test_retries_zero_means_one_attempt(server, house, caplog):
    server.reply = lambda request: (503, {"error": "busy"})
    planner(server.base_url, retries=0).plan(house.prompt, house)
    assert len(server.requests) == 1
    assert "attempt 1 of 1" in caplog.records[0].getMessage()


def test_the_warning_is_one_line_on_stderr_without_logging_set_up(tmp_path):
    """In a fresh process with no logging configured (as under the CLI) the user sees one line."""
    script = textwrap.dedent(f"""
        import json
        from bb_usd.layout import Box, Generator
        from bb_usd.planners.openai_chat import OpenAIPlanner
        from bb_usd.rules import build_rule_layout
        data = json.loads(open({str(DATA)!r}).read())
        layout = build_rule_layout([Box(**b) for b in data["boxes"]], prompt=data["prompt"], seed=1,
                                   generator=Generator(source="user"))
        planner = OpenAIPlanner(base_url={closed_port_url()!r}, model="m", retries=0)
        print(planner.plan(layout.prompt, layout).components[0].style.source)
    """)
    env = {"BB_LLM_API_KEY": KEY, "PATH": "/usr/bin:/bin"}
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "embedding"
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("bb-usd: warning: LLM planner failed (cannot reach "), lines
    assert KEY not in done.stderr + done.stdout


# --- Configuration -------------------------------------------------------------------------------


def test_settings_come_from_the_environment(server, house, monkeypatch):
    monkeypatch.setenv("BB_LLM_BASE_URL", server.base_url + "/")
    monkeypatch.setenv("BB_LLM_MODEL", "env-model")
    monkeypatch.setenv("BB_LLM_API_KEY", KEY)
    server.reply = lambda request: chat(json.dumps(unusual_answer(house)))
    chosen = get_planner("openai")
    assert chosen.name == "openai" and KEY not in repr(chosen)
    chosen.plan(house.prompt, house)
    request = server.requests[0]
    assert request["path"] == "/v1/chat/completions"
    assert request["body"]["model"] == "env-model"
    assert request["headers"]["Authorization"] == f"Bearer {KEY}"


def test_the_timeout_comes_from_the_environment_when_not_given(monkeypatch):
    monkeypatch.setenv("BB_LLM_TIMEOUT_S", "600")
    assert OpenAIPlanner(base_url="http://127.0.0.1:1/v1", model="m").timeout_s == 600.0
    monkeypatch.setenv("BB_LLM_TIMEOUT_S", "soon")
    with pytest.raises(InputError, match=r"^BB_LLM_TIMEOUT_S: expected seconds, got 'soon'$"):
        OpenAIPlanner(base_url="http://127.0.0.1:1/v1", model="m")


@pytest.mark.parametrize(
    "settings, field",
    [
        ({"model": "m"}, "BB_LLM_BASE_URL"),
        ({"base_url": "http://127.0.0.1:1/v1"}, "BB_LLM_MODEL"),
        ({"base_url": "127.0.0.1:8080/v1", "model": "m"}, "BB_LLM_BASE_URL"),
        ({"base_url": "http://127.0.0.1:1/v1", "model": "m", "timeout_s": 0}, "timeout_s"),
        ({"base_url": "http://127.0.0.1:1/v1", "model": "m", "retries": -1}, "retries"),
        ({"base_url": "http://127.0.0.1:1/v1", "model": "m", "api_key": KEY + "\r\nX-Injected: 1"}, "BB_LLM_API_KEY"),
    ],
)
def test_bad_settings_are_one_line_errors_naming_the_field(settings, field):
    with pytest.raises(InputError) as caught:
        OpenAIPlanner(**{"api_key": KEY, **settings})
    message = str(caught.value)
    assert message.startswith(field + ":") and "\n" not in message
    assert KEY not in message


def test_unknown_planner_lists_the_available_ones():
    with pytest.raises(InputError, match=r"available: embedding, openai"):
        get_planner("oracle")


# --- Edit instructions ---------------------------------------------------------------------------


def test_an_instruction_becomes_the_models_operations(server, house, caplog):
    wall = next(c for c in house.components if c.category == "wall")
    answered = [
        {"op": "set", "target": wall.id, "key": "material", "value": "stone", "numbers": []},
        {"op": "set", "target": wall.id, "key": "material", "value": "stone", "numbers": []},  # said twice
        {"op": "move", "target": "Window_0005", "key": "-", "value": "-", "numbers": [0.5, 0, 0]},
        {"op": "add", "target": wall.id, "key": "-", "value": "door", "numbers": [0.5, 0.2, 1.0, 2.1]},
    ]
    server.reply = lambda request: chat(json.dumps({"ops": answered}))
    reading = planner(server.base_url).instruct("make that wall stone", house)

    assert [op.model_dump() for op in reading.ops] == [
        {"op": "set", "target": wall.id, "key": "material", "value": "stone"},
        {"op": "move", "target": "Window_0005", "by": (0.5, 0.0, 0.0)},
        {"op": "add", "category": "door", "on": wall.id, "uv": (0.5, 0.2), "size": (1.0, 2.1)},
    ]
    assert not reading.unmapped and not caplog.records
    schema = server.requests[0]["body"]["response_format"]["json_schema"]["schema"]
    operation = schema["properties"]["ops"]["items"]["properties"]
    assert operation["op"]["enum"] == ["set", "remove", "resize", "move", "add", "regenerate"]
    assert operation["target"]["enum"] == [*(c.id for c in house.components), "-"]
    assert schema["properties"]["ops"]["maxItems"] == 2 * len(house.components)


def flat(op: str, target: str, key: str = "-", value: str = "-", numbers: list | None = None) -> dict:
    return {"op": op, "target": target, "key": key, "value": value, "numbers": numbers or []}


def test_a_regenerate_answer_names_the_categories_to_resample(server, house, caplog):
    answered = [
        flat("regenerate", "-", value="window"),
        flat("regenerate", "-", value="window"),
        flat("regenerate", "-", value="door"),
        flat("remove", "Window_0005"),
    ]
    server.reply = lambda request: chat(json.dumps({"ops": answered}))
    reading = planner(server.base_url).instruct("give it new windows and doors, and lose that one", house)

    assert reading.regenerate == ["window", "door"]
    assert [op.model_dump() for op in reading.ops] == [{"op": "remove", "target": "Window_0005"}]
    assert not caplog.records


@pytest.mark.parametrize(
    "ops, reason",
    [
        (
            [flat("regenerate", "-", value="wall")],
            "only door, window, balcony, awning, pipe can be regenerated, not 'wall'",
        ),
        ([flat("remove", "-")], "'-' is not a component of this building"),
        ([flat("remove", "Chimney_9999")], "'Chimney_9999' is not a component of this building"),
        ([flat("set", "Wall_0000", "material", "slate")], "'slate' is not a wall material"),
        ([flat("add", "Wall_0000", value="arched", numbers=[0.5, 0.5, 1, 1])], "unknown category 'arched'"),
        ([flat("move", "Wall_0000", numbers=[1, 2])], "move needs 3 numbers, got 2"),
        ([], "no operations"),
    ],
)
def test_a_bad_instruction_answer_falls_back_to_the_embedding_reading(server, house, caplog, ops, reason):
    server.reply = lambda request: chat(json.dumps({"ops": ops}))
    reading = planner(server.base_url).instruct("remove the chimney", house)

    assert reading == EmbeddingPlanner().instruct("remove the chimney", house)
    (warning,) = [r.getMessage() for r in caplog.records if r.levelname == "WARNING"]
    assert reason in warning and warning.endswith("falling back to the embedding planner")
    assert len(server.requests) == 3


def test_accessories_get_one_choice_per_host_each_from_the_styles_that_stand_there(server):
    layout = accessorised_layout()
    answer = {
        "wall": {"family": "plain", "material": "stucco"},
        "roof": {"family": "gable", "material": "slate"},
        "accessory on wall": {"family": "sign", "material": "timber"},
        "accessory on roof": {"family": "antenna", "material": "steel"},
    }
    server.reply = lambda request: chat(json.dumps({k: {**v, "rationale": "fake"} for k, v in answer.items()}))
    styled = {c.id: c.style.family for c in planner(server.base_url).plan("a cottage", layout).components}
    assert (styled["Accessory_0002"], styled["Accessory_0003"]) == ("sign", "antenna")
    assert "accessory on wall:\n  - lamp:" in server.requests[0]["body"]["messages"][1]["content"]


def test_a_roof_style_chosen_for_an_accessory_on_a_wall_is_a_bad_answer(server, caplog):
    layout = accessorised_layout()
    answer = {
        "wall": {"family": "plain", "material": "stucco"},
        "roof": {"family": "gable", "material": "slate"},
        "accessory on wall": {"family": "dormer", "material": "timber"},  # dormers stand on roofs
        "accessory on roof": {"family": "antenna", "material": "steel"},
    }
    server.reply = lambda request: chat(json.dumps({k: {**v, "rationale": "fake"} for k, v in answer.items()}))
    styled = planner(server.base_url).plan(layout.prompt, layout)
    assert_fell_back(styled, layout, caplog, "accessory on wall.family: 'dormer' is not one of its styles (lamp, sign)")


def test_a_dormer_on_the_flat_roof_the_same_answer_chose_is_retried_with_the_reason(server, caplog):
    layout = accessorised_layout()
    answer = {
        "wall": {"family": "plain", "material": "stucco"},
        "roof": {"family": "flat", "material": "bitumen"},
        "accessory on wall": {"family": "sign", "material": "timber"},
        "accessory on roof": {"family": "dormer", "material": "timber"},
    }
    fixed = {**answer, "accessory on roof": {"family": "antenna", "material": "steel"}}
    replies = iter([chat(json.dumps({k: {**v, "rationale": "fake"} for k, v in a.items()})) for a in (answer, fixed)])
    server.reply = lambda request: next(replies)
    styled = {c.id: c.style.family for c in planner(server.base_url).plan("a cottage", layout).components}
    assert (styled["Roof_0001"], styled["Accessory_0003"]) == ("flat", "antenna") and not caplog.records
    retry = server.requests[1]["body"]["messages"][-1]["content"]
    assert (
        "accessory on roof.family: 'dormer' does not stand on a flat roof (styles that do: antenna, rooftop_unit)"
    ) in retry


def test_the_api_key_is_never_written_into_the_building_or_its_edit_history(server, tmp_path, monkeypatch, capsys):
    from bb_usd.cli import main as cli_main
    from bb_usd.options import BuildOptions
    from bb_usd.pipeline import build

    monkeypatch.setenv("BB_LLM_API_KEY", KEY)
    house = small_house()
    server.reply = lambda request: chat(json.dumps(unusual_answer(house)))
    out = tmp_path / "house"
    options = BuildOptions(planner="openai", llm_base_url=server.base_url, llm_model="m", bake_all=False)
    build(SMALL_HOUSE, out, options=options)
    flags = ["--planner", "openai", "--llm-base-url", server.base_url, "--llm-model", "m"]
    assert cli_main(["edit", str(out), "switch the walls to red brick", *flags]) == 0  # answered by the fallback
    assert cli_main(["plan", str(out), *flags]) == 0
    assert len(server.requests) >= 3 and all(r["headers"]["Authorization"] == f"Bearer {KEY}" for r in server.requests)
    files = [p for p in out.rglob("*") if p.is_file()]
    assert any(".bb-usd" in p.parts for p in files)  # the history is among them
    assert [p for p in files if KEY.encode() in p.read_bytes()] == []
    printed = capsys.readouterr()
    assert KEY not in printed.out + printed.err
