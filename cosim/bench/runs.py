"""Building blocks: a run's parts built and closed, a timed run, a world that logs set-points."""

from __future__ import annotations

import contextlib
import gc
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from cosim.config import RunConfig

__all__ = ["SetpointLog", "TimedRun", "built", "timed_run"]


@contextlib.contextmanager
def built(config: RunConfig, pybullet: Any = None,
          wrap_part: Callable[[str, Any], Any] | None = None
          ) -> Iterator[tuple[Any, Any, Any, float]]:
    """``(pair, world, slave, setup_s)`` for a run, closed afterwards; ``pybullet`` and
    ``wrap_part`` are the scene's hooks (see :class:`~bullet_scene.scene.Scene`)."""
    from cosim.fmu_slave import ControllerSlave
    from cosim.runner import design_for, fmu_for, make_world

    t0 = time.perf_counter()
    pair = design_for(config)
    slave = ControllerSlave(fmu_for(config, pair))
    world = make_world(config, pair.arm, pybullet=pybullet, wrap_part=wrap_part)
    setup = time.perf_counter() - t0
    try:
        yield pair, world, slave, setup
    finally:
        world.close()
        slave.terminate()


class TimedRun(NamedTuple):
    """One timed ``run_loop``."""

    wall: float  #: wall time, s
    samples: int
    setup: float  #: set-up wall time (design, FMU, world), s
    tcp: np.ndarray  #: the final tcp, m
    cpu: float  #: CPU time, s


def timed_run(config: RunConfig, record: bool = True) -> TimedRun:
    """Wall time of ``run_loop`` with the table streamed to a CSV file (``record``)."""
    from cosim.master import run_loop
    from cosim.table import AtomicCsvWriter, columns_for

    with built(config) as (_pair, world, slave, setup), tempfile.TemporaryDirectory() as tmp:
        writer = AtomicCsvWriter(Path(tmp) / "run.csv", columns_for(config.Np)) if record else None
        gc.collect()
        c0, t0 = time.process_time(), time.perf_counter()
        result = run_loop(config, world, slave, writer.write if writer else None)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if writer is not None:
            writer.abort()
        return TimedRun(wall, result.samples, setup, np.array(world.tcp_xy(), float), cpu)


class SetpointLog:
    """A world decorator that logs the start position and every Cartesian set-point sent."""

    def __init__(self, world: Any) -> None:
        self._world = world
        self.start: np.ndarray | None = None
        self.setpoints: list[np.ndarray] = []

    def reset(self, xy: np.ndarray) -> None:
        """Log the start, then reset the world."""
        self.start = np.array(xy, float)
        self._world.reset(xy)

    def set_setpoint(self, xy: Sequence[float]) -> None:
        """Log the set-point, then send it."""
        self.setpoints.append(np.array(xy, float))
        self._world.set_setpoint(xy)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)
