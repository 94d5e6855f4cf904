"""One writer per building folder: edits, undos, rebuilds and re-plans of a folder serialise.

The lock is an exclusive `flock` on the folder's building.usda, opened read-only: taking it
creates and writes no file, so a refused or failed command still leaves the folder exactly as
it was. The lock is advisory, between bb-usd processes; it ends with the process that holds it,
so a killed process never leaves a stale lock. A waiter gives up after BB_LOCK_TIMEOUT_S
seconds (default 600) with a one-line error naming the folder.
"""

from __future__ import annotations

import fcntl
import functools
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from bb_usd.errors import InputError

ROOT_FILE = "building.usda"
DEFAULT_TIMEOUT_S = 600.0
POLL_S = 0.05


def _timeout_s() -> float:
    text = os.environ.get("BB_LOCK_TIMEOUT_S", "")
    try:
        return float(text) if text else DEFAULT_TIMEOUT_S
    except ValueError:
        raise InputError(f"BB_LOCK_TIMEOUT_S: expected a number of seconds, got {text!r}") from None


@contextmanager
def building_lock(folder: Path) -> Iterator[None]:
    root = Path(folder) / ROOT_FILE
    if not root.is_file():
        raise InputError(f"{folder}: no {ROOT_FILE} in this folder (is it a bb-usd output folder?)")
    timeout = _timeout_s()
    fd = os.open(root, os.O_RDONLY)
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    raise InputError(
                        f"{folder}: another bb-usd process is editing or rebuilding this building "
                        f"(waited {timeout:g} s; BB_LOCK_TIMEOUT_S sets how long)"
                    ) from None
                time.sleep(POLL_S)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def serialised(function):
    """Run `function(folder, ...)` holding `folder`'s lock. Only entry points take it: a
    second flock on the same file from the same process would wait for itself."""

    @functools.wraps(function)
    def locked(folder, *args, **kwargs):
        with building_lock(Path(folder)):
            return function(folder, *args, **kwargs)

    return locked
