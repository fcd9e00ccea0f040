"""PUMA 560 kinematics: standard-DH forward kinematics and the closed-form inverse.

Independent of pybullet: numpy and ``math`` only, from the DH table of
:mod:`bullet_scene.puma560_data`. The check against the pybullet URDF is
:func:`check_fk_ik` (it imports pybullet lazily).

Inverse kinematics
------------------
The PUMA 560 has a spherical wrist (DH frames 4, 5, 6 share the wrist centre), so the position
of the wrist centre fixes joints 1-3 and the orientation fixes joints 4-6 (Paul and Zhang,
IJRR 5(2), 1986; derived here afresh for the toolbox's DH table). There are up to eight
solutions, labelled by :class:`IKConfig`:

- ``right``: the wrist centre lies in front of the shoulder in the arm plane (``x1 > 0`` in DH
  frame 1; the zero pose is a right arm, as in Paul's convention).
- ``elbow_up``: the elbow lies above the line from the shoulder axis to the wrist centre.
- ``wrist_pos``: ``sin(theta5) > 0`` (the other wrist solution is the "flipped" one:
  ``theta4 + pi, -theta5, theta6 + pi``).

:func:`ik` returns the solution nearest (in the max-norm over joints, after choosing each
joint's 2*pi multiple) a reference joint vector; :func:`ik_config` solves one labelled branch
(what the position controller uses at every physics step, after choosing the branch once).
The project's working configuration is :data:`Q_WORK`: right arm, elbow up, ``theta5 < 0``,
tool pointing down (:data:`bullet_scene.tool_geometry.TOOL_DOWN_R06`). Accuracy: the solution
is exact up to floating-point round-off (about 1e-15 m at the tcp, see :func:`check_fk_ik`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from bullet_scene.puma560_data import DH, QLIM
from bullet_scene.tool_geometry import TOOL_DOWN_R06, tcp_in_link6
from controllers.errors import CosimError

__all__ = [
    "CLOSED_FORM",
    "Q_WORK",
    "WORK_TCP",
    "ClosedFormConstants",
    "IKConfig",
    "IKError",
    "check_fk_ik",
    "dh_transform",
    "fk",
    "fk_all",
    "ik",
    "ik_all",
    "ik_config",
    "ik_config_batch",
    "ik_within_limits",
    "tcp_from_wrist",
    "tcp_pose",
    "tool_down_pose",
    "unwrap_chain",
    "wrist_from_tcp",
]

_D1, _A1, _AL1 = DH[0]
_D2, _A2, _AL2 = DH[1]
_D3, _A3, _AL3 = DH[2]
_D4, _A4, _AL4 = DH[3]
# the closed form below relies on this structure of the table (spherical wrist etc.)
assert _A1 == 0 and _D2 == 0 and _A4 == 0 and all(DH[i][0] == 0 and DH[i][1] == 0 for i in (4, 5))
_L3 = math.hypot(_A3, _D4)  # effective forearm length, elbow axis to wrist centre
_BETA = math.atan2(_D4, _A3)  # forearm angle offset in the arm plane
_T6_TCP = tcp_in_link6()
_T_TCP6 = np.linalg.inv(_T6_TCP)
_QLIM_LO, _QLIM_HI = QLIM[:, 0].tolist(), QLIM[:, 1].tolist()  # as floats, for ik_within_limits


class ClosedFormConstants(NamedTuple):
    """The numbers :func:`ik_config` and :func:`ik_within_limits` compute with, for a compiled
    form of them (``bullet_scene/_native/setpoint.c``) to use the very same values."""

    d1: float  #: DH d1, m
    d3: float  #: DH d3 (the shoulder offset), m
    a2: float  #: DH a2 (the upper arm), m
    l3: float  #: effective forearm length, elbow axis to wrist centre, m
    beta: float  #: forearm angle offset in the arm plane, rad
    t_tcp6: np.ndarray  #: 4x4 pose of DH frame 6 in the tcp frame (:func:`wrist_from_tcp`'s)
    qlim_lo: list[float]  #: joint limits, rad
    qlim_hi: list[float]


#: the closed form's constants (see :class:`ClosedFormConstants`)
CLOSED_FORM = ClosedFormConstants(_D1, _D3, _A2, _L3, _BETA, _T_TCP6, _QLIM_LO, _QLIM_HI)


class IKError(CosimError):
    """The pose is out of reach, or beyond the joint limits."""


@dataclass(frozen=True)
class IKConfig:
    """One of the eight closed-form branches (see the module docstring)."""

    right: bool = True
    elbow_up: bool = True
    wrist_pos: bool = True


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` (4x4)."""
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def fk_all(q: Any) -> list[np.ndarray]:
    """Transforms of DH frames 0..6 in DH frame 0.

    Parameters
    ----------
    q : array_like, shape (6,)
        Standard DH joint variables, rad.

    Returns
    -------
    list of numpy.ndarray
        Seven 4x4 transforms ``T_00 = I, T_01, ..., T_06``.
    """
    q = np.asarray(q, dtype=float).reshape(6)
    frames = [np.eye(4)]
    for qi, (d, a, alpha) in zip(q, DH, strict=True):
        frames.append(frames[-1] @ dh_transform(float(qi), d, a, alpha))
    return frames


def fk(q: Any) -> np.ndarray:
    """Transform of DH frame 6 (wrist centre, ``link_6``) in DH frame 0 (4x4)."""
    return fk_all(q)[-1]


def tcp_from_wrist(t06: np.ndarray) -> np.ndarray:
    """tcp pose in frame 0 from the pose of DH frame 6 (4x4 each)."""
    return np.asarray(t06) @ _T6_TCP


def wrist_from_tcp(t0tcp: np.ndarray) -> np.ndarray:
    """Pose of DH frame 6 in frame 0 from the tcp pose (4x4 each)."""
    return np.asarray(t0tcp) @ _T_TCP6


def tcp_pose(q: Any) -> np.ndarray:
    """tcp (roller centre) pose in frame 0 at joint vector ``q`` (4x4)."""
    return tcp_from_wrist(fk(q))


def _rot_cols_03(q1: float, q2: float, q3: float) -> tuple[tuple[float, ...], ...]:
    """Rotation of DH frame 3 in frame 0, as a row-major 3x3 tuple."""
    c1, s1 = math.cos(q1), math.sin(q1)
    c23, s23 = math.cos(q2 + q3), math.sin(q2 + q3)
    # R01 = Rz(q1) Rx(pi/2); R13 = Rz(q2 + q3) Rx(-pi/2) (alpha2 = 0)
    return (
        (c1 * c23, -s1, -c1 * s23),
        (s1 * c23, c1, -s1 * s23),
        (s23, 0.0, c23),
    )


def ik_config(
    t06: np.ndarray, config: IKConfig = IKConfig(), q_ref: Any | None = None
) -> np.ndarray:
    """Closed-form inverse kinematics of one branch.

    Parameters
    ----------
    t06 : numpy.ndarray
        Desired 4x4 pose of DH frame 6 in DH frame 0.
    config : IKConfig
        The branch.
    q_ref : array_like, shape (6,), optional
        Each joint angle is shifted by the multiple of 2*pi that brings it nearest ``q_ref``
        (default: into ``(-pi, pi]``). Joint limits are not checked here.

    Returns
    -------
    numpy.ndarray
        Joint vector, rad, shape (6,).

    Raises
    ------
    IKError
        If the wrist centre is out of reach.
    """
    t = np.asarray(t06, dtype=float).tolist()  # plain floats: ~30 numpy look-ups fewer
    px, py, pz = t[0][3], t[1][3], t[2][3]
    # joint 1: (px, py) = Rz(q1) (x1, -d3) with x1 = +-sqrt(px^2 + py^2 - d3^2)
    rho2 = px * px + py * py - _D3 * _D3
    if rho2 < 0.0:
        raise IKError("wrist centre too close to the joint-1 axis")
    x1 = math.sqrt(rho2) if config.right else -math.sqrt(rho2)
    q1 = math.atan2(py, px) - math.atan2(-_D3, x1)
    # joints 2, 3: planar two-link arm in DH frame 1: (x1, y1) = a2 e(q2) + L3 e(q2 + q3 + beta)
    y1 = pz - _D1
    c = (x1 * x1 + y1 * y1 - _A2 * _A2 - _L3 * _L3) / (2.0 * _A2 * _L3)
    if abs(c) > 1.0:
        raise IKError("wrist centre out of reach")
    up = config.elbow_up if config.right else not config.elbow_up
    phi = -math.acos(c) if up else math.acos(c)  # phi = q3 + beta
    q3 = phi - _BETA
    q2 = math.atan2(y1, x1) - math.atan2(_L3 * math.sin(phi), _A2 + _L3 * math.cos(phi))
    # joints 4-6: R36 = R03^T R06 = Rz(q4) Ry(-q5) Rz(q6)
    r03 = _rot_cols_03(q1, q2, q3)
    # R03^T R06, each entry summed as sum() does it (from int 0: 0.0 + a + b + c), unrolled
    r0, r1, r2 = r03
    r = [[0.0 + r0[i] * t[0][j] + r1[i] * t[1][j] + r2[i] * t[2][j] for j in range(3)]
         for i in range(3)]
    s5 = math.hypot(r[0][2], r[1][2])
    if not config.wrist_pos:
        s5 = -s5
    q5 = math.atan2(s5, r[2][2])
    if abs(s5) < 1e-12:  # wrist singularity: only q4 + q6 is defined; keep q4 at 0
        q4 = 0.0
        q6 = math.atan2(r[1][0], r[0][0])
    else:
        g = 1.0 if s5 > 0 else -1.0
        q4 = math.atan2(-r[1][2] * g, -r[0][2] * g)
        q6 = math.atan2(-r[2][1] * g, r[2][0] * g)
    q = [q1, q2, q3, q4, q5, q6]
    ref = [0.0] * 6 if q_ref is None else np.asarray(q_ref, dtype=float).reshape(6).tolist()
    two_pi = 2.0 * math.pi  # each angle + 2 pi k nearest its reference
    return np.array([qi + two_pi * round((ri - qi) / two_pi) for qi, ri in zip(q, ref, strict=True)])


def ik_within_limits(t06: np.ndarray, config: IKConfig, q_ref: Any, xyz: Any) -> np.ndarray:
    """:func:`ik_config` refused where a joint leaves the real arm's limits (``QLIM``).

    Parameters
    ----------
    t06, config, q_ref
        As for :func:`ik_config`.
    xyz : array_like
        The tcp position asked for (m, world), named in the error.

    Raises
    ------
    IKError
        If the wrist centre is out of reach or a joint would pass its limit.
    """
    q = ik_config(t06, config, q_ref)
    # in plain floats (the same comparisons as on the arrays, a few numpy calls fewer)
    for v, lo, hi in zip(q.tolist(), _QLIM_LO, _QLIM_HI, strict=True):
        if v < lo or v > hi:  # a joint beyond its limit: name the first
            k = int(np.argmax((q < QLIM[:, 0]) | (q > QLIM[:, 1])))
            raise IKError(f"tcp position {np.round(np.asarray(xyz, dtype=float), 4).tolist()} m "
                          f"needs joint_{k + 1} = {np.degrees(q[k]):.1f} deg, beyond its limits")
    return q


def ik_config_batch(
    p06: np.ndarray, r06: np.ndarray, config: IKConfig = IKConfig()
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`ik_config` for many wrist positions with one orientation, vectorised.

    The same closed form, term by term, on arrays (what the position controller solves for
    all the physics sub-steps of a sample at once); no ``2*pi`` shift, no limit check.

    Parameters
    ----------
    p06 : numpy.ndarray, shape (m, 3)
        Positions of DH frame 6 in DH frame 0, m.
    r06 : numpy.ndarray, shape (3, 3)
        The (common) orientation of DH frame 6 in DH frame 0.
    config : IKConfig
        The branch.

    Returns
    -------
    q : numpy.ndarray, shape (m, 6)
        Joint vectors, rad, each angle as the closed form gives it (before the ``2*pi`` shift
        of :func:`ik_config`).
    ok : numpy.ndarray of bool, shape (m,)
        False where :func:`ik_config` would raise (out of reach) or meets the wrist
        singularity (``|sin q5| < 1e-12``, where it takes a special branch): solve those
        rows with :func:`ik_config`.
    """
    p = np.asarray(p06, dtype=float)
    px, py, pz = p[:, 0], p[:, 1], p[:, 2]
    # out-of-reach rows are clipped into the domain (no NaN, no warning) and flagged in ok
    rho2 = px * px + py * py - _D3 * _D3
    root = np.sqrt(np.maximum(rho2, 0.0))
    x1 = root if config.right else -root
    q1 = np.arctan2(py, px) - np.arctan2(-_D3, x1)
    y1 = pz - _D1
    c = (x1 * x1 + y1 * y1 - _A2 * _A2 - _L3 * _L3) / (2.0 * _A2 * _L3)
    up = config.elbow_up if config.right else not config.elbow_up
    acos_c = np.arccos(np.minimum(np.maximum(c, -1.0), 1.0))
    phi = -acos_c if up else acos_c
    q3 = phi - _BETA
    q2 = np.arctan2(y1, x1) - np.arctan2(_L3 * np.sin(phi), _A2 + _L3 * np.cos(phi))
    c1, s1 = np.cos(q1), np.sin(q1)
    q23 = q2 + q3
    c23, s23 = np.cos(q23), np.sin(q23)
    # columns of R03 (see _rot_cols_03); r[i][j] = R03[:, i] . R06[:, j], summed in the
    # order of ik_config's sum() (which starts from 0: -0.0 terms give +0.0, as there)
    R = np.asarray(r06, dtype=float)
    c1c23, s1c23 = c1 * c23, s1 * c23
    c1s23, s1s23 = -c1 * s23, -s1 * s23
    r20 = 0.0 + c1s23 * R[0, 0] + s1s23 * R[1, 0] + c23 * R[2, 0]
    r21 = 0.0 + c1s23 * R[0, 1] + s1s23 * R[1, 1] + c23 * R[2, 1]
    r02 = 0.0 + c1c23 * R[0, 2] + s1c23 * R[1, 2] + s23 * R[2, 2]
    r12 = 0.0 + -s1 * R[0, 2] + c1 * R[1, 2] + 0.0 * R[2, 2]
    r22 = 0.0 + c1s23 * R[0, 2] + s1s23 * R[1, 2] + c23 * R[2, 2]
    s5 = np.hypot(r02, r12)
    if config.wrist_pos:  # g = sign(s5) = +1 on every row that is ok
        q5 = np.arctan2(s5, r22)
        q4 = np.arctan2(-r12, -r02)
        q6 = np.arctan2(-r21, r20)
    else:  # s5 < 0: g = -1
        s5 = -s5
        q5 = np.arctan2(s5, r22)
        q4 = np.arctan2(r12, r02)
        q6 = np.arctan2(r21, -r20)
    ok = (rho2 >= 0.0) & (np.abs(c) <= 1.0) & (np.abs(s5) >= 1e-12)
    q = np.empty((len(p), 6))
    q[:, 0], q[:, 1], q[:, 2], q[:, 3], q[:, 4], q[:, 5] = q1, q2, q3, q4, q5, q6
    return q, ok


def unwrap_chain(q: np.ndarray, q_ref: Any) -> np.ndarray:
    """Shift each row of ``q`` by the ``2*pi`` multiples that bring it nearest the row before.

    Row 0 is brought nearest ``q_ref``: the rule of :func:`ik_config`'s ``q_ref`` applied along
    a path (each solution referred to the previous one), as the controller's sub-steps do.
    """
    two_pi = 2.0 * math.pi
    q = np.asarray(q, dtype=float)
    prev = np.vstack([np.asarray(q_ref, dtype=float).reshape(1, 6), q[:-1]])
    k = np.cumsum(np.rint((prev - q) / two_pi), axis=0)
    return q + two_pi * k


def ik_all(t06: np.ndarray, q_ref: Any | None = None) -> list[tuple[IKConfig, np.ndarray]]:
    """All reachable closed-form solutions (up to eight), each with its branch label."""
    out = []
    for right in (True, False):
        for elbow_up in (True, False):
            for wrist_pos in (True, False):
                cfg = IKConfig(right, elbow_up, wrist_pos)
                try:
                    out.append((cfg, ik_config(t06, cfg, q_ref)))
                except IKError:
                    continue
    return out


def _within_limits(q: np.ndarray) -> bool:
    return bool(np.all(q >= QLIM[:, 0] - 1e-9) and np.all(q <= QLIM[:, 1] + 1e-9))


def ik(
    t06: np.ndarray, q_ref: Any, respect_limits: bool = True
) -> tuple[np.ndarray, IKConfig]:
    """Closed-form solution nearest a reference joint vector.

    Parameters
    ----------
    t06 : numpy.ndarray
        Desired 4x4 pose of DH frame 6 in DH frame 0.
    q_ref : array_like, shape (6,)
        Reference joint vector, rad.
    respect_limits : bool
        Only consider solutions within the real arm's joint limits
        (:data:`bullet_scene.puma560_data.QLIM`).

    Returns
    -------
    q : numpy.ndarray
        Joint vector, rad.
    config : IKConfig
        Its branch.

    Raises
    ------
    IKError
        If no (admissible) solution exists.
    """
    q_ref = np.asarray(q_ref, dtype=float).reshape(6)
    best: tuple[float, np.ndarray, IKConfig] | None = None
    for cfg, q in ik_all(t06, q_ref):
        if respect_limits and not _within_limits(q):
            continue
        dist = float(np.max(np.abs(q - q_ref)))
        if best is None or dist < best[0]:
            best = (dist, q, cfg)
    if best is None:
        raise IKError("no inverse-kinematics solution within the joint limits")
    return best[1], best[2]


def tool_down_pose(xyz: Any) -> np.ndarray:
    """tcp pose (4x4, frame 0) at position ``xyz`` (m) with the tool pointing straight down.

    The tcp frame is then world-aligned (see :mod:`bullet_scene.tool_geometry`).
    """
    t = np.eye(4)
    t[:3, :3] = TOOL_DOWN_R06 @ tcp_in_link6()[:3, :3]
    t[:3, 3] = np.asarray(xyz, dtype=float)
    return t


#: Centre of the working area: tcp position (m, frame 0) used by the scenes and the sysid.
#: The roller is 0.3 m above the mounting surface and 0.6 m in front of joint 1's axis; the
#: arm is then well away from its singularities over +-0.15 m around it (see the tests).
WORK_TCP: tuple[float, float, float] = (0.60, 0.0, 0.30)

#: Working configuration at :data:`WORK_TCP` with the tool pointing down: right arm, elbow up,
#: ``theta5 < 0`` (then ``theta4`` is near 0; the other wrist branch would need ``theta4``
#: near 180 deg, beyond the joint limit). Used as the IK reference for the working area.
Q_WORK: tuple[float, ...] = tuple(
    float(v)
    for v in ik(wrist_from_tcp(tool_down_pose(WORK_TCP)), (0.25, 0.6, -3.15, 0.0, -0.6, -2.9))[0]
)


def check_fk_ik(n: int = 200, seed: int = 0, physics_client_id: int | None = None) -> dict:
    """Compare the URDF's kinematics in pybullet with :func:`fk`, and round-trip :func:`ik`.

    Draws ``n`` joint vectors uniformly within the joint limits (seeded), resets the pybullet
    robot there, and compares the world poses of ``link_6`` and ``tcp`` reported by pybullet
    with the standard-DH forward kinematics; then solves :func:`ik` for each DH pose (reference:
    the drawn vector perturbed by 0.1 rad) and measures the tcp error of ``fk(ik(T))``, also as
    read back from pybullet.

    Parameters
    ----------
    n : int
        Number of random joint vectors.
    seed : int
        Seed of ``numpy.random.default_rng``.
    physics_client_id : int, optional
        Use this pybullet client (a robot is loaded into it); default: a private DIRECT
        client, disconnected afterwards.

    Returns
    -------
    dict
        ``{"n", "seed", "fk_pos_err_max_m", "fk_rot_err_max_rad", "ik_tcp_err_max_m",
        "ik_rot_err_max_rad", "ik_tcp_err_pybullet_max_m", "ik_failures"}``: the largest
        position error (m) and rotation error (rad, angle of the relative rotation) over all
        samples and both frames (``link_6``, ``tcp``); for IK the largest tcp error of
        ``fk(ik(T))``, the same with the tcp read back from pybullet after resetting the joints
        to ``ik(T)`` (limited by pybullet's ~1e-7 m readout precision), and how many targets
        had no solution.
    """
    import pybullet as pb

    from bullet_scene.robot import Robot

    own = physics_client_id is None
    cid = pb.connect(pb.DIRECT) if own else int(physics_client_id)
    try:
        robot = Robot(cid)
        rng = np.random.default_rng(seed)
        qs = rng.uniform(QLIM[:, 0], QLIM[:, 1], size=(n, 6))
        pos_err = rot_err = ik_pos = ik_rot = ik_pb = 0.0
        failures = 0
        for q in qs:
            robot.reset_joints(q)
            t06 = fk(q)
            for dh_pose, got in ((t06, robot.link_pose("link_6")), (tcp_from_wrist(t06),
                                                                    robot.tcp_pose())):
                pos_err = max(pos_err, float(np.linalg.norm(dh_pose[:3, 3] - got[:3, 3])))
                rot_err = max(rot_err, _rot_angle(dh_pose[:3, :3].T @ got[:3, :3]))
            q_ref = q + rng.uniform(-0.1, 0.1, size=6)
            try:
                q_ik, _ = ik(t06, q_ref, respect_limits=False)
            except IKError:
                failures += 1
                continue
            t_ik = tcp_pose(q_ik)
            t_want = tcp_from_wrist(t06)
            ik_pos = max(ik_pos, float(np.linalg.norm(t_ik[:3, 3] - t_want[:3, 3])))
            ik_rot = max(ik_rot, _rot_angle(t_want[:3, :3].T @ t_ik[:3, :3]))
            robot.reset_joints(q_ik)  # the same round trip, the tcp read back from pybullet
            t_pb = robot.tcp_pose()
            ik_pb = max(ik_pb, float(np.linalg.norm(t_pb[:3, 3] - t_want[:3, 3])))
    finally:
        if own:
            pb.disconnect(physicsClientId=cid)
    return {
        "n": int(n),
        "seed": int(seed),
        "fk_pos_err_max_m": pos_err,
        "fk_rot_err_max_rad": rot_err,
        "ik_tcp_err_max_m": ik_pos,
        "ik_rot_err_max_rad": ik_rot,
        "ik_tcp_err_pybullet_max_m": ik_pb,
        "ik_failures": failures,
    }


def _rot_angle(r: np.ndarray) -> float:
    """Rotation angle of a rotation matrix, rad (robust near 0)."""
    s = 0.5 * math.sqrt(
        (r[2, 1] - r[1, 2]) ** 2 + (r[0, 2] - r[2, 0]) ** 2 + (r[1, 0] - r[0, 1]) ** 2
    )
    c = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
    return math.atan2(s, c)
