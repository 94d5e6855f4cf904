"""Writing a file so that a reader sees its old version or its new one, never half of either.

Every writer in bb-usd goes through `replacing`: the new version is written to a hidden
temporary sibling (same folder, so the rename stays on one filesystem and is atomic) and
renamed over the target only when it is complete. A writer that fails or is killed leaves the
target as it was; a failure also removes the temporary file (a kill leaves it, hidden, for the
next run to overwrite or a city rerun to clear).
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def temporary_sibling(target: Path) -> Path:
    """A fresh hidden name beside `target`, unique to this process and call, ending in target's
    suffix (USD and torch pick the file format from it)."""
    return target.with_name(f".{target.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}{target.suffix}")


@contextmanager
def replacing(target: Path) -> Iterator[Path]:
    """Yield a temporary sibling of `target` to write; when the block ends normally, rename it
    over `target`. If the block raises, the temporary file is removed and `target` is untouched."""
    tmp = temporary_sibling(Path(target))
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def write_atomically(target: Path, data: str | bytes) -> None:
    """`target` replaced by `data` (text is written as UTF-8)."""
    with replacing(target) as tmp:
        if isinstance(data, str):
            tmp.write_text(data, encoding="utf-8")
        else:
            tmp.write_bytes(data)
