"""The simulated position controller: eq. (17) at the sample instants, stiff, orientation held."""

from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest
from numpy.testing import assert_allclose

from bullet_scene.arm_model import EQ17, DiscreteTF
from bullet_scene.kinematics import WORK_TCP
from bullet_scene.position_controller import CartesianPositionController
from bullet_scene.robot import Robot, pybullet_client
from controllers.errors import CosimError

STEP = np.array([0.010, -0.006, 0.003])


@pytest.fixture
def robot():
    with pybullet_client() as cid:
        yield Robot(cid)


def _run(robot, ctrl, setpoints, force=None, record_substeps=False):
    """Master loop: returns tcp positions sampled at each sample (and optionally sub-step)."""
    cid = robot.cid
    ys, sub, rot = [], [], []
    for sp in setpoints:
        ys.append(robot.tcp_position())
        rot.append(robot.tcp_pose()[:3, :3])
        ctrl.set_setpoint(sp)
        for _ in range(ctrl.substeps_per_sample):
            ctrl.substep()
            if force is not None:
                pb.applyExternalForce(robot.body, robot.link_index["roller"], list(force),
                                      robot.tcp_position().tolist(), pb.WORLD_FRAME,
                                      physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
            if record_substeps:
                sub.append(robot.tcp_position())
    return np.array(ys), np.array(sub), np.array(rot)


@pytest.mark.parametrize("dt", [0.001, 0.0005])
def test_step_response_is_eq17_at_samples(robot, dt):
    ctrl = CartesianPositionController(robot, T=0.028, physics_dt=dt)
    ctrl.configure_physics()
    p0 = np.array(WORK_TCP)
    ctrl.reset(p0)
    assert ctrl.substeps_per_sample == round(0.028 / dt)
    ys, _, rot = _run(robot, ctrl, [p0 + STEP] * 30)
    want = EQ17.with_dc_gain(1.0).step(30)
    for axis in range(3):
        assert_allclose((ys[:, axis] - p0[axis]) / STEP[axis], want, atol=2e-4)
    # orientation held fixed in the world (tcp frame world-aligned) throughout
    assert np.max(np.abs(rot - np.eye(3))) < 1e-5


@pytest.mark.parametrize("interpolation", ["hermite", "linear"])
def test_substeps_follow_the_reference(robot, interpolation):
    ctrl = CartesianPositionController(robot, interpolation=interpolation)
    ctrl.configure_physics()
    p0 = np.array(WORK_TCP)
    ctrl.reset(p0)
    cid = robot.cid
    sub, refs = [], []
    for _ in range(8):
        ctrl.set_setpoint(p0 + STEP)
        n = ctrl.substeps_per_sample
        for i in range(n):
            ctrl.substep()
            pb.stepSimulation(physicsClientId=cid)
            sub.append(robot.tcp_position())
            refs.append(ctrl.reference_at((i + 1) / n))
        assert_allclose(refs[-1], ctrl.reference, atol=1e-12)  # segment ends on r(k+1)
    sub = np.array(sub)
    assert_allclose(sub, np.array(refs), atol=1e-6)
    # the Hermite path has no velocity jumps at the sample instants (the linear one has)
    acc = np.max(np.abs(np.diff(np.array(refs)[:, 0], 2))) / ctrl.physics_dt**2
    if interpolation == "hermite":
        assert acc < 30.0
    else:
        assert acc > 100.0


def test_reset_puts_arm_at_rest(robot):
    ctrl = CartesianPositionController(robot)
    ctrl.configure_physics()
    xyz = np.add(WORK_TCP, (0.05, -0.08, 0.02))
    ctrl.reset(xyz)
    assert_allclose(robot.tcp_position(), xyz, atol=1e-6)
    assert_allclose(robot.joint_velocities(), 0.0)
    ys, _, _ = _run(robot, ctrl, [xyz] * 20)  # holding the set-point: nothing moves
    assert np.max(np.abs(ys - xyz)) < 1e-6


def test_contact_force_barely_deflects(robot):
    """A 58 N push at the roller (the scale of the contact forces) moves the tcp < 2 um."""
    ctrl = CartesianPositionController(robot)
    ctrl.configure_physics()
    p0 = np.array(WORK_TCP)
    ctrl.reset(p0)
    ys, _, _ = _run(robot, ctrl, [p0] * 20, force=(50.0, 30.0, 0.0))
    assert np.max(np.linalg.norm(ys - p0, axis=1)) < 2e-6


def test_custom_model_from_plant_mapping(robot):
    first_order = DiscreteTF((0.5,), (1.0, -0.5), 0.028)
    ctrl = CartesianPositionController(robot, model=first_order.to_mapping())
    ctrl.configure_physics()
    p0 = np.array(WORK_TCP)
    ctrl.reset(p0)
    ys, _, _ = _run(robot, ctrl, [p0 + STEP] * 10)
    assert_allclose((ys[:, 0] - p0[0]) / STEP[0], 1 - 0.5 ** np.arange(10), atol=2e-4)


def test_bad_use_is_refused(robot):
    with pytest.raises(CosimError, match="integer multiple"):
        CartesianPositionController(robot, T=0.028, physics_dt=0.003)
    with pytest.raises(CosimError, match="sample period"):
        CartesianPositionController(robot, model=DiscreteTF((0.5,), (1.0, -0.5), 0.01))
    with pytest.raises(CosimError, match="stable"):
        CartesianPositionController(robot, model=DiscreteTF((0.5,), (1.0, -1.5), 0.028))
    with pytest.raises(CosimError, match="strictly proper"):
        CartesianPositionController(robot, model=DiscreteTF((0.5, 0.0), (1.0, -0.5), 0.028))
    with pytest.raises(CosimError, match="rotation"):
        CartesianPositionController(robot, tcp_rotation=np.diag([1.0, 1.0, -1.0]))
    ctrl = CartesianPositionController(robot)
    with pytest.raises(RuntimeError, match="reset"):
        ctrl.set_setpoint(WORK_TCP)
    ctrl.reset(WORK_TCP)
    ctrl.set_setpoint(WORK_TCP)
    ctrl.substep()
    with pytest.raises(RuntimeError, match="sub-steps"):
        ctrl.set_setpoint(WORK_TCP)
    with pytest.raises(CosimError, match="finite"):
        for _ in range(ctrl.substeps_per_sample):
            ctrl.substep()
        ctrl.set_setpoint([np.nan, 0.0, 0.0])


def test_unreachable_setpoint_raises_cosim_error(robot):
    ctrl = CartesianPositionController(robot)
    ctrl.configure_physics()
    ctrl.reset(WORK_TCP)
    with pytest.raises(CosimError, match="reach"):
        ctrl.set_setpoint(np.add(WORK_TCP, (2.0, 0.0, 0.0)))
    with pytest.raises(CosimError, match="joint_"):  # reachable, but beyond a joint limit
        ctrl.set_setpoint((-0.6, 0.0, 0.3))


def test_robot_base_offset_is_respected():
    with pybullet_client() as cid:
        base = np.array([0.3, -0.2, 0.1])
        robot = Robot(cid, base_position=base)
        ctrl = CartesianPositionController(robot)
        ctrl.configure_physics()
        target = base + np.array(WORK_TCP)
        ctrl.reset(target)
        assert_allclose(robot.tcp_position(), target, atol=1e-6)
        ys, _, _ = _run(robot, ctrl, [target + STEP] * 25)
        assert_allclose(ys[-1], target + STEP, atol=2e-5)


def test_tilted_tool_orientation_is_held(robot):
    c, s = np.cos(0.2), np.sin(0.2)
    rot = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # tool tilted 0.2 rad about y
    ctrl = CartesianPositionController(robot, tcp_rotation=rot)
    p0 = np.array(WORK_TCP)
    ctrl.reset(p0)
    ys, _, rots = _run(robot, ctrl, [p0 + STEP] * 25)
    assert np.max(np.abs(rots - rot)) < 1e-5
    assert_allclose(ys[-1], p0 + STEP, atol=2e-5)
