"""The one exception type that reaches a user as a plain sentence."""

import contextlib


class HarnessError(ValueError):
    """Bad input or data, said in one sentence that names the value and what is accepted.

    The command line prints the message and exits non-zero, without a traceback.
    """


@contextlib.contextmanager
def said_through():
    """A HarnessError raised in a callback of library code that re-raises its callbacks' errors as its own (scipy's
    differential_evolution: "RuntimeError: The map-like callable must be ...") comes out as itself, its sentence."""
    try:
        yield
    except HarnessError:
        raise
    except Exception as exc:
        cause = exc.__cause__ or exc.__context__
        if isinstance(cause, HarnessError):
            raise cause from None
        raise
