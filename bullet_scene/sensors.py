"""The scene's sensors: the wrist force/torque sensor and the look-ahead (preview) edge sensor.

Force sensor
------------
pybullet's ``enableJointForceTorqueSensor`` on the fixed joint ``ft_sensor`` (``link_6`` →
``sensor``) reports, after each physics step, the wrench the parent applies to the child, in the
joint frame (moments about the child's centre of mass), including the weight and inertia of
everything outboard of the sensor. :class:`WristForceSensor` rotates it to the world axes, which
are the axes of the paper's tool frame {T} (approach 2: the tool orientation is fixed in the
world), subtracts the reading taken at rest in free space (tare: removes the tool weight) and
flips the sign, so that :meth:`WristForceSensor.read` returns **the force the workpiece exerts
on the tool** — pointing from the edge toward the tool, ``f = K_t d n`` in steady state — plus
seeded Gaussian noise. In steady state (tool at rest) this equals the contact force exactly;
while the tool accelerates it also contains the tool's inertia force ``-m a``, as a real wrist
sensor would.

Preview sensor
--------------
The paper's preview sensor (a potentiometer running ahead of the tool) measures the edge
position ahead. :class:`PreviewSensor` casts ``Np + 1`` horizontal rays with ``rayTestBatch``
across the edge at the points ``q_i = p + i·Δ·t`` (``i = 0..Np``, ``p`` the roller centre,
``t`` the current tangent, ``Δ = v T`` the distance travelled in one sample), each from
``q_i + H n`` toward ``q_i - H n`` (``n`` the current outward normal). The rays test only the
workpiece's collision group (``collisionFilterMask``) and a hit on any other body is discarded,
so the robot can never be hit. With ``e_i`` the edge position along ``n`` relative to ``q_i``,
the reading is

    offsets[i-1] = e_i - e_0,   i = 1..Np

the deviation of the edge ahead from where it would be if the contour continued straight from
the edge under the tool now (zero on an aligned straight edge; **positive when the edge ahead
comes toward the tool**, i.e. when it would raise the contact force by ``K_t·offset``). The
optional seeded noise is on each ray's range reading ``e_i`` (``i = 0..Np``, std ``noise_std``
per ray), so the hit points carry it and the offsets carry ``noise_std·√2``.
:func:`exact_preview` computes the same quantities from the exact edge geometry (for tests and
cross-checks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bullet_scene.ray_fan import check_frame, ray_fan, ray_fan_floats
from bullet_scene.workpiece import Workpiece

try:  # the fan and the hit processing in C (optional at build time; the same numbers)
    from bullet_scene._native.rays import preview_rays as _preview_rays
except ImportError:  # pragma: no cover - no C compiler at install time
    _preview_rays = None

__all__ = [
    "WORKPIECE_RAY_GROUP",
    "PreviewReading",
    "PreviewSensor",
    "WristForceSensor",
    "exact_preview",
    "preview_rays",
]

#: Collision filter group bit given to workpiece bodies; the preview rays test only this group.
WORKPIECE_RAY_GROUP: int = 1 << 6


@dataclass(frozen=True)
class PreviewReading:
    """One preview measurement.

    Attributes
    ----------
    offsets : numpy.ndarray
        Edge offsets ``e_i - e_0`` along the normal for ``i = 1..Np`` (m), noise included;
        ``nan`` where a ray found no edge.
    edge_now : float
        ``e_0``: edge position under the tool along the normal, relative to the roller centre
        (m; negative: the edge is on the material side, ``-e_0 = r - d``). ``nan`` if missed.
    hits : numpy.ndarray
        Hit points ``(Np + 1, 2)`` in the plane (m), ``nan`` rows for misses; row 0 is ``q_0``.
    """

    offsets: np.ndarray
    edge_now: float
    hits: np.ndarray


def preview_rays(
    position_xy, normal, tangent, spacing: float, n_points: int, half_length: float
) -> tuple[np.ndarray, np.ndarray]:
    """Ray starts and the look-ahead points of the preview sensor (:func:`~bullet_scene.ray_fan.
    ray_fan` with the standoff ``H = half_length``).

    Returns
    -------
    starts : numpy.ndarray
        ``q_i + H n`` for ``i = 0..Np``, shape ``(Np + 1, 2)``.
    points : numpy.ndarray
        ``q_i``, shape ``(Np + 1, 2)``.
    """
    return ray_fan(position_xy, normal, tangent, spacing, n_points, half_length)


def exact_preview(
    workpiece: Workpiece,
    position_xy,
    normal,
    tangent,
    spacing: float,
    n_points: int,
    half_length: float = 0.15,
) -> PreviewReading:
    """The preview reading computed from the exact edge geometry (no noise).

    Parameters are those of :meth:`PreviewSensor.measure`.
    """
    n = np.asarray(normal, dtype=float)[:2]
    t = np.asarray(tangent, dtype=float)[:2]
    check_frame(float(n[0]), float(n[1]), float(t[0]), float(t[1]), spacing, n_points)
    starts, q = preview_rays(position_xy, normal, tangent, spacing, n_points, half_length)
    lam = workpiece.ray_intersect(starts, np.broadcast_to(-n, starts.shape), 2 * half_length)
    e = half_length - lam
    hits = q + e[:, None] * n[None]
    return PreviewReading(e[1:] - e[0], float(e[0]), hits)


class PreviewSensor:
    """Look-ahead edge sensor by pybullet ray casts against the workpiece body only.

    Parameters
    ----------
    client : int
        pybullet physics client id.
    workpiece_body : int
        Body id of the workpiece (its collision group must include
        :data:`WORKPIECE_RAY_GROUP`).
    z : float
        Height of the rays (the edge's mid-plane, the tcp height), m.
    half_length : float
        ``H``: the rays run from ``H`` in front of the look-ahead point to ``H`` behind it along
        the normal (m); edges further than ``H`` from the straight continuation are missed.
    noise_std : float
        Standard deviation of Gaussian noise added to each ray's range reading, m (default 0):
        the hit points and ``edge_now`` carry it, the offsets ``√2`` times it.
    rng : numpy.random.Generator, optional
        Noise source (seeded by the caller); default ``numpy.random.default_rng(0)``.
    pybullet : module-like, optional
        The pybullet API the calls go through (default the ``pybullet`` module; see
        :class:`bullet_scene.robot.Robot`).
    """

    def __init__(
        self,
        client: int,
        workpiece_body: int,
        z: float,
        half_length: float = 0.15,
        noise_std: float = 0.0,
        rng: np.random.Generator | None = None,
        pybullet: Any = None,
    ) -> None:
        if pybullet is None:
            import pybullet
        self._pb = pybullet
        self.client = client
        self.body = workpiece_body
        self.z = float(z)
        self.half_length = float(half_length)
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(0) if rng is None else rng
        #: rays that hit a body other than the workpiece (always 0: the filter excludes them)
        self.foreign_hits = 0
        #: use the compiled fan and hit processing where it was built (the same numbers)
        self.native = _preview_rays is not None

    def measure(
        self, position_xy, normal, tangent, spacing: float, n_points: int
    ) -> PreviewReading:
        """Measure the edge ahead.

        Parameters
        ----------
        position_xy : sequence of float
            Roller centre ``(x, y)``, m.
        normal : sequence of float
            Current outward unit normal (edge → tool), e.g. ``f/|f|`` from the measured force.
        tangent : sequence of float
            Current unit tangent in the travel direction (``rot90(normal)`` in the paper).
        spacing : float
            Distance between look-ahead points: the distance travelled in one sample,
            ``v T`` (m).
        n_points : int
            Preview length ``Np`` (any number; tested up to 100).

        Returns
        -------
        PreviewReading
        """
        # plain floats: the same arithmetic as preview_rays, without numpy's per-call cost on
        # a handful of points (this runs every sample)
        px, py = float(position_xy[0]), float(position_xy[1])
        nx, ny = float(normal[0]), float(normal[1])
        tx, ty = float(tangent[0]), float(tangent[1])
        check_frame(nx, ny, tx, ty, spacing, n_points)
        if self.native:
            return self._measure_c(px, py, nx, ny, tx, ty, spacing, n_points)
        h = self.half_length
        h2 = 2.0 * h
        z = self.z
        starts_xy, qs = ray_fan_floats(px, py, nx, ny, tx, ty, spacing, n_points, h)
        starts = [[sx, sy, z] for sx, sy in starts_xy]
        ends = [[sx - h2 * nx, sy - h2 * ny, z] for sx, sy in starts_xy]
        res = self._pb.rayTestBatch(
            starts,
            ends,
            numThreads=1,
            collisionFilterMask=WORKPIECE_RAY_GROUP,
            physicsClientId=self.client,
        )
        body = self.body
        nan = math.nan
        e = []
        for r in res:
            if r[0] == body:
                e.append(h - h2 * r[2])
            else:
                if r[0] >= 0:
                    self.foreign_hits += 1
                e.append(nan)
        if self.noise_std > 0:
            # each ray's range reading is noisy: the hit points, the edge under the tool and
            # the offsets all carry it (the master reads the hit points)
            e = [ei + ni for ei, ni in zip(e, self.rng.normal(0.0, self.noise_std, n_points + 1).tolist(),
                                           strict=True)]
        hits = np.array([(qx + ei * nx, qy + ei * ny) for (qx, qy), ei in zip(qs, e, strict=True)])
        e0 = e[0]
        offsets = np.array([ei - e0 for ei in e[1:]])
        return PreviewReading(offsets, float(e0), hits)

    def fan(self) -> tuple | None:
        """What the compiled fan of :meth:`measure` reads, for a caller that casts it in its own
        C call (:meth:`cosim.preview_estimator.PreviewEstimator.update_fan`), or None where
        :meth:`measure` is not the compiled one (not built, or a sensor that is not exactly
        this class).

        Returns
        -------
        tuple or None
            ``(ray_test, half_length, z, mask, client, body, normal, noise_std)``: the
            ``rayTestBatch`` the rays go through, the fan's constants and the noise source
            (``rng.normal``, called as ``normal(0.0, noise_std, Np + 1)``; None without noise).
            The caller adds the rays that hit another body to :attr:`foreign_hits`.
        """
        if not self.native or type(self) is not PreviewSensor or "measure" in vars(self):
            return None
        return (self._pb.rayTestBatch, self.half_length, self.z, WORKPIECE_RAY_GROUP, self.client,
                self.body, self.rng.normal if self.noise_std > 0 else None, self.noise_std)

    def _measure_c(self, px: float, py: float, nx: float, ny: float, tx: float, ty: float,
                   spacing: float, n_points: int) -> PreviewReading:
        """:meth:`measure` with its fan, lists and hit processing in C (the same rayTestBatch
        call, the same arithmetic; the noise drawn here, from the same Generator)."""
        noise = (self.rng.normal(0.0, self.noise_std, n_points + 1).tolist()
                 if self.noise_std > 0 else None)
        hits, offsets = np.empty((n_points + 1, 2)), np.empty(n_points)
        e0, foreign = _preview_rays(self._pb.rayTestBatch, px, py, nx, ny, tx, ty, spacing,
                                    n_points, self.half_length, self.z, WORKPIECE_RAY_GROUP,
                                    self.client, self.body, noise, hits, offsets)
        self.foreign_hits += foreign
        return PreviewReading(offsets, e0, hits)


class WristForceSensor:
    """The 6-axis wrist sensor on a fixed joint, read as the force of the workpiece on the tool.

    Parameters
    ----------
    client : int
        pybullet physics client id.
    body : int
        Body id of the robot.
    joint : int
        Index of the fixed sensor joint (``ft_sensor``).
    noise_std : float
        Standard deviation of Gaussian noise added to each force component, N (default 0).
    rng : numpy.random.Generator, optional
        Noise source (seeded by the caller); default ``numpy.random.default_rng(0)``.
    pybullet : module-like, optional
        The pybullet API the calls go through (default the ``pybullet`` module; see
        :class:`bullet_scene.robot.Robot`).

    Notes
    -----
    The joint reaction is expressed in the sensor joint's frame, which is the child link's
    frame; the rotation to the world is taken from the child's world orientation at every
    :meth:`tare` (the tool orientation is fixed in the world, so it stays valid).
    """

    def __init__(
        self,
        client: int,
        body: int,
        joint: int,
        noise_std: float = 0.0,
        rng: np.random.Generator | None = None,
        pybullet: Any = None,
    ) -> None:
        if pybullet is None:
            import pybullet
        pb = self._pb = pybullet
        self.client = client
        self.body = body
        self.joint = joint
        self.noise_std = float(noise_std)
        self.rng = np.random.default_rng(0) if rng is None else rng
        pb.enableJointForceTorqueSensor(body, joint, True, physicsClientId=client)
        self._set_rotation(self._child_rotation())
        self._set_offset(np.zeros(3))

    def _child_rotation(self) -> np.ndarray:
        pb = self._pb
        st = pb.getLinkState(self.body, self.joint, computeForwardKinematics=1,
                             physicsClientId=self.client)
        return np.asarray(pb.getMatrixFromQuaternion(st[5]), dtype=float).reshape(3, 3)

    # the rotation and the tare also as plain floats: the reading runs every sample, where a
    # 3x3 product and two array operations cost more than the nine products themselves
    def _set_rotation(self, rot: np.ndarray) -> None:
        self._rot = rot
        self._rot_rows = tuple(tuple(float(v) for v in row) for row in rot)

    def _set_offset(self, offset: np.ndarray) -> None:
        self._offset = offset
        self._offset_f = tuple(float(v) for v in offset)

    def _reaction(self) -> tuple[float, float, float]:
        fx, fy, fz = self._pb.getJointState(self.body, self.joint, physicsClientId=self.client)[2][:3]
        (a, b, c), (d, e, f), (g, h, i) = self._rot_rows
        return a * fx + b * fy + c * fz, d * fx + e * fy + f * fz, g * fx + h * fy + i * fz

    def reaction_world(self) -> np.ndarray:
        """The raw reaction force (parent on child) in world axes, N (no tare, no noise)."""
        return np.array(self._reaction())

    def tare(self) -> None:
        """Take the current reading as zero (call at rest, in free space)."""
        self._set_rotation(self._child_rotation())
        self._set_offset(self.reaction_world())

    def force_world(self) -> np.ndarray:
        """Tared force of the workpiece on the tool, world axes ``(x, y, z)``, N, no noise."""
        rx, ry, rz = self._reaction()
        ox, oy, oz = self._offset_f
        return np.array([-(rx - ox), -(ry - oy), -(rz - oz)])

    def force_xy(self) -> tuple[float, float]:
        """:meth:`force_world`'s ``(x, y)`` as two floats, N (the same numbers, no array: what
        the force-noise model reads every sample)."""
        rx, ry, _ = self._reaction()
        ox, oy, _ = self._offset_f
        return -(rx - ox), -(ry - oy)

    def read(self) -> np.ndarray:
        """Measured force in the tool frame's ``(x, y)`` (= world axes), N, with noise."""
        f = self.force_world()[:2]
        if self.noise_std > 0:
            f = f + self.rng.normal(0.0, self.noise_std, 2)
        return f
