"""What the master needs of a world, and the design-model world.

A *world* is the robot, tool, workpiece and sensors the master steps one controller sample
at a time. :class:`bullet_world.BulletWorld` is the pybullet PUMA 560; :class:`ModelWorld`
here is the design model itself — each Cartesian axis of the arm is exactly A(z) of the
design (eq. 17) and the contact is an ideal spring Kt — so that a run in it shows what the
design predicts, free of any physics-engine effect. Both share one interface.

Two interfaces, kept apart: :class:`World` is what the robot side of the loop may use — its
commands, its sensors and the *nominal* contour it was programmed with (in these worlds the
workpiece sits exactly where planned, so the nominal contour is the workpiece's edge);
:class:`GroundTruth` is what only an observer may read (the true contact force and the
workpiece), see :class:`cosim.observers.TruthProbe`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from bullet_scene.ray_fan import ray_fan
from bullet_scene.tool_geometry import ROLLER_RADIUS
from bullet_scene.workpieces import Workpiece
from controllers.plant import ArmModel, observer_canonical

__all__ = ["GroundTruth", "ModelWorld", "World", "ray_edge_points"]


class World(Protocol):
    """Per-sample interface of a world (SI units, world x-y plane, forces on the tool)."""

    T: float
    #: the nominal contour (the robot's programme: start pose, end, progress along it)
    contour: Workpiece
    roller_radius: float

    def reset(self, tcp_xy: np.ndarray) -> None:
        """Put the tool at rest with its tcp at ``tcp_xy`` (m)."""

    def set_setpoint(self, xy: Sequence[float]) -> None:
        """The Cartesian position set-point ``(x, y)`` for the coming sample (m): two floats,
        a tuple from the robot side (not necessarily an array)."""

    def advance_sample(self) -> None:
        """Advance the world by one controller sample T."""

    def measured_force(self) -> np.ndarray:
        """Wrist-sensor force on the tool in the tool frame (x, y), N, with sensor noise."""

    def tcp_xy(self) -> np.ndarray:
        """Actual tcp position (x, y), m."""

    def preview(self, origin: np.ndarray, normal: np.ndarray, tangent: np.ndarray,
                spacing: float, Np: int) -> np.ndarray:
        """Edge points (Np + 1, 2) seen by the preview sensor at ``i * spacing`` ahead along
        ``tangent``, looking along ``-normal``, i = 0..Np (row 0: under the tool), m; NaN rows
        where the sensor sees no edge."""

    def close(self) -> None:
        """Release the world's resources."""


class GroundTruth(Protocol):
    """What the simulation knows and the robot does not: for observers only."""

    workpiece: Workpiece

    def true_force(self) -> np.ndarray:
        """Exact contact force on the tool (x, y), N, at the current state."""


def ray_edge_points(wp: Workpiece, origin: np.ndarray, normal: np.ndarray, tangent: np.ndarray,
                    spacing: float, Np: int, standoff: float = 0.05) -> np.ndarray:
    """Exact preview measurement: the edge points seen by rays ahead of the tool.

    Rays are cast along ``-normal`` (towards the workpiece) from
    ``origin + i * spacing * tangent + standoff * normal``, i = 0..Np (the fan of
    :func:`bullet_scene.ray_fan.ray_fan`), ``4 * standoff`` long; the result (Np + 1, 2)
    holds the points where they first cross the edge (m), NaN rows where a ray misses.
    """
    origins, _ = ray_fan(origin, normal, tangent, spacing, Np, standoff)
    lam = wp.ray_intersect(origins, np.broadcast_to(-normal, origins.shape), 4.0 * standoff)
    return origins - lam[:, None] * normal[None, :]


class ModelWorld:
    """The design model as a world: A(z) per axis, an ideal spring contact, exact preview.

    Parameters
    ----------
    workpiece : Workpiece
        In world coordinates.
    arm : ArmModel
        The arm's A(z) (position set-point in, position out, per axis).
    Kt : float
        Contact stiffness, N/m.
    noise : float
        Standard deviation of the force-sensor noise per axis, N.
    preview_noise : float
        Standard deviation of the preview-sensor noise, m.
    seed : int
        Seed of the noise generator.
    force_noise : callable, optional
        Factory ``rng -> ForceNoise`` of a wrist-sensor model (:mod:`bullet_scene.force_noise`)
        used instead of the white ``noise``.
    """

    def __init__(self, workpiece: Workpiece, arm: ArmModel, Kt: float, noise: float = 0.0,
                 preview_noise: float = 0.0, seed: int = 0, roller_radius: float = ROLLER_RADIUS,
                 force_noise=None) -> None:
        self.workpiece = workpiece
        self.contour = workpiece  # placed exactly as planned
        self.T = arm.T
        self.Kt = Kt
        self.roller_radius = roller_radius
        ss = observer_canonical(arm.num, arm.den, arm.T)
        self._Phi, self._G, self._H, self._J = ss.Phi, ss.Gamma, ss.H, ss.J
        self._x = np.zeros((2, ss.n))
        self._sp = np.zeros(2)
        self._origin = np.zeros(2)
        self._rng = np.random.default_rng(seed)
        self._noise = noise
        self._preview_noise = preview_noise
        self._force = np.zeros(2)
        self._meas = np.zeros(2)
        # a wrist-sensor model (factory rng -> ForceNoise) replaces the white noise; its own
        # stream, so the preview noise draws stay where they were
        self._sensor = None if force_noise is None else force_noise(
            np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0]))
        self._sensor_started = False

    def reset(self, tcp_xy: np.ndarray) -> None:
        # A(z) acts on position changes from the rest position (as identified, footnote 1)
        self._sensor_started = False
        self._origin = np.asarray(tcp_xy, float).copy()
        self._x[:] = 0.0
        self._sp = self._origin.copy()
        self._update()

    def set_setpoint(self, xy: Sequence[float]) -> None:
        self._sp = np.asarray(xy, float).copy()

    def advance_sample(self) -> None:
        self._x = self._x @ self._Phi.T + np.outer(self._sp - self._origin, self._G)
        self._update()

    def _pos(self) -> np.ndarray:
        return self._origin + self._x @ self._H + self._J * (self._sp - self._origin)

    def _update(self) -> None:
        q = self.workpiece.query(self._pos()[None, :])
        pen = self.roller_radius - q.distance[0]
        self._force = self.Kt * max(pen, 0.0) * q.normal[0]
        if self._sensor is not None:
            self._meas = (self._sensor.step(self._force) if self._sensor_started
                          else self._sensor.reset(self._force))
            self._sensor_started = True
        else:
            self._meas = self._force + self._noise * self._rng.standard_normal(2)

    def measured_force(self) -> np.ndarray:
        return self._meas

    def true_force(self) -> np.ndarray:
        return self._force

    def tcp_xy(self) -> np.ndarray:
        return self._pos()

    def preview(self, origin: np.ndarray, normal: np.ndarray, tangent: np.ndarray,
                spacing: float, Np: int) -> np.ndarray:
        pts = ray_edge_points(self.workpiece, origin, normal, tangent, spacing, Np)
        if self._preview_noise:
            pts = pts + self._preview_noise * np.outer(self._rng.standard_normal(Np + 1), normal)
        return pts

    def close(self) -> None:
        pass
