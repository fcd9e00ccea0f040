"""The co-simulation master: the controller FMU (through fmpy) and the robot side, one sample at a time.

Per sample k (t_k = k T, from the integer counter k), Gauss-Seidel with direct feedthrough:

1. the robot side senses (:meth:`cosim.robot_side.RobotSide.sense`): the wrist force f(k), the
   normal n = f/|f| and tangent t (Fig. 2), the phase, and the controller's inputs f_n = |f|
   and p(k+i), i = 1..Np (eq. 3);
2. the FMU gets f_n and the previews and gives v_n (direct feedthrough);
3. the robot side forms v(k) = -v_n n + v_t t and integrates the set-point with the Tustin rule
   of eq. (1a), x_sp(k) = x_sp(k-1) + T/2 (v(k) + v(k-1));
4. the truth probe reads the ground truth of the sample (:class:`cosim.observers.TruthProbe`);
5. the FMU commits the sample (doStep(t_k, T)) and the robot side advances the world to t_{k+1};
6. the observers see the sample (the metrics, the table): a fault in step 5 marks it the last
   (``stopped``), as any other end does.

The phases (approach, settle, follow) and the end reasons are :mod:`cosim.phases`'; a robot
or FMU fault ends the run with the reason recorded (:mod:`cosim.faults`), like any other end.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from cosim.config import RunConfig
from cosim.faults import FMU_FAULTS, FaultGuard, fmu_fault
from cosim.fmu_slave import ControllerSlave
from cosim.metrics import FollowMetrics
from cosim.normal_estimator import NormalEstimator
from cosim.observers import EdgeQueries, MetricsObserver, Observer, TableObserver, TruthProbe
from cosim.phases import APPROACH, STOPPED
from cosim.preview_estimator import PreviewEstimator
from cosim.robot_side import RobotSide
from cosim.study_lookahead import preview_estimator_for
from cosim.world import GroundTruth, World

__all__ = ["RunResult", "run_loop"]

_NAN = float("nan")


@dataclass
class RunResult:
    """What a run ended with."""

    end_reason: str
    completed: bool
    samples: int
    summary: dict[str, Any]


def run_loop(config: RunConfig, world: World, slave: ControllerSlave,
             write: Callable[[str], None] | None = None, *,
             preview_estimator: Callable[..., PreviewEstimator] | None = None,
             normal_estimator: NormalEstimator | None = None,
             table_observer: Callable[[Callable[[str], None]], Observer] = TableObserver,
             observers: Sequence[Observer] = ()) -> RunResult:
    """Run the phases of one co-simulation; stream one table row per sample to ``write``.

    ``world`` must also offer its :class:`~cosim.world.GroundTruth` (the truth probe reads it;
    the robot side does not). The FMU must fit the configuration
    (:func:`cosim.fmu_slave.check_compatible`, which :func:`cosim.runner.execute` calls).

    The hooks (defaults: what ``cosim run`` uses; the benchmark passes timed or free
    stand-ins): ``preview_estimator`` and ``normal_estimator`` go to
    :class:`~cosim.robot_side.RobotSide`; ``table_observer(write)`` makes the table's observer;
    ``observers`` see every sample after the metrics and the table.
    """
    truth: GroundTruth = world  # type: ignore[assignment]
    edges = EdgeQueries(truth.workpiece)
    robot = RobotSide(config, world, progress=edges if world.contour is truth.workpiece else None,
                      preview_estimator=(preview_estimator if preview_estimator is not None
                                         else preview_estimator_for(config)),
                      normal_estimator=normal_estimator)
    probe = TruthProbe(truth, edges, world.roller_radius - config.f_d / config.Kt)
    if config.stop_outside_band:
        robot.stop_check = probe.band_check
    metrics = FollowMetrics(f_d=config.f_d, T=config.T)
    watching: list[Observer] = [MetricsObserver(metrics)]
    if write is not None:
        watching.append(table_observer(write))
    watching.extend(observers)
    _drive(robot, slave, probe, watching)
    k = robot.phases.k
    summary = metrics.summary()
    summary.update({"end_reason": robot.end_reason, "completed": robot.completed,
                    "ended_early": not robot.completed, "samples": k + 1})
    if config.normal_estimator_kind == "balanced":
        summary["normal_tau_s"] = robot.normal_tau
    return RunResult(robot.end_reason, robot.completed, k + 1, summary)


def _drive(robot: RobotSide, slave: ControllerSlave, probe: TruthProbe,
           observers: list[Observer]) -> None:
    """The sample loop: robot side and FMU in turn until the run ends.

    The FMU's calls are guarded by ``try``/``except fmu_faults.faults`` (the guard records the
    end reason) rather than ``with fmu_faults:``: the same catch, without two method calls per
    guarded block in the hot loop.
    """
    T = robot.T
    fmu_faults = FaultGuard(robot.phases, FMU_FAULTS, fmu_fault)
    exchange, do_step = slave.exchange, slave.do_step
    sends_preview = slave.Np > 0
    phases = robot.phases
    robot.reset()
    while True:
        reading = robot.sense()
        controlled = reading.phase != APPROACH
        if controlled:
            v_n = e = u = _NAN
            try:
                if reading.start_controller:
                    slave.start(reading.t)
                v_n, e, u = exchange(reading.f_n, reading.preview if sends_preview else None)
            except fmu_faults.faults as exc:
                fmu_faults.record(exc)
        else:
            v_n, e, u = robot.stand_in_outputs()
        robot.command(v_n)
        sample = robot.sample(e, u)
        probe.fill(sample, phases.k, robot.tcp, robot.n_hat)  # the truth before the world moves on
        if not phases.end_reason:
            # commit: the FMU's doStep(t_k, T), then the robot side advances the world
            if controlled:
                try:
                    do_step(reading.t, T)
                except fmu_faults.faults as exc:
                    fmu_faults.record(exc)
            if not phases.end_reason:
                robot.advance()
            if phases.end_reason:  # a fault while committing: this sample is the last
                sample.phase = STOPPED
        for obs in observers:
            obs.observe(sample, phases)
        if phases.end_reason:  # (robot.ended, without the property's cost in the hot loop)
            return
