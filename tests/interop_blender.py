"""Blender as a Python module (the PyPI wheel `bpy`), in its own venv: bpy 5.0.1 is the last
release for Python 3.11, weighs about 1 GB and pins numpy<2, none of which the project's .venv
should carry."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from interop_env import builder, cached_env

PROBE = Path(__file__).parent / "interop" / "blender_probe.py"


def _python311() -> str:
    if sys.version_info[:2] == (3, 11):
        return str(Path(sys.base_prefix) / "bin" / "python3.11")
    return "python3.11"


@builder("bpy")
def create(folder: Path) -> None:
    subprocess.run([_python311(), "-m", "venv", str(folder / "venv")], check=True)
    subprocess.run(
        [str(folder / "venv" / "bin" / "python"), "-m", "pip", "install", "-q", "bpy==5.0.1", "numpy<2"], check=True
    )


def blender_import(usda: Path, env: dict[str, str] | None = None) -> dict:
    """What Blender makes of `usda`: the probe's JSON (see interop/blender_probe.py).
    `env` (default: ours) is the probe's whole environment, so a caller decides whether our
    schema plugin is on PXR_PLUGINPATH_NAME."""
    python = cached_env("bpy") / "venv" / "bin" / "python"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "scene.json"
        run = subprocess.run(
            [str(python), str(PROBE), str(usda), str(out)],
            check=False,
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        if run.returncode != 0 or not out.is_file():
            raise RuntimeError(f"blender probe failed ({run.returncode}):\n{run.stdout}\n{run.stderr}")
        return json.loads(out.read_text())
