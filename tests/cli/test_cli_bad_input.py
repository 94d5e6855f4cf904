"""Every bad input of the data model reaches the user as one line, exit code 2, and no files."""

import json

import pytest

from conftest import SMALL_HOUSE


@pytest.fixture
def run(bb_usd):
    return bb_usd


def _boxes() -> dict:
    return json.loads(SMALL_HOUSE.read_text())


def _rule_layout() -> dict:
    return {
        "scale_m": 10.0,
        "generator": {"source": "user"},
        "components": [
            {"id": "Wall_0000", "category": "wall", "center_m": [0, 0, 3], "size_m": [10, 0.3, 6]},
            {
                "id": "Window_0001",
                "category": "window",
                "center_m": [2, 0, 1.5],
                "size_m": [1.2, 0.3, 1.4],
                "parent": "Wall_0000",
                "attachment": {"target": "Wall_0000", "face": "-y", "uv": [0.7, 0.25]},
            },
        ],
    }


def _with_box(field: str, value) -> str:
    data = _boxes()
    data["boxes"][5][field] = value
    return json.dumps(data)


def _with_component(field: str, value) -> str:
    data = _rule_layout()
    data["components"][1][field] = value
    return json.dumps(data)


CASES = {
    "nan": (_with_box("center", [float("nan"), -4, 1.6]), "box 5 (window): center[0]: Input should be a finite number"),
    "inf": (_with_box("size", [1.2, float("inf"), 1.4]), "box 5 (window): size[1]: Input should be a finite number"),
    "zero size": (_with_box("size", [1.2, 0, 1.4]), "box 5 (window): size[1]: Input should be greater than 0"),
    "negative size": (_with_box("size", [-1.2, 0.3, 1.4]), "box 5 (window): size[0]: Input should be greater than 0"),
    "unknown category": (
        _with_box("category", "spaceship"),
        "box 5 (spaceship): category: unknown category 'spaceship'",
    ),
    "too many boxes": (
        json.dumps({"boxes": [{"category": "wall", "center": [i, 0, 1], "size": [1, 1, 2]} for i in range(65)]}),
        "boxes: 65 boxes do not fit in 64 slots",
    ),
    "malformed json": ('{"boxes": [{"category": "wall",]}', "malformed JSON at line 1 column 32"),
    "duplicate ids": (_with_component("id", "Wall_0000"), "component Wall_0000: id: duplicate id"),
    "missing target": (
        _with_component("attachment", {"target": "Wall_0042", "face": "-y", "uv": [0.5, 0.5]}),
        "component Window_0001: attachment.target: 'Wall_0042' does not exist",
    ),
    "neither boxes nor components": ('{"walls": []}', "expected a JSON object with 'boxes' or 'components'"),
    "nested 100,000 deep": ("[" * 100_000 + "]" * 100_000, "JSON nested too deeply to read"),
}


@pytest.mark.parametrize("case", CASES)
def test_bad_layout_gets_one_line_exit_2_and_no_output(case, tmp_path, run):
    text, message = CASES[case]
    path = tmp_path / "layout.json"
    path.write_text(text)
    out = tmp_path / "out"
    result = run("build", str(path), "--out", str(out))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0] == f"bb-usd: error: {path}: {message}" or lines[0].startswith(f"bb-usd: error: {path}: {message}")
    assert "Traceback" not in result.stderr
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["layout.json"]


def test_missing_layout_file(tmp_path, run):
    result = run("build", str(tmp_path / "nope.json"), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert result.stderr.strip() == f"bb-usd: error: {tmp_path / 'nope.json'}: file not found"


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--storeys", "0"], "--storeys: must be between 1 and 200, got 0"),
        (["--height", "-3"], "--height: must be a positive number of metres, got -3.0"),
        (["--height", "nan"], "--height: must be a positive number of metres, got nan"),
        (["--planner", "oracle"], "--planner: unknown planner 'oracle'"),
    ],
)
def test_bad_flags_are_named(flags, message, tmp_path, run):
    result = run("build", str(SMALL_HOUSE), "--out", str(tmp_path / "out"), *flags)
    assert result.returncode == 2
    assert result.stderr.strip().startswith(f"bb-usd: error: {message}")
    assert not (tmp_path / "out").exists()


def test_the_llm_planner_without_a_server_names_the_setting(tmp_path, run, monkeypatch):
    monkeypatch.delenv("BB_LLM_BASE_URL", raising=False)
    result = run("build", str(SMALL_HOUSE), "--out", str(tmp_path / "out"), "--planner", "openai", "--llm-model", "m")
    assert result.returncode == 2
    assert result.stderr.strip().startswith("bb-usd: error: BB_LLM_BASE_URL: not set")
    assert not (tmp_path / "out").exists()


def test_empty_prompt_is_refused(tmp_path, run):
    result = run("generate", "   ", "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert result.stderr.strip() == "bb-usd: error: PROMPT: must not be empty"


@pytest.mark.parametrize("prompt", ["\x07\u202e", "?!", "\u200b--\u200b"])
def test_a_prompt_without_words_is_refused(tmp_path, prompt):
    from bb_usd.errors import InputError
    from bb_usd.pipeline import generate

    with pytest.raises(InputError, match="PROMPT: holds no words"):
        generate(prompt, tmp_path / "out", layout_source="procedural")
    assert not (tmp_path / "out").exists()


def test_schema_prints_valid_json(run):
    result = run("schema")
    assert result.returncode == 0
    schema = json.loads(result.stdout)
    assert schema["title"] == "RuleLayout"
    assert "Component" in schema["$defs"]


def test_eval_with_a_missing_inception_file_fails_before_any_work(tmp_path, run):
    weights = tmp_path / "inception.pt"
    result = run(
        "eval",
        "--data",
        str(tmp_path / "no_data"),
        "--out",
        str(tmp_path / "report"),
        "--inception-weights",
        str(weights),
    )
    assert result.returncode == 2
    assert result.stderr.strip() == f"bb-usd: error: {weights}: --inception-weights file not found"
    assert not (tmp_path / "report").exists()


@pytest.mark.parametrize(
    "argv, names",
    [
        (["city", "0", "--out", "x"], "argument N: must be a positive integer, got 0"),
        (["city", "many", "--out", "x"], "argument N: must be a positive integer, got 'many'"),
        (["generate"], "the following arguments are required: prompt, --out"),
        (["no-such-command"], "invalid choice: 'no-such-command'"),
        (["edit", "x", "--set"], "argument --set: expected one argument"),
    ],
)
def test_a_usage_error_is_one_line_naming_the_argument(capsys, argv, names):
    from bb_usd.cli import main

    with pytest.raises(SystemExit) as stop:
        main(argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.count("\n") == 1 and names in err and "usage:" not in err, err
