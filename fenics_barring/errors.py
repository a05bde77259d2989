"""Exception types shared by the package.

:class:`InputError` marks a problem with what the user asked for (a case file, a
command-line value, parameters that cannot be meshed or run). The command line prints
such errors as one line and exits with status 2; any other exception is a bug and keeps
its traceback.
"""


class InputError(ValueError):
    """Invalid user input; the message is one line that names the offending field."""


class RunStopped(Exception):
    """A run that stopped before its end but cleanly: a signal, the instability guard, a failed write.

    The message is one line (what, when, what was kept); ``status`` is the exit status.
    """

    def __init__(self, message: str, status: int):
        super().__init__(message)
        self.status = status
