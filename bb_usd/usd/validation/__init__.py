"""`bb-usd validate`: Pixar's UsdValidation validators plus bb-usd's own, over the variant
combinations of a building that matter (ARCHITECTURE §3, "Validation"). The rules are in
`rules.py`, their registration in `registry.py`, the combinations in `combinations.py`, the
report in `report.py`, the geometry section in `geometry.py`; this module runs them.

How it works
- bb-usd's rules are UsdValidation validators too. Each rule is a small class with its own name
  and description (in the spirit of OpenUSD's complianceChecker.py); `register_validators()`
  registers each with `UsdValidation.ValidationRegistry().RegisterPrimValidator` /
  `RegisterStageValidator`, with a Python task function and full `ValidatorMetadata` (no
  plugInfo.json is needed for that). Prim rules name their `schemaTypes` by **TfType** name
  (`BBSchemasComponent`, `UsdGeomMesh`), since a `ValidationContext` looks them up with
  `TfType::FindByName`: an alias there (`BBComponent`) silently never runs. Registration
  checks this.
- One `ValidationContext` holds every registered validator (Pixar's and ours) and validates the
  composed stage once per variant combination: the stage as authored first, then, for each
  (category, variant set, variant), the stage where every component of that category selects
  that variant, deduplicated and capped. Selections go into the stage's anonymous session layer,
  so nothing is ever written to the building's folder.
- Error types map onto severities: Error -> "error", Warn -> "warning", Info -> "info" (not
  counted; none of Pixar's validators emits Info on a generated building).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from pxr import Sdf, Tf, Usd, UsdValidation

from bb_usd.errors import InputError, one_line
from bb_usd.usd.read_stage import composed_layout
from bb_usd.usd.stage import ROOT_FILE
from bb_usd.usd.validation.combinations import DEFAULT_COMBINATION, Combination, apply_combination, variant_combinations
from bb_usd.usd.validation.context import RUNS, Finding, Rule, RunContext, components_of, open_layer, style_payloads
from bb_usd.usd.validation.geometry import GEOMETRY_RULE_NAMES, check_geometry
from bb_usd.usd.validation.registry import KEYWORD, register_validators, usd_validators
from bb_usd.usd.validation.report import Issue, ValidationReport, issue_of
from bb_usd.usd.validation.rules import RULE_NAMES, RULES

GEOMETRY_SECTION_RULE = "bb:geom"

__all__ = [
    "DEFAULT_COMBINATION",
    "KEYWORD",
    "RULES",
    "RULE_NAMES",
    "Combination",
    "Finding",
    "Issue",
    "Rule",
    "RunContext",
    "ValidationReport",
    "register_validators",
    "usd_validators",
    "validate_building",
    "variant_combinations",
]


# --- the entry point --------------------------------------------------------------------------

USD_ERROR_RULE = "usd:error"  # the rule of an issue made from a Tf error USD posted while validating


def _validate_once(
    context: UsdValidation.ValidationContext, validators: list[UsdValidation.Validator], stage: Usd.Stage
) -> tuple[list[UsdValidation.ValidationError], list[tuple[str, str]]]:
    """All validators in one context; if USD raises a Tf error from inside one (say, a validator
    that opens a corrupt layer), rerun them one at a time so the others' findings survive.
    Returns (errors, [(validator name, why it could not run)]). Python exceptions, i.e. bugs in
    bb-usd's rules, are not caught."""
    try:
        return list(context.Validate(stage)), []
    except Tf.ErrorException:
        pass
    errors, failures = [], []
    for validator in validators:
        try:
            errors += UsdValidation.ValidationContext([validator]).Validate(stage)
        except Tf.ErrorException as exc:
            failures.append((str(validator.GetMetadata().name), one_line(exc)))
    return errors, failures


def validate_building(dir: Path | str, max_combinations: int = 32) -> ValidationReport:
    """Validate the building in folder `dir` with Pixar's and bb-usd's validators, over the
    stage as authored and up to `max_combinations - 1` further variant combinations.
    Never writes to the folder. Raises InputError for a missing folder, a missing building.usda
    or one that does not open. Runs are serialised, one at a time per process."""
    with _run_lock:
        return _validate_building(Path(dir), max_combinations)


_run_lock = threading.Lock()


def _validate_building(folder: Path, max_combinations: int) -> ValidationReport:
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder")
    root = folder / ROOT_FILE
    if not root.is_file():
        raise InputError(f"{folder}: no {ROOT_FILE} in this folder")
    if max_combinations < 1:
        raise InputError(f"--max-combinations: must be a positive integer, got {max_combinations}")
    start = time.perf_counter()
    ours = register_validators()
    theirs = usd_validators()
    validators = theirs + ours
    context = UsdValidation.ValidationContext(validators)
    root_layer, why = open_layer(str(root.resolve()), reload_stale=True)
    if root_layer is None:
        raise InputError(f"{root}: {why}")

    found: dict[tuple[str, str, str, str], Issue] = {}

    def add(issue: Issue | None) -> None:
        if issue is not None:
            found.setdefault((issue.severity, issue.path, issue.rule, issue.message), issue)

    # USD also posts each composition problem as a Tf warning or error (once per combination).
    # The validators report them, so warnings are dropped; errors become issues, never lost.
    with Tf.DiagnosticTrap() as trap:
        session = Sdf.Layer.CreateAnonymous("bb-validate-session.usda")
        stage = Usd.Stage.Open(root_layer, session, Usd.Stage.LoadAll)
        for layer in stage.GetUsedLayers():  # layers another caller had open may be stale
            if not layer.anonymous and not layer.dirty:
                layer.Reload()
        run = RunContext()
        for prim in components_of(stage):
            for payloads in style_payloads(prim, run).values():
                for item in payloads:
                    if item.payload.assetPath:
                        run.open(item.asset_path, reload_stale=True)
        combos = variant_combinations(stage, run)
        checked = combos[:max_combinations]
        RUNS[session.identifier] = run
        try:
            for combo in checked:
                apply_combination(session, combo)
                label = None if combo.label == DEFAULT_COMBINATION else combo.label
                errors, failures = _validate_once(context, validators, stage)
                for error in errors:
                    add(issue_of(error, folder, label))
                for name, message in failures:
                    add(Issue("error", "", name, f"validator could not run: {message}", "Failed", label))
        finally:
            del RUNS[session.identifier]
            for diagnostic in trap.GetErrors():
                add(
                    Issue(
                        "error",
                        "",
                        USD_ERROR_RULE,
                        " ".join(diagnostic.commentary.split()),
                        str(diagnostic.errorCodeString),
                    )
                )
            trap.Clear()
    # The geometry is checked against the stage as authored, not the last combination tried: a
    # covering roof's selected style is an input of the roof it covers.
    session.Clear()
    payloads_checked = 0
    try:
        layout, _ = composed_layout(stage)
    except (InputError, ValueError, RuntimeError) as exc:
        # A stage that does not compose to a layout (the main section says why) gives PCG nothing
        # to place the payloads against: pydantic and pxr report it as ValueError / RuntimeError.
        why = one_line(exc)
        add(
            Issue(
                "error",
                "",
                GEOMETRY_SECTION_RULE,
                f"geometry not checked: the stage does not compose to a layout ({why})",
                "Geometry",
            )
        )
    else:
        payloads_checked, geometry = check_geometry(folder, layout)
        for finding in geometry:
            add(Issue("error", finding.path, finding.rule, finding.message, "Geometry"))
    order = {"error": 0, "warning": 1, "info": 2}
    issues = sorted(found.values(), key=lambda i: (order[i.severity], i.path, i.rule, i.message))
    return ValidationReport(
        root=root,
        issues=issues,
        combinations=[c.label for c in checked],
        combinations_available=len(combos),
        validators=sorted(v.GetMetadata().name for v in theirs) + list(RULE_NAMES) + list(GEOMETRY_RULE_NAMES),
        seconds=time.perf_counter() - start,
        payloads_checked=payloads_checked,
    )
