"""The one exception type that reaches a user as a plain sentence."""


class HarnessError(ValueError):
    """Bad input or data, said in one sentence that names the value and what is accepted.

    The command line prints the message and exits non-zero, without a traceback.
    """
