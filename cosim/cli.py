"""The ``cosim`` command line: one sub-command per module in :mod:`cosim.commands`."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Iterator, Sequence

from controllers.errors import CosimError

__all__ = ["main"]

#: sub-command name -> module in cosim.commands holding its ``add_parser``
COMMANDS: dict[str, str] = {
    "design": "design",
    "export-fmu": "export_fmu",
    "sysid": "sysid",
    "scene-check": "scene_check",
    "run": "run",
    "sweep": "sweep",
    "reproduce": "reproduce",
    "bench": "bench",
}


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every sub-command whose module exists."""
    parser = argparse.ArgumentParser(
        prog="cosim",
        description="Preview force control for robot contour following: design, FMU export, "
        "pybullet co-simulation.",
    )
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


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """One BLAS thread while a command runs, unless the user chose a count in the environment.

    The project's matrices are tiny; OpenBLAS's idle worker threads spin after each call and
    take a core from the run (or from the other runs of a sweep) for nothing.
    """
    from cosim.sweep import BLAS_THREAD_VARS

    if any(v in os.environ for v in BLAS_THREAD_VARS):
        yield
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 on success)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        with _one_blas_thread():
            return int(args.func(args) or 0)
    except CosimError as exc:
        print(f"cosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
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
