"""The one error type users see.

Every failure a user can cause (a bad layout, a bad flag, a missing file) is raised as a
`BBError` with a one-line message that names the file, component or field at fault. The CLI
prints that line and exits with `exit_code`; it never shows a traceback for one of these.
"""


class BBError(Exception):
    """A user-facing failure with a one-line message."""

    exit_code = 1

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))


class InputError(BBError):
    """The input (layout, JSON, flag value) is invalid. Exit code 2, like argparse."""

    exit_code = 2
