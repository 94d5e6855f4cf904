"""The rules as UsdValidation validators: registered once per process with the registry (a
task function and full `ValidatorMetadata` each, no plugInfo.json), next to Pixar's own."""

from __future__ import annotations

import threading
from collections.abc import Iterable

from pxr import Tf, Usd, UsdValidation

from bb_usd.usd.validation.context import Finding, Rule, run_of
from bb_usd.usd.validation.rules import RULE_NAMES, RULES

KEYWORD = "BBUsdValidators"
_TYPE_OF_SEVERITY = {
    "error": UsdValidation.ValidationErrorType.Error,
    "warning": UsdValidation.ValidationErrorType.Warn,
}


# --- registration with UsdValidation ----------------------------------------------------------


def _to_errors(findings: Iterable[Finding], stage: Usd.Stage) -> list[UsdValidation.ValidationError]:
    errors = []
    for f in findings:
        site = (
            UsdValidation.ValidationErrorSite(f.layer, f.path)
            if f.layer is not None
            else UsdValidation.ValidationErrorSite(stage, f.path)
        )
        errors.append(UsdValidation.ValidationError(f.code, _TYPE_OF_SEVERITY[f.severity], [site], f.message))
    return errors


def _prim_task(rule: Rule):
    def task(prim: Usd.Prim, time_range: UsdValidation.ValidationTimeRange):
        if prim.IsPseudoRoot():
            return []
        return _to_errors(rule.check_prim(prim, run_of(prim.GetStage())), prim.GetStage())

    return task


def _stage_task(rule: Rule):
    def task(stage: Usd.Stage, time_range: UsdValidation.ValidationTimeRange):
        return _to_errors(rule.check_stage(stage, run_of(stage)), stage)

    return task


_register_lock = threading.Lock()


def register_validators() -> list[UsdValidation.Validator]:
    """Register every bb-usd rule with UsdValidation (once per process) and return them."""
    registry = UsdValidation.ValidationRegistry()
    with _register_lock:
        for rule in RULES:
            if registry.HasValidator(rule.name):
                continue
            for type_name in rule.schema_types:
                if not Tf.Type.FindByName(type_name):  # ARCHITECTURE §10: an alias never runs
                    raise RuntimeError(f"{rule.name}: schemaTypes entry {type_name!r} is not a TfType name")
            metadata = UsdValidation.ValidatorMetadata(
                name=rule.name,
                keywords=[KEYWORD],
                doc=rule.description,
                schemaTypes=list(rule.schema_types),
                isTimeDependent=False,
                isSuite=False,
            )
            if rule.on_stage:
                registry.RegisterStageValidator(metadata, _stage_task(rule))
            else:
                registry.RegisterPrimValidator(metadata, _prim_task(rule))
    return [registry.GetOrLoadValidatorByName(name) for name in RULE_NAMES]


def usd_validators() -> list[UsdValidation.Validator]:
    """Every validator the installed USD plugins register (Pixar's), not bb-usd's."""
    return [
        v for v in UsdValidation.ValidationRegistry().GetOrLoadAllValidators() if v.GetMetadata().name not in RULE_NAMES
    ]
