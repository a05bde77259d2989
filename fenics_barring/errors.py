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


def on_root(comm, fn, catch=(InputError,)):
    """``fn()`` on rank 0 of ``comm``; its value on every rank, or the exception it raised on every rank.

    Only exceptions of the ``catch`` types are shared (raised on every rank, so that no rank is
    left waiting in a collective); any other one is a bug and propagates on rank 0 alone.
    """
    value = error = None
    if comm.rank == 0:
        try:
            value = fn()
        except catch as err:
            error = err
    value, error = comm.bcast((value, error), root=0)
    if error is not None:
        raise error
    return value
