"""The one place where a failure during a run becomes the run's end reason.

A run that stops early is a result, never a crash: a robot fault (the inverse kinematics out
of reach, a set-point the scene refuses, a physics step that fails) or an FMU call that fails
mid-run (fmpy raises :class:`fmpy.fmi1.FMICallException` on an error status) ends the run
with the reason recorded, and the table up to that sample is written. Anything else (a bug)
still propagates.
"""

from __future__ import annotations

from collections.abc import Callable
from types import TracebackType
from typing import Protocol

from fmpy.fmi1 import FMICallException

from controllers.errors import CosimError
from cosim.phases import FAULT

__all__ = ["FMU_FAULTS", "WORLD_FAULTS", "FaultGuard", "fmu_fault", "world_fault"]

#: what a world raises when the robot cannot do what it was told
WORLD_FAULTS: tuple[type[BaseException], ...] = (CosimError,)
#: what an FMU call raises when the FMU returns an error status (or refuses a state)
FMU_FAULTS: tuple[type[BaseException], ...] = (FMICallException, CosimError)


def world_fault(exc: BaseException) -> str:
    """The end reason of a robot (world) fault."""
    return f"robot fault: {exc}"


def fmu_fault(exc: BaseException) -> str:
    """The end reason of a failed FMU call (fmpy's message names the FMI function)."""
    return f"FMU fault: {exc}"


class _Ends(Protocol):
    def end(self, reason: str, kind: str) -> None: ...


class FaultGuard:
    """``with guard:`` around world or FMU calls: a fault ends the run (``ends.end``) instead of
    propagating; check ``ends`` afterwards. Reusable, and cheap enough to wrap every sample;
    ``try: ... except guard.faults as exc: guard.record(exc)`` is the same catch without the
    two method calls of ``with``.

    Parameters
    ----------
    ends : object with ``end(reason, kind)``
        Where the end reason goes (:class:`cosim.phases.PhaseMachine`).
    faults : tuple of exception types
        :data:`WORLD_FAULTS` or :data:`FMU_FAULTS`.
    describe : callable
        :func:`world_fault` or :func:`fmu_fault`.
    """

    __slots__ = ("describe", "ends", "faults")

    def __init__(self, ends: _Ends, faults: tuple[type[BaseException], ...],
                 describe: Callable[[BaseException], str]) -> None:
        self.ends, self.faults, self.describe = ends, faults, describe

    def __enter__(self) -> FaultGuard:
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> bool:
        if ev is not None and isinstance(ev, self.faults):
            self.record(ev)
            return True
        return False

    def record(self, exc: BaseException) -> None:
        """End the run with the reason of ``exc``, one of :attr:`faults` (what ``with guard:``
        does when it catches one; for a hot loop's ``except guard.faults as exc:``)."""
        self.ends.end(self.describe(exc), FAULT)
