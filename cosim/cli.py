"""The ``cosim`` command line: one sub-command per module in :mod:`cosim.commands`."""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib.metadata import PackageNotFoundError, version

from controllers.errors import CosimError

__all__ = ["Terminated", "main", "package_version", "signals_as_interrupt"]

#: the distribution name in pyproject.toml
DISTRIBUTION = "contour-cosim"

#: sub-command name -> module in cosim.commands holding its ``add_parser``
COMMANDS: dict[str, str] = {
    "design": "design",
    "export-fmu": "export_fmu",
    "export-plant-fmu": "export_plant_fmu",
    "export-system": "export_system",
    "sysid": "sysid",
    "calibrate-arm": "calibrate_arm",
    "scene-check": "scene_check",
    "run": "run",
    "plot": "plot",
    "sweep": "sweep",
    "study": "study",
    "reproduce": "reproduce",
    "bench": "bench",
}


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is so that it cleans up as for Ctrl-C."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated(signum)


@contextmanager
def signals_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` while the context lasts.

    Every clean-up written for Ctrl-C (the temporary table, the extracted FMU, the sweep's
    workers) then runs for them too. Only the main thread can install handlers; elsewhere
    this does nothing.
    """
    wanted = [s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)) if s]
    try:
        old = {s: signal.signal(s, _raise_terminated) for s in wanted}
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _quiet_stdout() -> None:
    """After a broken pipe (``cosim design | head``): send what is left to /dev/null."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def package_version() -> str:
    """The installed version of the project, from its distribution metadata.

    Returns
    -------
    str
        ``importlib.metadata.version("contour-cosim")``, or ``"unknown"`` when the sources are run
        without being installed.
    """
    try:
        return version(DISTRIBUTION)
    except PackageNotFoundError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every sub-command whose module exists."""
    parser = argparse.ArgumentParser(
        prog="cosim",
        description="Preview force control for robot contour following: design, FMU export, "
        "pybullet co-simulation.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}",
                        help="print the package version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        try:
            mod = importlib.import_module(f"cosim.commands.{module}")
        except ModuleNotFoundError as exc:
            if exc.name == f"cosim.commands.{module}":
                continue  # sub-command not built yet
            raise
        mod.add_parser(sub, name)
    return parser


#: the commands that run co-simulations (they say so when a compiled fast path is missing)
_SIMULATING = frozenset({"run", "sweep", "reproduce", "study", "bench", "sysid", "calibrate-arm"})


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 on success)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        from cosim.blas_threads import one_blas_thread
        from cosim.native_status import warn_if_missing

        if args.command in _SIMULATING:
            warn_if_missing()
        with signals_as_interrupt(), one_blas_thread():
            status = int(args.func(args) or 0)
            sys.stdout.flush()  # a broken pipe shows here, not at the interpreter's exit
            return status
    except CosimError as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (``| head``): stop quietly, as a shell tool does
        _quiet_stdout()
        return 128 + getattr(signal, "SIGPIPE", 13)
    except Terminated as exc:
        print(f"cosim {args.command}: terminated by {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print(f"cosim {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, not bad input: one line unless asked for the traceback
        if os.environ.get("COSIM_DEBUG"):
            raise
        print(f"cosim {args.command}: internal error: {type(exc).__name__}: {exc} "
              "(set COSIM_DEBUG=1 for the traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
