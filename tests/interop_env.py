"""Cached environments for the independent readers the interop tests drive (Blender as a
Python module, three.js under Node).

Each lives in its own folder under BB_INTEROP_CACHE (default ~/.cache/bb-usd/interop), never in
the project's .venv: bpy pins numpy<2 and weighs about 1 GB. A folder counts as ready only once
its `.complete` marker exists, so a setup killed midway is redone, not trusted; an flock keeps two
test processes from building the same one at once.

Run as a script (`python tests/interop_env.py`) it builds every environment up front, which is
what `make test` does, so the downloads are install time rather than test time.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

CACHE = Path(os.environ.get("BB_INTEROP_CACHE", Path.home() / ".cache" / "bb-usd" / "interop"))
READY = ".complete"

BUILDERS: dict[str, Callable[[Path], None]] = {}


def builder(name: str):
    """Register `create(folder)` as the way to build environment `name`."""

    def register(create: Callable[[Path], None]) -> Callable[[Path], None]:
        BUILDERS[name] = create
        return create

    return register


def cached_env(name: str) -> Path:
    """The folder of environment `name`, built by its registered builder if not yet complete."""
    folder = CACHE / name
    if (folder / READY).is_file():
        return folder
    CACHE.mkdir(parents=True, exist_ok=True)
    with open(CACHE / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (folder / READY).is_file():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir(parents=True)
            BUILDERS[name](folder)
            (folder / READY).touch()
    return folder


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    # Run as a script this file is `__main__`, and the reader modules register their builders with
    # `interop_env`, a second copy of it: the builds must go through that copy's registry.
    import interop_blender  # noqa: F401  (each module registers its builder)
    import interop_env
    import interop_threejs  # noqa: F401

    for env_name in interop_env.BUILDERS:
        print(f"interop env {env_name}: {interop_env.cached_env(env_name)}", flush=True)
