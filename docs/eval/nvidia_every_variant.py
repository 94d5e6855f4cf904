"""NVIDIA's asset validator over every variant combination of built buildings: the check the
suite leaves out for its minutes (tests/interop/test_nvidia_validator.py runs the selected
variants). Needs the test extra (omniverse-asset-validator).

    .venv/bin/bb-usd generate "a two-storey Victorian house with a porch, a chimney and a slate hip roof" \\
        --out /tmp/nv/grammar --seed 0 --layout-source procedural
    .venv/bin/bb-usd generate "a three-storey red brick townhouse with a gable roof and two balconies" \\
        --out /tmp/nv/model --seed 0
    .venv/bin/python -P docs/eval/nvidia_every_variant.py /tmp/nv/grammar /tmp/nv/model

Build them with every variant baked (the default, not --no-bake): a placeholder payload is an
empty layer, which the validator would check as such. Prints each building's findings counted
by rule and severity, and the seconds it took; writes findings.csv beside each building.usda.
Exits 1 when any finding is a failure or an error, 0 otherwise.
"""

from __future__ import annotations

import csv
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path


def validate_every_variant(folder: Path) -> tuple[list[dict], float]:
    report = folder / "findings.csv"
    start = time.perf_counter()
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "omni.asset_validator",
            "--variants",
            "--csv-output",
            str(report),
            str(folder / "building.usda"),
        ],
        capture_output=True,
        text=True,
    )
    seconds = time.perf_counter() - start
    if done.returncode not in (0, 1) or not report.is_file():
        raise SystemExit(f"{folder}: the validator did not run: {done.stderr.strip().splitlines()[-1:]}")
    with report.open(newline="") as rows:
        return list(csv.DictReader(rows)), seconds


def main(folders: list[str]) -> int:
    if not folders:
        raise SystemExit("usage: nvidia_every_variant.py BUILDING_FOLDER [...]")
    worst = 0
    for name in folders:
        folder = Path(name)
        if not (folder / "building.usda").is_file():
            raise SystemExit(f"{folder}: no building.usda (is it a bb-usd output folder?)")
        rows, seconds = validate_every_variant(folder)
        counts = Counter((r["Rule"], r["Severity"]) for r in rows)
        print(f"{folder}: {len(rows)} findings in {seconds:.0f} s")
        for (rule, severity), n in sorted(counts.items()):
            print(f"  {n:5d}  {rule} ({severity})")
        if any(severity in ("Failure", "Error") for _, severity in counts):
            worst = 1
    return worst


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
