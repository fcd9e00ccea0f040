"""Standard-DH kinematics, closed-form IK, and the URDF's kinematics in pybullet."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bullet_scene import kinematics as kin
from bullet_scene.puma560_data import DH, Q_READY, Q_ZERO, QLIM
from bullet_scene.tool_geometry import TCP_OFFSET


def test_zero_pose_matches_hand_computation():
    # qz: upper arm along x0, forearm up; wrist centre at (a2 + a3, -d3, d1 + d4)
    d1, d3, d4, a2, a3 = DH[0][0], DH[2][0], DH[3][0], DH[1][1], DH[2][1]
    assert_allclose(kin.fk(Q_ZERO)[:3, 3], [a2 + a3, -d3, d1 + d4], atol=1e-12)
    # ready pose: arm straight up
    assert_allclose(kin.fk(Q_READY)[:3, 3], [a3, -d3, d1 + a2 + d4], atol=1e-12)


def test_fk_all_chains_dh_transforms():
    q = np.array([0.3, -0.2, 0.5, 1.0, -0.7, 2.0])
    frames = kin.fk_all(q)
    assert len(frames) == 7
    for i in range(6):
        assert_allclose(frames[i + 1], frames[i] @ kin.dh_transform(q[i], *DH[i]), atol=1e-14)


@pytest.mark.parametrize("seed", [0, 1])
def test_ik_all_branches_round_trip(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        q = rng.uniform(QLIM[:, 0], QLIM[:, 1])
        t = kin.fk(q)
        sols = kin.ik_all(t, q)
        assert len(sols) == 8
        for _, qs in sols:
            assert_allclose(kin.fk(qs), t, atol=1e-9)
        # the drawn vector is one of the eight solutions
        assert min(np.max(np.abs(qs - q)) for _, qs in sols) < 1e-8


def test_ik_nearest_reference_and_limits():
    t = kin.wrist_from_tcp(kin.tool_down_pose(kin.WORK_TCP))
    q, cfg = kin.ik(t, kin.Q_WORK)
    assert cfg == kin.IKConfig(right=True, elbow_up=True, wrist_pos=False)
    assert_allclose(q, kin.Q_WORK, atol=1e-12)
    assert np.all(q > QLIM[:, 0]) and np.all(q < QLIM[:, 1])


def test_tcp_transforms():
    q = np.array(kin.Q_WORK)
    t06 = kin.fk(q)
    tcp = kin.tcp_from_wrist(t06)
    assert_allclose(kin.wrist_from_tcp(tcp), t06, atol=1e-14)
    assert_allclose(tcp[:3, :3], np.eye(3), atol=1e-12)  # tool down: tcp frame world-aligned
    assert_allclose(tcp[:3, 3], kin.WORK_TCP, atol=1e-12)
    assert_allclose(t06[:3, 3] - tcp[:3, 3], [0, 0, TCP_OFFSET], atol=1e-12)


def test_unreachable_raises():
    t = np.eye(4)
    t[:3, 3] = [3.0, 0.0, 0.5]
    with pytest.raises(kin.IKError, match="out of reach"):
        kin.ik_config(t)


def test_working_area_is_well_conditioned():
    """Over +-0.15 m around WORK_TCP the wrist stays away from theta5 = 0, limits respected."""
    for dx in (-0.15, 0.0, 0.15):
        for dy in (-0.15, 0.0, 0.15):
            xyz = np.add(kin.WORK_TCP, (dx, dy, 0.0))
            q, cfg = kin.ik(kin.wrist_from_tcp(kin.tool_down_pose(xyz)), kin.Q_WORK)
            assert cfg == kin.IKConfig(True, True, False)
            assert abs(q[4]) > np.radians(15)


def test_check_fk_ik_urdf_matches_dh():
    """The issue's must-show: URDF FK in pybullet = DH FK (0.01 mm, 1e-5 rad); IK to 1 um."""
    res = kin.check_fk_ik(n=300, seed=7)
    assert res["fk_pos_err_max_m"] < 1e-5
    assert res["fk_rot_err_max_rad"] < 1e-5
    assert res["ik_tcp_err_max_m"] < 1e-6
    assert res["ik_tcp_err_pybullet_max_m"] < 1e-6
    assert res["ik_failures"] == 0
