"""The robot side of Fig. 2: everything of the loop except the force controller, as one object.

:class:`RobotSide` holds the world (arm, tool, sensors, workpiece), the normal and tangent
estimation (:mod:`cosim.normal_estimator`), the previewed force errors (eq. 3,
:mod:`cosim.preview_estimator`), the tangential motion, the Tustin set-point integration of
eq. (1a) and the phases with their end reasons (:mod:`cosim.phases`). A controller — our FMU
through :func:`cosim.master.run_loop`, or any other master's — closes the loop through three
calls per sample k (t_k = k T):

1. ``reading = robot.sense()`` reads the wrist force f(k) and the tcp, updates the normal
   estimate n and the tangent t (n rotated by +90°), advances the phase, and computes the
   controller's inputs: ``reading.f_n`` = |f| (N) and ``reading.preview`` = p(k+1) … p(k+Np)
   (N, eq. 3). ``reading.start_controller`` is True on the sample contact is made (initialise
   the controller then); ``reading.phase`` is APPROACH, SETTLE or FOLLOW.
2. ``robot.command(v_n)`` takes the controller's normal velocity v_n (m/s, + towards the
   workpiece; direct feedthrough: computed from this sample's f_n) — ignored in the approach,
   where the robot moves at ``approach_speed`` along the expected normal on its own — forms
   v(k) = -v_n n + v_t t and integrates x_sp(k) = x_sp(k-1) + T/2 (v(k) + v(k-1)).
   ``robot.sample(e, u)`` then gives the sample's record (:class:`cosim.sample.Sample`,
   robot fields; the ground truth is the observers' business).
3. unless ``robot.ended``: the controller commits its sample, then ``robot.advance()`` hands
   x_sp(k) to the robot controller and advances the world by T (False when the robot faulted).

``robot.ended``, ``robot.end_reason`` and ``robot.completed`` tell how the run ended: no
contact, lost contact, force limit, diverging controller, a robot fault, the end of the
contour or the duration. The robot side reads only what a robot can know: its sensors, its
encoders (the tcp) and its programme (the nominal contour ``world.contour``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from controllers.errors import CosimError
from cosim.config import RunConfig
from cosim.faults import WORLD_FAULTS, FaultGuard, world_fault
from cosim.normal_estimator import NormalEstimator, normal_estimator_for
from cosim.observers import EdgeQueries
from cosim.phases import APPROACH, FOLLOW, SAFETY, PhaseLimits, PhaseMachine
from cosim.preview_estimator import PreviewEstimator
from cosim.sample import Sample
from cosim.world import World

__all__ = ["V_DIVERGED", "Reading", "RobotSide"]

#: largest |v_n| before the controller counts as diverged, m/s
V_DIVERGED = 1.0

_NAN = math.nan


class Reading(NamedTuple):
    """What :meth:`RobotSide.sense` hands the controller for one sample."""

    t: float  #: time of the sample, s
    f_n: float  #: measured normal force |f|, N
    preview: list[float]  #: p(k+1) … p(k+Np), N (zeros when Np = 0 … none)
    phase: int  #: APPROACH, SETTLE or FOLLOW
    start_controller: bool  #: contact was made on this sample: initialise the controller at t


class RobotSide:
    """The robot, its sensors and its motion generation for one run (see the module docstring).

    Parameters
    ----------
    config : RunConfig
        The run (speeds, phases, limits, estimators).
    world : World
        The world the robot lives in; only its robot-side interface is used.
    stop_check : callable, optional
        ``stop_check(k)``: an outside reason to stop the follow phase at sample k (the truth
        probe's force band), or None.
    normal_estimator : NormalEstimator, optional
        Default: :func:`cosim.normal_estimator.normal_estimator_for` the config (its time
        constant is then :attr:`normal_tau`, s).
    preview_estimator : callable, optional
        Factory ``(radius, Kt, noise=...)`` of the preview estimator (default
        :class:`PreviewEstimator`).
    progress : EdgeQueries, optional
        Closest-point queries on ``world.contour`` (shared with the truth probe).
    """

    def __init__(self, config: RunConfig, world: World, *,
                 stop_check: Callable[[int], str | None] | None = None,
                 normal_estimator: NormalEstimator | None = None,
                 preview_estimator: Callable[..., PreviewEstimator] | None = None,
                 progress: EdgeQueries | None = None) -> None:
        self.config, self.world, self.stop_check = config, world, stop_check
        self.T, self.Np, self.r = config.T, config.Np, world.roller_radius
        contour = world.contour
        s_stop = contour.landmarks.get("end", contour.length) - config.end_margin
        if config.stop_s is not None:
            s_stop = min(s_stop, config.stop_s)
        if config.start_s >= s_stop:
            raise CosimError(f"the contour is too short: following would start at s = "
                             f"{config.start_s} m and stop at s = {s_stop:.4f} m")
        self.phases = PhaseMachine(PhaseLimits.from_config(config, s_stop))
        self.progress = progress if progress is not None else EdgeQueries(contour)
        if normal_estimator is None:
            normal_estimator, self.normal_tau = normal_estimator_for(config, contour, s_stop, self.r)
        else:
            self.normal_tau = math.nan
        self.normal = normal_estimator
        make_preview = preview_estimator if preview_estimator is not None else PreviewEstimator
        self.preview_estimator = make_preview(self.r, config.Kt, noise=config.preview_noise)
        self._faults = FaultGuard(self.phases, WORLD_FAULTS, world_fault)
        # the preview sensor whose fan the estimator casts in its own compiled call (the same
        # pybullet call and numbers as world.preview, then update, without arrays between
        # them), where the world offers it for its own preview and the estimator can; else None
        fan = getattr(world, "preview_fan", None)
        ready = self.Np > 0 and getattr(self.preview_estimator, "fan_ready", False)
        self._fan = fan(world.preview) if fan is not None and ready else None
        self._zeros = [0.0] * self.Np
        self.n0 = contour.normal_at(config.start_s)
        self.start = contour.point_at(config.start_s) + self.n0 * (self.r + config.approach_gap)

    # ------------------------------------------------------------------ state
    @property
    def ended(self) -> bool:
        """Whether the current sample is the run's last."""
        return self.phases.ended

    @property
    def end_reason(self) -> str:
        """Why the run ended ("" while it runs)."""
        return self.phases.end_reason

    @property
    def completed(self) -> bool:
        """Whether the run ended because its task was done (end of contour, duration)."""
        return self.phases.completed

    # ------------------------------------------------------------------ per sample
    def reset(self) -> None:
        """Put the tool at rest at the approach start, ``approach_gap`` off the nominal contour."""
        self.world.reset(self.start)
        # the set-point and the velocity command in plain floats (the same arithmetic as on
        # 2-vectors, without numpy's per-call cost)
        self.spx, self.spy = float(self.start[0]), float(self.start[1])
        self.vpx = self.vpy = 0.0
        self.n_hat = self.n0.copy()
        self.v_n = self.v_t = 0.0

    def sense(self) -> Reading:
        """Read the sensors, update the normal and the phase, compute f_n and p(k+1..k+Np)."""
        ph, world, config = self.phases, self.world, self.config
        t = 0.0 + ph.k * self.T
        f = self.f = world.measured_force()
        tcp = self.tcp = world.tcp_xy()
        fmag = self.f_n = math.hypot(f[0], f[1])
        # the normal from the force (Fig. 2); in free space the reading is noise, so the
        # expected normal is kept until contact
        if ph.phase != APPROACH and fmag > 0.5 * config.contact_threshold:
            n = self.normal.update(f, tcp)
            if n is not None:
                self.n_hat = n
        n_hat = self.n_hat
        s = float(self.progress.at(tcp).arc_length)
        start = ph.update(fmag, s, self.stop_check)
        self.v_t = v_t = config.speed if ph.phase == FOLLOW else 0.0
        if self.Np:
            spacing = v_t * self.T
            nx, ny = float(n_hat[0]), float(n_hat[1])
            # when the ray under the tool sees no edge, the contact point from the force stands
            # in: tcp - a n_hat (in plain floats: the same arithmetic as on the 2-vectors)
            a = self.r - min(fmag / config.Kt, self.r)
            cx, cy = float(tcp[0]), float(tcp[1])
            if self._fan is not None:
                preview = self.preview_estimator.update_fan(self._fan, cx, cy, nx, ny, spacing,
                                                            self.Np, cx - a * nx, cy - a * ny)
            else:
                t_hat = np.array([-ny, nx])
                hits = world.preview(tcp, n_hat, t_hat, spacing, self.Np)
                contact = np.array([cx - a * nx, cy - a * ny])
                preview = self.preview_estimator.update(tcp, t_hat, spacing, hits,
                                                        contact).tolist()
        else:
            preview = self._zeros
        self.preview = preview
        self.t = t
        return Reading(t, fmag, preview, ph.phase, start)

    def stand_in_outputs(self) -> tuple[float, float, float]:
        """``(v_n, e, u)`` recorded while the controller is not running (the approach): the
        approach speed, the force error and the approach speed's force rate Kt v."""
        a = self.config.approach_speed
        return a, self.f_n - self.config.f_d, a * self.config.Kt

    def command(self, v_n: float, v_t: float | None = None) -> None:
        """The controller's normal velocity v_n (m/s): velocity and set-point of this sample (eq. 1a).

        ``v_t`` overrides the planned tangential speed (m/s; the preview spacing of this
        sample was computed with the planned one). Ignored in the approach.
        """
        ph = self.phases
        if v_t is not None and ph.phase == FOLLOW:
            self.v_t = v_t
        self.v_n = v_n
        if ph.phase == APPROACH:
            a = self.config.approach_speed
            vx, vy = a * -float(self.n0[0]), a * -float(self.n0[1])
        else:
            if not (math.isfinite(v_n) and abs(v_n) < V_DIVERGED):
                ph.end(f"controller diverged (v_n = {v_n:.3g} m/s)", SAFETY)
            nx, ny = float(self.n_hat[0]), float(self.n_hat[1])
            v_t = self.v_t
            vx, vy = -v_n * nx + v_t * -ny, -v_n * ny + v_t * nx  # -v_n n + v_t t, t = (-ny, nx)
        if ph.end_reason:  # ended
            vx = vy = 0.0
        T = self.T
        self.spx, self.spy = self.spx + 0.5 * T * (vx + self.vpx), self.spy + 0.5 * T * (vy + self.vpy)
        self.vpx, self.vpy = vx, vy

    def sample(self, e: float, u: float) -> Sample:
        """The record of this sample: the robot's fields, with the controller's e (N) and u (N/s)."""
        # the 2-vectors' elements as plain floats (the same numbers as their numpy scalars), and
        # the fields in Sample's order: a positional call is a third of a keyword call's cost;
        # the truth fields (nan) are the truth probe's (tests/test_record_paths.py pins the order)
        (tx, ty), (fx, fy), (nx, ny) = self.tcp.tolist(), self.f.tolist(), self.n_hat.tolist()
        return Sample(
            self.t, self.phases.label, tx, ty,  # time_s, phase, tcp_x_m, tcp_y_m
            self.spx, self.spy,  # setpoint_x_m, setpoint_y_m
            fx, fy, self.f_n, e,  # force_meas_x_N, _y_N, force_meas_normal_N, force_error_N
            _NAN, _NAN, _NAN,  # force_true_N, force_true_x_N, force_true_y_N
            nx, ny, _NAN, _NAN, _NAN,  # normal_est_x, _y, normal_true_x, _y, normal_error_rad
            self.v_n, self.v_t, self.vpx, self.vpy, u,  # v_n/v_t/v_x/v_y_cmd_m_per_s, u_N_per_s
            _NAN, _NAN, _NAN,  # edge_arc_length_m, edge_distance_m, tracking_error_m
            self.preview)

    def advance(self) -> bool:
        """Hand x_sp(k) to the robot controller and advance the world by T; False on a robot fault
        (the fault is then the end reason)."""
        world = self.world
        with self._faults:
            world.set_setpoint((self.spx, self.spy))  # two floats: no array to build per sample
            world.advance_sample()
        if self.phases.end_reason:  # ended
            return False
        self.phases.tick()
        return True
