"""The one error type users see.

Every failure a user can cause (a bad layout, a bad flag, a missing file) is raised as a
`BBError` with a one-line message that names the file, component or field at fault. The CLI
prints that line and exits with `exit_code`; it never shows a traceback for one of these.
"""

from pydantic import ValidationError


class BBError(Exception):
    """A user-facing failure with a one-line message."""

    exit_code = 1

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


class InputError(BBError):
    """The input (layout, JSON, flag value) is invalid. Exit code 2, like argparse."""

    exit_code = 2


def one_line(exc: BaseException) -> str:
    """Why `exc` was raised, on one line, for a message that quotes it. A pydantic validation
    error gives its first error as "location: message"; a pxr Tf error the commentary of its
    first error (its text is "Error in 'function' at line N in file F : 'commentary'"); anything
    else the first non-blank line of its text, or its type's name."""
    if isinstance(exc, ValidationError) and exc.errors():
        first = exc.errors()[0]
        where = ".".join(str(part) for part in first["loc"])
        return f"{where}: {first['msg']}" if where else first["msg"]
    text = str(exc)
    for line in text.splitlines():
        if " : '" in line:
            return " ".join(line.split(" : '", 1)[1].rstrip().rstrip("'").split())
    return next((" ".join(line.split()) for line in text.splitlines() if line.strip()), type(exc).__name__)
