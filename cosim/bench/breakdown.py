"""The breakdown: the full run again with a timer around each part, µs per sample.

Every timer goes in through a hook, nothing is patched or swapped: the physics through a
:class:`~cosim.bench.pybullet_proxy.TimedPybullet` the scene calls (its ``pybullet=``), the
scene's sub-step runner as a :class:`~cosim.bench.timers.Timed` decorator the scene builds
itself with (its ``wrap_part=``; the arm's controller and the contact are left unwrapped, so
the run steps through the compiled loop, as the clean run does), the world (its set-point:
the arm controller's IK and reference shaping) and the FMU as decorators handed to the loop,
the preview estimator and the table's observer through :func:`cosim.master.run_loop`'s
factories.

``substeps`` is the compiled sub-step loop less the ``stepSimulation`` calls in it (timed
inside it, ``physics``): the servo's torque law, the contact law and their pybullet reads and
writes (``getJointStates``, ``setJointMotorControlArray``, ``getLinkState``,
``applyExternalForce``). ``contact`` is fused into it and stays 0.0 (the key is kept); the
whole compiled loop, pybullet included, is ``physics + substeps``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from cosim.bench.pybullet_proxy import TimedPybullet
from cosim.bench.runs import built
from cosim.bench.timers import Timed, Timers
from cosim.config import RunConfig

__all__ = ["breakdown"]

_WORLD = {"measured_force": "force_sensing", "true_force": "force_sensing",
          "tcp_xy": "force_sensing", "preview": "preview_sensing",
          "set_setpoint": "inverse_kinematics"}
_FMU = dict.fromkeys(("exchange", "set_inputs", "outputs", "do_step", "start"), "fmu")
#: the scene's parts (its ``wrap_part`` hook) and their timed methods: only the sub-step
#: runner (a timed controller or contact would run the Python loop, not the compiled one)
_SCENE_PARTS = {"substeps": {"run": "substeps"}}
#: timers that run inside another's measurement: {inner part: outer part}
_NESTED = {"physics": "substeps"}


def breakdown(config: RunConfig, clean_wall: float) -> tuple[dict[str, float], int]:
    """µs per sample by part, scaled to the clean run; ``master`` is what lies between the parts."""
    from cosim.master import run_loop
    from cosim.observers import TableObserver
    from cosim.preview_estimator import PreviewEstimator
    from cosim.table import AtomicCsvWriter, columns_for

    timers = Timers()

    def estimator(radius: float, Kt: float, **kw: Any) -> Any:
        return Timed(PreviewEstimator(radius, Kt, **kw), timers, {"update": "preview_sensing"})

    def table(write: Any) -> Any:
        return Timed(TableObserver(write), timers, {"observe": "recording"})

    def part(name: str, obj: Any) -> Any:
        return Timed(obj, timers, _SCENE_PARTS[name]) if name in _SCENE_PARTS else obj

    pb = TimedPybullet(timers, {"stepSimulation": "physics"})
    with built(config, pybullet=pb, wrap_part=part) as (_pair, world, slave, _), \
            tempfile.TemporaryDirectory() as tmp:
        writer = AtomicCsvWriter(Path(tmp) / "run.csv", columns_for(config.Np))
        t0 = time.perf_counter()
        result = run_loop(config, Timed(world, timers, _WORLD), Timed(slave, timers, _FMU),
                          writer.write, preview_estimator=estimator, table_observer=table)
        instrumented = time.perf_counter() - t0
        writer.abort()
    return _scaled(timers, instrumented, clean_wall, result.samples), result.samples


def _scaled(timers: Timers, instrumented: float, clean_wall: float, n: int) -> dict[str, float]:
    # each part less what its timer added inside the measurement; the master's own work is
    # what the clean (untimed) run spent beyond the parts (clamped at 0 on a noisy machine)
    inner, total = Timers.overheads()
    t = dict(timers.t)
    for part, outer in _NESTED.items():
        # the outer part's measurement holds the inner's calls, timers and all
        t[outer] -= t[part] + timers.n[part] * (total - inner)
    out = {k: max(0.0, v - timers.n[k] * inner) for k, v in t.items()}
    # what lies between the parts, less the timers' own cost outside their measurements
    outside = (total - inner) * sum(n for k, n in timers.n.items() if k not in _NESTED)
    out["master"] = max(0.0, instrumented - outside - sum(v for k, v in out.items() if k != "master"))
    # the timers slow the whole run down (the parts and what lies between them alike): scale
    # the instrumented figures to the clean run, so that the parts add up to its time
    scale = clean_wall / sum(out.values())
    return {k: round(v * scale / n * 1e6, 2) for k, v in out.items()}
