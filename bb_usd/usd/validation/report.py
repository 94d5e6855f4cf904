"""What a validation run found: its `Issue`s and the `ValidationReport` the CLI prints."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from pxr import Sdf, UsdValidation

from bb_usd.usd.validation.geometry import GEOMETRY_RULE_NAMES
from bb_usd.usd.validation.rules import RULE_NAMES

_SEVERITY_OF_TYPE = {
    UsdValidation.ValidationErrorType.Error: "error",
    UsdValidation.ValidationErrorType.Warn: "warning",
    UsdValidation.ValidationErrorType.Info: "info",
}


# --- the report -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Issue:
    severity: str  # "error" | "warning" (| "info", from a validator that emits Info)
    path: str  # prim or property path, or a layer path relative to the building folder
    rule: str  # the validator's name, e.g. bb:openingAttached, usdValidation:CompositionErrorTest
    message: str
    code: str = ""  # the validator's error name
    combination: str | None = None  # the first variant combination it appeared in; None: as authored

    def line(self) -> str:
        where = f" [with {self.combination}]" if self.combination else ""
        return f"{self.severity}  {self.path or '-'}  {self.rule}  {self.message}{where}"


@dataclass
class ValidationReport:
    root: Path
    issues: list[Issue]
    combinations: list[str]  # labels of the combinations validated, in order
    combinations_available: int  # how many there were before the cap
    validators: list[str]  # names of every validator that ran (USD's and bb-usd's)
    seconds: float = 0.0
    payloads_checked: int = 0  # geometry section: payload files whose geometry was checked

    @property
    def error_count(self) -> int:
        return sum(i.severity == "error" for i in self.issues)

    @property
    def warning_count(self) -> int:
        return sum(i.severity == "warning" for i in self.issues)

    @property
    def usd_validators(self) -> list[str]:
        return [name for name in self.validators if name not in RULE_NAMES + GEOMETRY_RULE_NAMES]

    def summary(self) -> str:
        n = len(self.combinations)
        capped = (
            f" (capped: {self.combinations_available - n} more not checked; raise --max-combinations)"
            if self.combinations_available > n
            else ""
        )
        return (
            f"validated {n} variant combination{'s' * (n != 1)} and the geometry of "
            f"{_plural(self.payloads_checked, 'payload file')} of {self.root}: "
            f"{_plural(self.error_count, 'error')}, {_plural(self.warning_count, 'warning')}{capped}"
        )


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'s' * (n != 1)}"


def _site_path(site: UsdValidation.ValidationErrorSite, folder: Path) -> str:
    if site.IsProperty():
        return str(site.GetProperty().GetPath())
    if site.IsPrim():
        return str(site.GetPrim().GetPath())
    layer = site.GetLayer()
    if layer is None:
        return ""
    name = layer.realPath or layer.identifier
    if layer.realPath:
        rel = os.path.relpath(layer.realPath, folder)
        name = rel if not rel.startswith("..") else layer.realPath
    spec = site.GetPrimSpec()
    return f"{name}<{spec.path}>" if spec is not None and spec.path != Sdf.Path.absoluteRootPath else name


def issue_of(error: UsdValidation.ValidationError, folder: Path, combination: str | None) -> Issue | None:
    severity = _SEVERITY_OF_TYPE.get(error.GetType())
    if severity is None:  # ValidationErrorType.None_: "no error"
        return None
    validator = error.GetValidator()
    rule = validator.GetMetadata().name if validator is not None else error.GetIdentifier()
    sites = error.GetSites()
    path = _site_path(sites[0], folder) if sites else ""
    return Issue(severity, path, str(rule), " ".join(error.GetMessage().split()), str(error.GetName()), combination)
