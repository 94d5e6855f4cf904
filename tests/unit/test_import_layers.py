"""The arrows run one way: no module imports one of a higher stage (ARCHITECTURE §1).

The stages, lowest first, as prefixes of module names (the longest prefix that matches decides).
Every import counts, at module level or inside a function: a deferred import is still an arrow.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {"bb_usd": ROOT / "bb_usd", "bb_usd.model": ROOT / "model"}

STAGES = [
    # what every stage stands on: the data model, errors, files, USD layer metadata, pictures
    (
        "foundation",
        [
            "bb_usd",
            "bb_usd.errors",
            "bb_usd.vectors",
            "bb_usd.files",
            "bb_usd.layout",
            "bb_usd.layout_files",
            "bb_usd.prompt",
            "bb_usd.edit_ops",
            "bb_usd.render",
            "bb_usd.usd.schemas",
            "bb_usd.usd.layers",
            "bb_usd.model.defaults",
            "bb_usd.dataset.measure",
            "bb_usd.dataset.boxes",
        ],
    ),
    ("dataset", ["bb_usd.dataset"]),
    ("model", ["bb_usd.model"]),
    (
        "rules",
        [
            "bb_usd.rules",
            "bb_usd.attachment",
            "bb_usd.metrics.common",
            "bb_usd.metrics.structure",
            "bb_usd.metrics.faithfulness",
            "bb_usd.verifier",
            "bb_usd.candidates",
            "bb_usd.regeneration",
        ],
    ),
    ("styles", ["bb_usd.assets", "bb_usd.planners"]),
    ("geometry", ["bb_usd.pcg"]),
    ("stage", ["bb_usd.usd"]),
    # what wires the stages together or measures them, above all of them
    (
        "tools",
        [
            "bb_usd.options",
            "bb_usd.layout_sources",
            "bb_usd.pipeline",
            "bb_usd.api",
            "bb_usd.cli",
            "bb_usd.city",
            "bb_usd.city_stage",
            "bb_usd.bench",
            "bb_usd.built_eval",
            "bb_usd.authoring",
            "bb_usd.metrics",
            "bb_usd.model.train",
            "bb_usd.model.evaluate",
            "bb_usd.model.card",
            "bb_usd.model.curves",
            "bb_usd.model.sampling_io",
        ],
    ),
]


def module_files() -> dict[str, Path]:
    found = {}
    for package, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            parts = [p for p in path.relative_to(folder).with_suffix("").parts if p != "__init__"]
            if package == "bb_usd" and parts[:1] == ["model"]:
                continue
            found[".".join([package, *parts])] = path
    return found


def imported(path: Path, known: set[str]) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names if alias.name.startswith("bb_usd")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("bb_usd"):
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                names.add(full if full in known else node.module)
    return names


def stage_of(module: str) -> int:
    best = max(
        (
            (len(prefix), rank)
            for rank, (_, prefixes) in enumerate(STAGES)
            for prefix in prefixes
            if module == prefix or module.startswith(prefix + ".")
        ),
        default=None,
    )
    assert best is not None, f"{module} is in no stage: add it to STAGES"
    return best[1]


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    return sorted(
        f"{module} ({STAGES[stage_of(module)][0]}) imports {target} ({STAGES[stage_of(target)][0]})"
        for module, targets in graph.items()
        for target in targets
        if stage_of(target) > stage_of(module)
    )


def test_no_module_imports_a_higher_stage():
    files = module_files()
    graph = {module: imported(path, set(files)) - {module} for module, path in files.items()}
    assert len(graph) > 90 and sum(map(len, graph.values())) > 300  # the walk sees the package
    assert not upward_imports(graph), "\n".join(upward_imports(graph))


def test_the_asset_package_imports_nothing_from_pcg():
    files = module_files()
    for module, path in files.items():
        if module.startswith("bb_usd.assets"):
            assert not {t for t in imported(path, set(files)) if t.startswith("bb_usd.pcg")}, module


def test_an_upward_import_is_caught():
    assert upward_imports({"bb_usd.pcg.parts": {"bb_usd.usd.stage"}}) == [
        "bb_usd.pcg.parts (geometry) imports bb_usd.usd.stage (stage)"
    ]
    assert upward_imports({"bb_usd.usd.stage": {"bb_usd.pcg.parts"}}) == []


# The CLI parses arguments and calls the public API (ARCHITECTURE §1): besides bb_usd.api it reads
# only the data model it prints schemas of, the edit operations its flags parse into, the names
# and defaults its parsers offer, and (for `bench`) the benchmarks.
CLI_MAY_IMPORT = (
    "bb_usd.api",
    "bb_usd.cli",
    "bb_usd.errors",
    "bb_usd.layout",
    "bb_usd.edit_ops",
    "bb_usd.options",
    "bb_usd.model.defaults",
    "bb_usd.planners",
    "bb_usd.city_stage",
    "bb_usd.bench",
)


def test_the_cli_reaches_the_pipeline_only_through_the_api():
    files = module_files()
    cli = {module: path for module, path in files.items() if module == "bb_usd.cli" or module.startswith("bb_usd.cli.")}
    around = sorted(
        f"{module} imports {target}"
        for module, path in cli.items()
        for target in imported(path, set(files))
        if target != "bb_usd" and not any(target == ok or target.startswith(ok + ".") for ok in CLI_MAY_IMPORT)
    )
    assert len(cli) >= 5 and not around
