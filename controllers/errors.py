"""The project's one exception type for bad input and impossible designs."""

__all__ = ["CosimError"]


class CosimError(ValueError):
    """Bad user input, an impossible design, or a failed build or run.

    Every message names the cause and, where there is one, what to do about it.
    The ``cosim`` command line turns it into a one-line message and a non-zero
    exit status, without a traceback.
    """
