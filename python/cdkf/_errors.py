"""The exceptions and warnings of the cdkf package.

Every failure carries the message the ``cdkf`` command prints for the same input (the file and
line of a malformed row, the option that is wrong, the run that does not exist), and its class
says which of the command's exit codes it stands for.
"""


class Error(Exception):
    """A cdkf call failed; the message is the cdkf command's for the same input."""

    exit_code = 1


class InputError(Error, ValueError):
    """Bad input: a malformed file or array, a bad option (the CLI's exit code 2)."""

    exit_code = 2


class NoServerError(Error, ConnectionError):
    """No cdkf-server answered within the timeout (the CLI's exit code 3)."""

    exit_code = 3


class ServerError(Error):
    """The server (or the database file) answered with an error, e.g. a run that does not
    exist, a filter it refuses, a run of someone else's (the CLI's exit code 4)."""

    exit_code = 4


class CdkfWarning(UserWarning):
    """What the cdkf command prints as a warning (a sequence without detections, a missing
    result file, a class without ground truth)."""


def error_for(code: int, message: str) -> Error:
    """The exception of a command's exit code with its message."""
    cls = {2: InputError, 3: NoServerError, 4: ServerError}.get(code, Error)
    err = cls(message)
    err.exit_code = code
    return err
