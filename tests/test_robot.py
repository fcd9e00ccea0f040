"""The generated URDF and the Robot wrapper in a private pybullet client."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pybullet as pb
import pytest
from numpy.testing import assert_allclose

import bullet_scene
from bullet_scene import kinematics as kin
from bullet_scene.puma560_data import LINKS, QLIM
from bullet_scene.robot import Robot, pybullet_client
from bullet_scene.tool_geometry import ROLLER_RADIUS
from bullet_scene.urdf import urdf_text


@pytest.fixture
def cid():
    with pybullet_client() as c:
        yield c


def test_urdf_path_regenerates(tmp_path, monkeypatch):
    monkeypatch.setenv("COSIM_URDF_DIR", str(tmp_path))
    p = bullet_scene.urdf_path()
    assert p.parent == tmp_path and p.read_text() == urdf_text()
    p.write_text("stale")
    assert bullet_scene.urdf_path().read_text() == urdf_text()
    p.unlink()
    assert bullet_scene.urdf_path().read_text() == urdf_text()


def test_urdf_structure():
    root = ET.fromstring(urdf_text())
    joints = {j.get("name"): j for j in root.iter("joint")}
    for i in range(1, 7):
        j = joints[f"joint_{i}"]
        assert j.get("type") == "revolute"
        lim = j.find("limit")
        assert_allclose([float(lim.get("lower")), float(lim.get("upper"))], QLIM[i - 1])
    for name in ("ft_sensor", "shaft_joint", "roller_joint", "tcp_joint"):
        assert joints[name].get("type") == "fixed"
    assert joints["ft_sensor"].find("parent").get("link") == "link_6"
    assert joints["ft_sensor"].find("child").get("link") == "sensor"
    # only the roller collides, as a sphere of the roller radius
    colliding = [lk.get("name") for lk in root.iter("link") if lk.find("collision") is not None]
    assert colliding == ["roller"]
    sphere = root.find(".//link[@name='roller']/collision/geometry/sphere")
    assert float(sphere.get("radius")) == ROLLER_RADIUS
    # tabulated masses are used as published (link 1's zero mass excepted)
    masses = [float(root.find(f".//link[@name='link_{i}']/inertial/mass").get("value"))
              for i in range(1, 7)]
    assert masses[1:] == [lk.mass for lk in LINKS[1:]]


def test_robot_names_and_dynamics(cid):
    robot = Robot(cid)
    assert [robot.joint_index[f"joint_{i}"] for i in range(1, 7)] == robot.arm_joints
    for name in ("base_link", "link_6", "sensor", "shaft", "roller", "tcp"):
        assert name in robot.link_index
    info = pb.getDynamicsInfo(robot.body, robot.link_index["link_2"], physicsClientId=cid)
    assert info[0] == pytest.approx(17.4)
    assert_allclose(info[2], [0.13, 0.524, 0.539])  # inertia from the file, not recomputed


def test_link_frames_are_dh_frames(cid):
    robot = Robot(cid)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(QLIM[:, 0], QLIM[:, 1])
        robot.reset_joints(q)
        assert_allclose(robot.joint_positions(), q, atol=1e-12)
        frames = kin.fk_all(q)
        assert_allclose(robot.link_pose("base_link"), frames[0], atol=1e-9)
        assert_allclose(robot.link_pose("link_6"), frames[6], atol=1e-6)
        for i in range(1, 6):  # link_i's URDF frame: DH frame i-1 turned by q_i about z
            want = frames[i - 1] @ kin.dh_transform(q[i - 1], 0.0, 0.0, 0.0)
            assert_allclose(robot.link_pose(f"link_{i}"), want, atol=1e-6)
        assert_allclose(robot.tcp_pose(), kin.tcp_from_wrist(frames[6]), atol=1e-6)
        assert_allclose(robot.tcp_position(), kin.tcp_from_wrist(frames[6])[:3, 3], atol=1e-6)


def test_two_clients_are_independent():
    with pybullet_client() as a, pybullet_client() as b:
        ra, rb = Robot(a), Robot(b)
        ra.reset_joints(kin.Q_WORK)
        rb.reset_joints(np.zeros(6))
        assert_allclose(ra.tcp_position(), kin.WORK_TCP, atol=1e-6)
        assert not np.allclose(rb.tcp_position(), kin.WORK_TCP, atol=1e-3)


def test_position_servo_holds_pose_under_gravity(cid):
    robot = Robot(cid)
    robot.reset_joints(kin.Q_WORK)
    for _ in range(500):
        robot.set_position_targets(kin.Q_WORK)
        pb.stepSimulation(physicsClientId=cid)
    assert_allclose(robot.tcp_position(), kin.WORK_TCP, atol=1e-6)
