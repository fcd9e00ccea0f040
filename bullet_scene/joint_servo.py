"""The physical arm: a Unimation-style controller driving the PUMA 560's joints through torques.

What it models (``--arm physical``)
-----------------------------------
The paper's arm was a PUMA 560 under its unmodified Unimation controller, driven through
VAL-II. Its Cartesian dynamics were *identified* (footnote 1, eq. (17)); here they *emerge*
from this chain, per joint, at the physics step (the Unimate's digital servo rate, ~1 kHz):

1. **Set-point** every ``T = 28 ms`` (VAL-II's cycle, the paper's 35 Hz): the Cartesian tcp
   set-point goes through the closed-form IK (:mod:`bullet_scene.kinematics`, tool
   orientation held fixed) to a joint set-point.
2. **Latency and interpolation**: the joint set-point reaches the servo
   ``setpoint_delay_steps`` physics steps later (VAL-II processing and the link to the joint
   boards; a calibration parameter), and the joint board interpolates *linearly* from the
   previous set-point to the new one over the next ``T``, as the Unimate's servo boards did.
3. **Joint servo on the motor angle** ``theta = G q`` (the encoder is on the motor): a
   position loop of gain ``Kpos`` (1/s) feeding a velocity loop of gain ``Kv`` (N m s/rad at
   the motor; the Unimate 500 controller's servo "amplified and compensated" the position
   error and summed it "with a velocity signal" from the tachometer), the motor torque
   limited to ``torque_limit_motor_Nm``::

       tau_joint = G sat(Kv (Kpos (theta_ref - theta) - dtheta/dt) + gravity / G)

   Gravity: the model's gravity torque at the measured joint angles, added once per sample
   (a choice: the Unimate had no gravity model, its servo carried the load as a position
   error; with the servo stiffness here that would be a ~1 mrad sag that changes along the
   edge). No velocity feed-forward: the position loop's lag is the arm's dominant pole.
4. **Drive physics**: the motor rotor inertia reflected through the gear, ``G^2 Jm``, is on
   the links (:mod:`bullet_scene.urdf`, arm ``"physical"``); viscous and asymmetric Coulomb
   friction (Corke's ``B``, ``Tc`` at the motor) act on each joint as a torque::

       tau_f = -G (B w + Tc(w)),   w = G qd,   Tc(w) = tanh(w / w_s) (Tc+ if w >= 0 else -Tc-)

   regularised below the motor speed ``w_s`` (``coulomb_speed_motor_rad_s``: the explicit
   physics step needs ``G^2 Tc dt / (w_s J) < 1``; 1 rad/s at the motor is a joint speed of
   0.013-0.019 rad/s, a tcp speed of ~6-9 mm/s).

Torques reach pybullet through ``TORQUE_CONTROL`` every physics step (the default velocity
motors are disabled by :class:`bullet_scene.robot.Robot`); pybullet's own motors are not used.

Interface: the same as :class:`bullet_scene.position_controller.CartesianPositionController`
(``reset``, ``set_setpoint``, ``substep``, ``substeps_per_sample``, ``configure_physics``).
Per physics step: one ``getJointStates``, a few 6-vector numpy operations, one
``setJointMotorControlArray``; per sample: one IK and one ``calculateInverseDynamics``, the
whole set-point path in one C call where it was built (:data:`native_setpoint`, bit-identical).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import signal

from bullet_scene import kinematics
from bullet_scene.arm_params import ArmParams
from bullet_scene.kinematics import Q_WORK, IKConfig, ik, ik_within_limits, wrist_from_tcp
from bullet_scene.position_controller import SOLVER_RESIDUAL_THRESHOLD
from bullet_scene.puma560_data import MOTORS
from bullet_scene.robot import Robot
from controllers.errors import CosimError

__all__ = ["GEAR", "PhysicalArmController", "friction_torque", "native_setpoint"]

#: Gear ratios (motor / joint), Corke's ``G``.
GEAR = np.array([m.G for m in MOTORS])
_B = np.array([m.B for m in MOTORS])
_TC_POS = np.array([m.Tc[0] for m in MOTORS])
_TC_NEG = np.array([-m.Tc[1] for m in MOTORS])  # magnitude
# the same numbers as plain floats, for the per-step servo
_GEAR_F, _B_F, _TC_POS_F, _TC_NEG_F = (a.tolist() for a in (GEAR, _B, _TC_POS, _TC_NEG))

try:  # the compiled torque law (optional at build time; bit-identical to _torque_law)
    from bullet_scene._native.servo import servo_refs as _servo_refs
    from bullet_scene._native.servo import servo_torques as _servo_torques
except ImportError:  # pragma: no cover - no C compiler at install time
    _servo_refs = _servo_torques = None
try:  # the compiled set-point path (optional at build time; bit-identical to set_setpoint's)
    from bullet_scene._native.setpoint import arm_setpoint as _arm_setpoint
    from bullet_scene._native.setpoint import setpoint_plan as _setpoint_plan
except ImportError:  # pragma: no cover - no C compiler at install time
    _arm_setpoint = _setpoint_plan = None

#: The compiled set-point path, ``native_setpoint(ctrl, xyz, z) -> bool``, or None (not built):
#: :meth:`PhysicalArmController.set_setpoint` for ``xyz`` (3 floats, ``z`` None) or ``(x, y)``
#: at height ``z``, in one call; False, nothing changed, where the Python path must run
#: (errors, the Python forms asked for; see ``bullet_scene/_native/setpoint.c``).
native_setpoint = _arm_setpoint


def _torque_law(states: Sequence, ref: Sequence[float], kv: Sequence[float], kpos: float,
                ki: float, ie: list[float], grav: Sequence[float], tmax: Sequence[float],
                dt: float) -> tuple[list[float], list[float]]:
    """The servo's torques (N m) and the joint velocities read (rad/s) for one physics step.

    Per joint j, in plain floats (the same IEEE operations in the same order as the 6-vector
    numpy form, so bit-identical; numpy's ~1 us a call on six numbers made this the run's
    largest cost after the physics): e = ref - q, tau = kv (kpos e + ki ie - qd) + g, clipped
    to the torque limit, ie += dt e where not saturated (conditional anti-windup; ``ie`` is
    updated in place). :mod:`bullet_scene._native.servo` is the same in C.
    """
    tau = [0.0] * 6
    qd = [0.0] * 6
    for j in range(6):
        st = states[j]
        q_j, qd_j = st[0], st[1]
        e = ref[j] - q_j
        t = kv[j] * (kpos * e + ki * ie[j] - qd_j)
        t += grav[j]
        m = tmax[j]
        if abs(t) >= m:  # saturated: no integration (ie += 0.0, as np.where gave)
            t = m if t > 0.0 else -m
            ie[j] += 0.0
        else:
            ie[j] += dt * e
        tau[j] = t
        qd[j] = qd_j
    return tau, qd


def friction_torque(qd: np.ndarray, w_s: float) -> np.ndarray:
    """Joint friction torque of the drives at joint velocities ``qd`` (see the module docstring).

    Parameters
    ----------
    qd : numpy.ndarray, shape (6,)
        Joint velocities, rad/s.
    w_s : float
        Coulomb regularisation speed at the motor, rad/s.

    Returns
    -------
    numpy.ndarray
        Torque on each joint, N m (opposes the motion).
    """
    w = GEAR * qd
    tc = np.where(w >= 0.0, _TC_POS, _TC_NEG) * np.tanh(w / w_s)
    return -GEAR * (_B * w + tc)


class PhysicalArmController:
    """Unimation-style Cartesian set-points over torque-driven PUMA 560 joints (module docstring).

    Parameters
    ----------
    robot : Robot
        The arm, loaded with ``arm="physical"`` (the rotor inertias on the links).
    params : ArmParams
        Servo, latency and friction parameters (:func:`bullet_scene.arm_params.load_params`).
    T, physics_dt : float
        Set-point period and physics step, s; ``T / physics_dt`` must be an integer.
    tcp_rotation : array_like, shape (3, 3), optional
        Orientation of the tcp frame in the world, held fixed (default world-aligned).
    q_reference : sequence of float
        Joint vector whose IK branch the controller uses (default ``Q_WORK``).
    native : bool
        Use the compiled torque law (:mod:`bullet_scene._native.servo`) and the compiled
        set-point path (:mod:`bullet_scene._native.setpoint`: IK, limits, reference shaping,
        joint read and gravity feed-forward in one call) when they were built (default); they
        give the Python forms' numbers bit for bit. Setting :attr:`native` to None later asks
        for the Python forms of both.
    """

    def __init__(self, robot: Robot, params: ArmParams, T: float = 0.028,
                 physics_dt: float = 0.001, tcp_rotation: Any | None = None,
                 q_reference: Sequence[float] = Q_WORK, native: bool = True) -> None:
        n = round(T / physics_dt)
        if not (T > 0 and physics_dt > 0) or n < 1 or abs(n * physics_dt - T) > 1e-9 * T:
            raise CosimError(f"T = {T} s must be a positive integer multiple of physics_dt = "
                             f"{physics_dt} s")
        if getattr(robot, "arm", "physical") != "physical":
            raise CosimError("the physical arm's controller needs Robot(..., arm='physical')")
        self.robot = robot
        self.params = params
        self.T = float(T)
        self.physics_dt = float(physics_dt)
        self.substeps_per_sample = int(n)
        # the delay is a time (calibrated in steps of 1 ms): the same time at any physics step
        self._delay = round(params.setpoint_delay_steps * 1e-3 / self.physics_dt)
        g2 = GEAR * GEAR
        self._kv = g2 * np.asarray(params.velocity_gain_motor_Nms_per_rad)  # joint units
        self._kpos = float(params.position_gain_per_s)
        self._ki = float(params.integral_gain_per_s2)
        self._kv_f = self._kv.tolist()
        self._ie = [0.0] * 6  # integral of the joint position error, rad s
        self._tau_max = np.abs(GEAR) * np.asarray(params.torque_limit_motor_Nm)
        self._tau_max_f = self._tau_max.tolist()
        tau_s = params.smoothing_time_constant_s
        beta = math.exp(-self.physics_dt / tau_s) if tau_s > 0 else 0.0
        self._sb, self._sa = np.array([1.0 - beta]), np.array([1.0, -beta])
        self._b0, self._a1 = float(self._sb[0]), float(self._sa[1])
        self._zi = [0.0] * 6  # the smoothing filter's state, one per joint
        rot = np.eye(3) if tcp_rotation is None else np.asarray(tcp_rotation, dtype=float)
        self._t_tcp = np.eye(4)
        self._t_tcp[:3, :3] = rot
        self._q_reference = np.asarray(q_reference, dtype=float)
        self._config: IKConfig | None = None
        self._joints = list(robot.arm_joints)
        self._setpoints: dict[int, list[float]] = {}  # joint set-points by index, rad
        self._native_plan: Any = None  # the compiled set-point path's constants (reset makes it)
        self._k = 0  # index of the next set-point
        self._refs = np.zeros((n, 6))  # the compiled set-point path writes its references here
        # this sample's joint references, one row of 6 per physics step (rad): lists of floats
        # (the Python path) or _refs itself (the compiled path); the servo reads either
        self._ref_rows: list[list[float]] | np.ndarray = self._refs.tolist()
        self._i = n
        self._gravity = [0.0] * 6
        self._zeros = [0.0] * 6
        self._last_tau = [0.0] * 6
        #: the compiled torque law in use, or None (the Python form)
        self.native = _servo_torques if native else None
        # the friction's constants for it, and a buffer for numpy's tanh
        self._friction = ((_GEAR_F, _B_F, _TC_POS_F, _TC_NEG_F,
                           float(params.coulomb_speed_motor_rad_s), np.tanh, np.zeros(6))
                          if params.friction else None)
        self.configure_physics()

    # set-up ---------------------------------------------------------------------------------
    def configure_physics(self) -> None:
        """pybullet's ``fixedTimeStep`` and solver threshold, as the ideal arm sets them."""
        self.robot.pb.setPhysicsEngineParameter(fixedTimeStep=self.physics_dt,
                                     solverResidualThreshold=SOLVER_RESIDUAL_THRESHOLD,
                                     physicsClientId=self.robot.cid)

    def ik(self, xyz: Any) -> np.ndarray:
        """Joint vector putting the tcp at ``xyz`` (m, world), orientation held; IKError if not."""
        t = self._t_tcp.copy()
        t[:3, 3] = np.asarray(xyz, dtype=float) - self.robot.base_position
        t06 = wrist_from_tcp(t)
        if self._config is None:
            q, self._config = ik(t06, self._q_reference)
            return q
        q_prev = self._setpoints.get(self._k - 1, self._q_reference)
        return ik_within_limits(t06, self._config, q_prev, xyz)

    def reset(self, tcp_xyz: Any) -> np.ndarray:
        """Put the arm at rest at ``tcp_xyz`` (m, world), every past set-point equal to it."""
        xyz = np.asarray(tcp_xyz, dtype=float).reshape(3)
        self._config = None
        q = self.ik(xyz)
        self.robot.reset_joints(q)
        self._setpoints = {-1: q.tolist()}
        self._k = 0
        self._i = self.substeps_per_sample
        self._refs[:] = q
        self._ref_rows = self._refs.tolist()
        self._ie = [0.0] * 6
        self._zi = (-self._sa[1] * q).tolist()  # the smoothing filter at rest on q
        self._update_gravity(q)
        self._native_plan = self._make_native_plan()
        return q

    def _make_native_plan(self) -> Any:
        """The compiled set-point path's constants after :meth:`reset` (None: the Python path).

        The compiled path forms the wrist pose ``t0tcp T_tcp6`` itself, which is numpy's
        product (a BLAS call, fused multiply-adds in an order of its own) bit for bit only
        where every product in it is exact: a tcp rotation of exactly the identity and
        ``T_tcp6``'s last row exactly ``(0, 0, 0, 1)`` (see ``bullet_scene/_native/setpoint.c``).
        Any other tcp rotation runs the Python path.
        """
        cf = kinematics.CLOSED_FORM
        t_tcp6 = cf.t_tcp6
        if (_setpoint_plan is None or self._config is None
                or self._t_tcp[:3, :3].tobytes() != np.eye(3).tobytes()  # +0.0 off-diagonal
                or t_tcp6[3].tolist() != [0.0, 0.0, 0.0, 1.0]
                or not np.all(np.isfinite(t_tcp6))):
            return None
        robot, cfg, n = self.robot, self._config, self.substeps_per_sample
        pb = robot.pb
        dh = (cf.d1, cf.d3, cf.a2, cf.l3, cf.beta)
        return _setpoint_plan(
            cfg, cfg.right, cfg.elbow_up, cfg.wrist_pos, pb.getJointStates,
            pb.calculateInverseDynamics if self.params.gravity_feedforward else None,
            robot.body, self._joints, robot.cid, self._zeros, math.hypot, self._refs,
            robot.base_position.tolist(), t_tcp6[:3, :3].reshape(9).tolist(),
            t_tcp6[:3, 3].tolist(), dh, cf.qlim_lo, cf.qlim_hi, n,
            self._delay, self._b0, self._a1)

    def _update_gravity(self, q: np.ndarray) -> None:
        if self.params.gravity_feedforward:
            self._gravity = [float(v) for v in self.robot.pb.calculateInverseDynamics(
                self.robot.body, [float(v) for v in q], self._zeros, self._zeros,
                physicsClientId=self.robot.cid)]

    def _setpoint(self, j: int) -> list[float]:
        """Joint set-point ``j``; before the first one, the rest pose of :meth:`reset`."""
        return self._setpoints[max(j, -1)]

    # run ------------------------------------------------------------------------------------
    def set_setpoint(self, xyz: Any) -> None:
        """Cartesian tcp set-point (m, world) for the coming sample period.

        Raises
        ------
        RuntimeError
            Before :meth:`reset`, or before the previous sample's sub-steps are done.
        bullet_scene.kinematics.IKError
            If the set-point is out of reach or beyond the joint limits.
        """
        if _arm_setpoint is not None and _arm_setpoint(self, xyz, None):
            return  # the same in C, in one call (False: this set-point is the Python path's)
        if self._config is None:
            raise RuntimeError("call reset() before set_setpoint()")
        n = self.substeps_per_sample
        if self._i < n:
            raise RuntimeError(f"set_setpoint() after {self._i} of {n} sub-steps")
        sp = np.asarray(xyz, dtype=float).reshape(3)
        if not all(map(math.isfinite, sp.tolist())):
            raise CosimError(f"set-point must be finite, got {xyz!r}")
        k = self._k
        self._setpoints[k] = self.ik(sp).tolist()
        self._k = k + 1
        # set-point j reaches the joint boards at step j n + delay and is interpolated from
        # set-point j - 1 over the next n steps: this sample's steps t0 .. t0 + n - 1 span the
        # set-points j0 - 1 .. j1 (at most three)
        t0 = k * n - self._delay
        j0, j1 = t0 // n, (t0 + n - 1) // n
        rows = [self._setpoint(v) for v in range(j0 - 1, j1 + 1)]
        if self.native is not None and _servo_refs is not None:  # the same in C
            self._ref_rows, self._zi = _servo_refs(rows, t0, n, self._zi, self._b0, self._a1)
        else:
            self._ref_rows, self._zi = self._shaped(rows, t0, j0)
        for old in [i for i in self._setpoints if -1 < i < k - 2 - self._delay // n]:
            del self._setpoints[old]
        states = self.robot.pb.getJointStates(self.robot.body, self._joints,
                                              physicsClientId=self.robot.cid)
        self._update_gravity([s[0] for s in states])
        self._i = 0

    def _shaped(self, rows: list[list[float]], t0: int, j0: int) -> tuple[list, list]:
        """This sample's joint references (rad, one row per physics step) and the filter state.

        Step ``t = t0 + i`` interpolates linearly from set-point ``j - 1`` to ``j``,
        ``j = t // n``, and the result goes through the first-order smoothing at the servo rate
        (exact discretisation of a time constant tau: one ``lfilter`` call for the sample's
        steps). ``rows`` are the set-points ``j0 - 1 ..``; :func:`bullet_scene._native.servo.
        servo_refs` is the same in C.
        """
        n = self.substeps_per_sample
        t = t0 + np.arange(n)
        j = np.floor_divide(t, n)
        frac = ((t - j * n) / n)[:, None]
        stacked = np.stack(rows)
        a, b = stacked[j - j0], stacked[j - j0 + 1]
        lin = a + frac * (b - a)
        refs, zf = signal.lfilter(self._sb, self._sa, lin, axis=0, zi=np.array([self._zi]))
        return refs.tolist(), zf[0].tolist()

    @property
    def last_torque(self) -> np.ndarray:
        """The joint torques sent for the last physics step, N m."""
        return np.array(self._last_tau)

    def substep(self) -> None:
        """Joint torques for the coming physics step (call before each ``stepSimulation``).

        The torque law (:func:`_torque_law`, compiled when built) plus the friction torque in
        plain floats; ``np.tanh`` stays numpy's (one call on the six speeds, as
        :func:`friction_torque` does it).
        """
        i = self._i
        n = self.substeps_per_sample
        rows = self._ref_rows
        ref = rows[i if i < n else n - 1]
        if type(rows) is not list:  # the compiled set-point path's array: plain floats
            ref = ref.tolist()
        self._i = i + 1
        robot = self.robot
        pb = robot.pb
        states = pb.getJointStates(robot.body, self._joints, physicsClientId=robot.cid)
        kv, kpos, ki, dt = self._kv_f, self._kpos, self._ki, self.physics_dt
        ie, grav, tmax = self._ie, self._gravity, self._tau_max_f
        if self.native is not None:  # the same in C, friction included
            tau = self.native(states, ref, kv, kpos, ki, ie, grav, tmax, dt, self._friction)
        else:
            tau, qd = _torque_law(states, ref, kv, kpos, ki, ie, grav, tmax, dt)
            if self.params.friction:
                ws = self.params.coulomb_speed_motor_rad_s
                g_, b_, tcp_, tcn_ = _GEAR_F, _B_F, _TC_POS_F, _TC_NEG_F
                w = [g_[j] * qd[j] for j in range(6)]
                th = np.tanh([w[j] / ws for j in range(6)]).tolist()
                for j in range(6):
                    tc = (tcp_[j] if w[j] >= 0.0 else tcn_[j]) * th[j]
                    tau[j] += -g_[j] * (b_[j] * w[j] + tc)
        self._last_tau = tau
        pb.setJointMotorControlArray(robot.body, self._joints, pb.TORQUE_CONTROL,
                                     forces=tau, physicsClientId=robot.cid)
