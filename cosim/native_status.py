"""Which compiled fast paths this installation has (they are optional at build time).

The C extensions are built by the same ``pip install`` as the package, with ``optional = true``
in pyproject.toml: without a C compiler the build skips them and the pure-Python paths run, with
the same results bit for bit (the tests pin each pair) but about twice the run time. That must
not pass unnoticed: the commands that simulate say so on stderr, once, and ``cosim bench``
records the missing modules.
"""

from __future__ import annotations

import importlib.util
import sys
from typing import TextIO

__all__ = ["EXT_MODULES", "missing", "warn_if_missing"]

#: the extension modules pyproject.toml builds (a test keeps the two lists equal)
EXT_MODULES: tuple[str, ...] = (
    "bullet_scene._native.servo",
    "bullet_scene._native.substeps",
    "bullet_scene._native.setpoint",
    "bullet_scene._native.preview",
    "cosim._native.rows",
    "bullet_scene._native.jr3",
    "bullet_scene._native.rays",
    "bullet_scene._native.edges",
    "cosim._native.fmi_calls",
)

_warned = False


def missing() -> list[str]:
    """The compiled modules of :data:`EXT_MODULES` this installation lacks."""
    out = []
    for name in EXT_MODULES:
        try:
            found = importlib.util.find_spec(name) is not None
        except ImportError:
            found = False
        if not found:
            out.append(name)
    return out


def warn_if_missing(stream: TextIO | None = None) -> list[str]:
    """One line on ``stream`` (stderr) naming the missing modules, once per process."""
    global _warned
    gone = missing()
    if gone and not _warned:
        _warned = True
        print(f"cosim: note: the compiled fast paths {', '.join(gone)} were not built (no C "
              "compiler at install time?): the pure-Python paths run, with the same results but "
              "slower; install a C compiler and reinstall (make setup, or pip install -e .) to "
              "build them", file=sys.stderr if stream is None else stream)
    return gone
