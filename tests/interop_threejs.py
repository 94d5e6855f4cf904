"""three.js's USD loader (examples/jsm/loaders/USDLoader.js) under Node, headless: a web
viewer's reader, written independently of Pixar's USD. The npm package is pinned, so a new
three release changes what the tests see only when this line does."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from interop_env import builder, cached_env

THREE_VERSION = "0.187.0"
PROBE = Path(__file__).parent / "interop" / "threejs_probe.mjs"


@builder("threejs")
def create(folder: Path) -> None:
    subprocess.run(
        ["npm", "install", "--prefix", str(folder), f"three@{THREE_VERSION}", "--no-audit", "--no-fund"], check=True
    )


def threejs_load(usdz: Path) -> dict:
    """What three.js makes of `usdz`: the probe's JSON (see interop/threejs_probe.mjs)."""
    run = subprocess.run(
        ["node", str(PROBE), str(cached_env("threejs")), str(usdz)],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    if run.returncode != 0:
        raise RuntimeError(f"three.js probe failed ({run.returncode}):\n{run.stdout}\n{run.stderr}")
    return json.loads(run.stdout)
