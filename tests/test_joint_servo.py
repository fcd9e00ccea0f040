"""The physical arm: rotor inertia on the links, drive friction, the torque-driven joint servo."""

import json

import numpy as np
import pybullet as pb
import pytest

from bullet_scene import sysid
from bullet_scene.arm_params import DEFAULT_PARAMS_FILE, load_params, params_digest
from bullet_scene.arm_stiffness import contact_stiffness_for_total, pd_compliance
from bullet_scene.joint_servo import GEAR, PhysicalArmController, friction_torque
from bullet_scene.kinematics import Q_WORK, WORK_TCP
from bullet_scene.puma560_data import MOTORS
from bullet_scene.robot import Robot, pybullet_client
from bullet_scene.urdf import urdf_text
from controllers.errors import CosimError

T, N = 0.028, 28
ROTOR = np.array([m.G ** 2 * m.Jm for m in MOTORS])


def _mass(arm: str, q=Q_WORK) -> np.ndarray:
    with pybullet_client() as cid:
        r = Robot(cid, arm=arm)
        return np.asarray(pb.calculateMassMatrix(r.body, list(q), physicsClientId=cid))


def test_physical_urdf_carries_the_reflected_rotor_inertia():
    assert urdf_text("ideal") != urdf_text("physical")
    extra = np.diag(_mass("physical") - _mass("ideal"))
    # every joint gains at least its own G^2 Jm (Corke's data) ...
    assert np.all(extra >= ROTOR * (1 - 1e-6)), extra
    # ... and the wrist joints, whose links weigh almost nothing, are rotor-dominated: the
    # extra inertia of joints 5 and 6 is their rotor's within 10 % (the URDF approximation
    # adds joint 6's rotor to joint 5 when their axes are not parallel, see urdf.py)
    assert np.allclose(extra[4:], ROTOR[4:], rtol=0.1)
    # the approximation's side effect on joint 1 stays below 40 % of its physical inertia
    m_phys = np.diag(_mass("ideal")) + ROTOR
    assert extra[0] - ROTOR[0] < 0.4 * m_phys[0]


def test_rotor_inertia_slows_a_torque_step_as_a_rotor_should():
    """A torque pulse on joint 6 (tool down, free): q'' = (M^-1 tau)_6, M holding G^2 Jm."""
    acc = {}
    for arm in ("ideal", "physical"):
        with pybullet_client(gravity=0.0) as cid:
            r = Robot(cid, arm=arm)
            r.reset_joints(Q_WORK)
            pb.setPhysicsEngineParameter(fixedTimeStep=1e-3, physicsClientId=cid)
            tau = [0.0] * 5 + [0.01]
            pb.setJointMotorControlArray(r.body, r.arm_joints, pb.TORQUE_CONTROL, forces=tau,
                                         physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
            acc[arm] = r.joint_velocities()[5] / 1e-3
    expected = np.linalg.solve(_mass("physical"), [0.0] * 5 + [0.01])[5]
    assert acc["physical"] == pytest.approx(expected, rel=0.02)
    assert acc["ideal"] > 100 * acc["physical"]


def test_friction_opposes_motion_asymmetric_and_regularised():
    w_s = 3.0
    qd = np.array([0.5, -0.5, 0.5, -0.5, 0.5, -0.5])
    tau = friction_torque(qd, w_s)
    assert np.all(tau * qd < 0)
    # far above w_s: G (B w + Tc) with the tabulated Tc of the motor's direction
    w = GEAR * qd
    tc = np.where(w >= 0, [m.Tc[0] for m in MOTORS], [m.Tc[1] for m in MOTORS])
    expected = -GEAR * (np.array([m.B for m in MOTORS]) * w + tc * np.abs(np.tanh(w / w_s)))
    assert np.allclose(tau, expected)
    # asymmetry: joint 1 (G < 0) moving + turns its motor - (Tc- = 0.435 N m), moving - uses Tc+
    fast = np.zeros(6)
    fast[0] = 1.0
    plus, minus = friction_torque(fast, w_s)[0], friction_torque(-fast, w_s)[0]
    assert abs(plus) != pytest.approx(abs(minus), rel=0.01)
    assert np.allclose(friction_torque(np.zeros(6), w_s), 0.0)


@pytest.fixture(scope="module")
def params():
    return load_params()


def _arm(cid, params, **kw):
    robot = Robot(cid, arm="physical")
    return robot, PhysicalArmController(robot, params, **kw)


def _drive(robot, ctrl, cid, setpoints):
    ys = []
    for sp in setpoints:
        ys.append(robot.tcp_position())
        ctrl.set_setpoint(sp)
        for _ in range(ctrl.substeps_per_sample):
            ctrl.substep()
            pb.stepSimulation(physicsClientId=cid)
    return np.array(ys)


def test_holds_its_pose_at_rest_torque_controlled(params):
    with pybullet_client() as cid:
        robot, ctrl = _arm(cid, params)
        c = np.array(WORK_TCP)
        ctrl.reset(c)
        ys = _drive(robot, ctrl, cid, [c] * 20)
        assert np.abs(ys - c).max() < 1e-6
        # no step-to-step oscillation of the velocity loop (a limit cycle shows up here)
        assert np.abs(robot.joint_velocities()).max() < 1e-5
        # gravity is carried by the servo's torque (TORQUE_CONTROL; pybullet's motors are off)
        assert ctrl.last_torque[1] == pytest.approx(ctrl._gravity[1], rel=1e-3)
        assert ctrl.last_torque[1] > 20.0


def test_step_response_latency_and_final_value(params):
    with pybullet_client() as cid:
        robot, ctrl = _arm(cid, params)
        c = np.array(WORK_TCP)
        ctrl.reset(c)
        ys = _drive(robot, ctrl, cid, [c] * 2 + [c + np.array([0.002, 0.0, 0.0])] * 40)[2:, 0] - c[0]
    s = ys / 0.002
    assert abs(s[1]) < 0.05  # the latency: one sample later almost nothing has arrived
    assert 0.3 < s[3] < 0.9
    assert abs(s[-1] - 1.0) < 0.005
    # the same shape as eq. (17)'s step (the calibration's target, loosely here)
    assert np.sqrt(np.mean((s[:40] - sysid.EQ17.step(40)) ** 2)) < 0.1


def test_friction_slows_slow_motion(params):
    """Tracking a 5 mm/s ramp (no integral action): the drive friction adds a lag of about
    Tc / K_joint (~10 um here) that the frictionless arm lacks."""
    lag = {}
    for fr in (True, False):
        p = params.with_(friction=fr, integral_gain_per_s2=0.0)
        with pybullet_client() as cid:
            robot, ctrl = _arm(cid, p)
            c = np.array(WORK_TCP)
            ctrl.reset(c)
            sps = [c + np.array([0.0, 0.005 * T * k, 0.0]) for k in range(30)]
            ys = _drive(robot, ctrl, cid, sps)
            lag[fr] = float(sps[-1][1] - ys[-1][1])
    assert 3e-6 < lag[True] - lag[False] < 50e-6, lag


def test_refuses_early_setpoint_and_the_ideal_robot(params):
    with pybullet_client() as cid:
        _, ctrl = _arm(cid, params)
        with pytest.raises(RuntimeError, match="reset"):
            ctrl.set_setpoint(WORK_TCP)
        ctrl.reset(WORK_TCP)
        ctrl.set_setpoint(WORK_TCP)
        with pytest.raises(RuntimeError, match="sub-steps"):
            ctrl.set_setpoint(WORK_TCP)
        with pytest.raises(CosimError, match="arm='physical'"):
            PhysicalArmController(Robot(cid, base_position=(2, 0, 0)), params)


def test_identified_arm_meets_the_eq17_targets(params):
    ident = sysid.identify(seed=0, duration=12.0, arm="physical", arm_params=params)
    d = ident.to_dict()
    assert d["arm"] == "physical"
    assert ident.ok, {k: d["axes"][k]["targets_met"] for k in ("x", "y")}


def test_identification_converges_with_the_physics_step(params):
    conv = sysid.convergence(seed=0, duration=8.0, arm="physical", arm_params=params)
    assert conv["ok"], conv


def test_series_stiffness_and_pd_compliance(params):
    assert contact_stiffness_for_total(13850.0, 0.0) == 13850.0
    k = contact_stiffness_for_total(13850.0, 10e-6)
    assert 1 / (1 / k + 10e-6) == pytest.approx(13850.0)
    with pytest.raises(CosimError, match="no room"):
        contact_stiffness_for_total(13850.0, 1e-3)
    with pybullet_client() as cid:
        robot, ctrl = _arm(cid, params)
        q = ctrl.ik(np.array([0.448, -0.05, 0.30]))
        c_pd = pd_compliance(robot, params, q, (1.0, 0.0))
    assert 1e-6 < c_pd < 30e-6  # stiffer than the contact (72 um/N), softer than rigid


def test_parameter_file_errors_are_one_line(tmp_path):
    with pytest.raises(CosimError, match="cannot read"):
        load_params(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(CosimError, match="not valid JSON"):
        load_params(bad)
    d = json.loads(DEFAULT_PARAMS_FILE.read_text())
    d["position_gain_per_s"] = -1
    bad.write_text(json.dumps(d))
    with pytest.raises(CosimError, match="position_gain_per_s must be"):
        load_params(bad)
    d = json.loads(DEFAULT_PARAMS_FILE.read_text())
    d["surprise"] = 1
    bad.write_text(json.dumps(d))
    with pytest.raises(CosimError, match="unknown key"):
        load_params(bad)
    p = load_params()
    again = tmp_path / "again.json"
    again.write_text(p.to_json())
    assert load_params(again) == p
    assert len(params_digest(DEFAULT_PARAMS_FILE)) == 64


def test_cli_bad_arm_params_exit_2_nothing_written(tmp_path, capsys):
    from cosim.cli import main

    out = tmp_path / "r.csv"
    code = main(["run", "--arm-params", str(tmp_path / "nope.json"), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "nope.json" in err[0]
    assert not out.exists()
    code = main(["run", "--arm", "ideal", "--arm-params", str(DEFAULT_PARAMS_FILE),
                 "--out", str(out)])
    assert code == 2 and not out.exists()


def test_sidecar_names_the_arm_and_its_parameter_digest(tmp_path):
    from cosim.config import RunConfig
    from cosim.runner import execute

    out = tmp_path / "r.csv"
    execute(RunConfig(contour="straight", duration=0.2, noise_model="white", noise=0.0), out)
    arm = json.loads(out.with_suffix(".json").read_text())["arm"]
    assert arm == {"name": "physical", "params_file": str(DEFAULT_PARAMS_FILE),
                   "sha256": params_digest(DEFAULT_PARAMS_FILE)}
    execute(RunConfig(contour="straight", duration=0.2, noise_model="white", noise=0.0, arm="ideal"), out)
    assert json.loads(out.with_suffix(".json").read_text())["arm"]["name"] == "ideal"
