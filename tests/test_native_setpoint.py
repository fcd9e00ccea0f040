"""The physical arm's set-point path in C (bullet_scene._native.setpoint) is pinned equal, bit for
bit, to the Python path it replaces (issue 16: a fast path must not change a table): the IK of
every branch with its 2*pi shift (Python's round half to even included), the joint limits, the
bookkeeping, the reference shaping, the joint read and the gravity feed-forward; and where it
does not apply it changes nothing and the Python path runs, with its own errors."""

import math

import numpy as np
import pytest

import bullet_scene.joint_servo as joint_servo
from bullet_scene import kinematics
from bullet_scene.arm_params import load_params
from bullet_scene.joint_servo import PhysicalArmController, native_setpoint
from bullet_scene.kinematics import WORK_TCP, IKConfig, ik_config, wrist_from_tcp
from bullet_scene.robot import Robot, pybullet_client
from bullet_scene.scene import Scene
from controllers.errors import CosimError

pytestmark = pytest.mark.skipif(native_setpoint is None, reason="the C set-point path was not built")


@pytest.fixture(scope="module")
def arm():
    """A physical arm reset at the working point (its joints are never stepped here)."""
    with pybullet_client() as cid:
        robot = Robot(cid, arm="physical")
        ctrl = PhysicalArmController(robot, load_params())
        ctrl.reset(WORK_TCP)
        yield robot, ctrl


_STATE = ("_setpoints", "_k", "_i", "_zi", "_ref_rows", "_gravity")


def _state(ctrl):
    # repr: every bit, -0.0 too; the set-points as floats whatever their container
    # and the references as floats whether the lists of the Python path or the C path's array
    return repr([{k: [float(v) for v in q] for k, q in ctrl._setpoints.items()}]
                + [np.asarray(v).tolist() if a == "_ref_rows" else v
                   for a, v in ((a, getattr(ctrl, a)) for a in _STATE[1:])])


def _restore(ctrl, saved):
    ctrl._setpoints = {k: list(q) for k, q in saved[0].items()}
    for name, value in zip(_STATE[1:], saved[1:], strict=True):
        setattr(ctrl, name, value)


def _both(ctrl, monkeypatch, xyz):
    """The set-point through the C path and, from the same state, through the Python path:
    ``(handled by C, state or error after C, state or error after Python)``."""
    saved = [dict(ctrl._setpoints)] + [getattr(ctrl, a) for a in _STATE[1:]]
    ctrl._i = ctrl.substeps_per_sample
    saved[2] = ctrl._i
    before = _state(ctrl)
    handled = native_setpoint(ctrl, xyz, None)
    if not handled:
        assert _state(ctrl) == before  # nothing changed: the Python path's turn
    out = []
    for native in (True, False):
        _restore(ctrl, saved)
        with monkeypatch.context() as m:
            if not native:
                m.setattr(joint_servo, "_arm_setpoint", None)
            try:
                ctrl.set_setpoint(xyz)
                out.append(_state(ctrl))
            except Exception as e:
                out.append(f"{type(e).__name__}: {e}")
    _restore(ctrl, saved)
    return handled, out[0], out[1]


@pytest.mark.parametrize("limits", ["real", "wide"])
def test_random_setpoints_of_every_branch_equal_the_python_path(arm, monkeypatch, limits):
    """~1,000 set-points over the working area and beyond (some unreachable), on all eight
    branches: the C path gives the Python path's state bit for bit, or hands over. Under the
    real limits most other branches' solutions are refused (the Python path's IKError); with
    the limits widened (both paths read kinematics' tables) every branch's IK runs in C."""
    _, ctrl = arm
    if limits == "wide":
        monkeypatch.setattr(kinematics, "_QLIM_LO", [-1e3] * 6)  # the Python path's
        monkeypatch.setattr(kinematics, "_QLIM_HI", [1e3] * 6)
        monkeypatch.setattr(kinematics, "CLOSED_FORM", kinematics.CLOSED_FORM._replace(
            qlim_lo=[-1e3] * 6, qlim_hi=[1e3] * 6))  # the compiled path's plan
    rng = np.random.default_rng(16)
    config, plan = ctrl._config, ctrl._native_plan
    handled = {}
    try:
        for right in (True, False):
            for up in (True, False):
                for wpos in (True, False):
                    ctrl._config = IKConfig(right, up, wpos)
                    ctrl._native_plan = ctrl._make_native_plan()
                    n = 0
                    for _ in range(64):
                        xyz = np.asarray(WORK_TCP) + rng.uniform(-0.35, 0.35, 3)
                        ok, c_out, py_out = _both(ctrl, monkeypatch, xyz)
                        assert c_out == py_out, xyz.tolist()
                        n += ok
                    handled[(right, up, wpos)] = n
    finally:
        ctrl._config, ctrl._native_plan = config, plan
    assert config == IKConfig(True, True, False)  # the working branch
    if limits == "real":
        assert handled[(True, True, False)] > 40, handled
    else:
        assert min(handled.values()) > 40, handled


def test_the_2pi_shift_rounds_half_to_even_as_python_does(arm, monkeypatch):
    """A previous set-point exactly half a turn from the closed form's joint 6 (its limits span
    532 deg, so both neighbours' turns are in reach): Python's round() gives 0 at +-0.5 (half to
    even; a round-half-away would shift by +-2 pi), and a whole turn shifts by 2 pi."""
    robot, ctrl = arm
    xyz = np.asarray(WORK_TCP) + np.array([0.01, -0.02, 0.0])
    t = ctrl._t_tcp.copy()
    t[:3, 3] = xyz - robot.base_position
    raw = ik_config(wrist_from_tcp(t), ctrl._config)[5]  # in (-pi, pi]: no shift from 0
    two_pi = 2.0 * math.pi
    prev = list(ctrl._setpoints[ctrl._k - 1])
    hits = 0
    for turns, shift in ((0.5, 0.0), (-0.5, 0.0), (1.0, two_pi)):
        ref = raw + turns * two_pi
        for _ in range(200):  # the nearest float whose difference is exactly that many turns
            if (ref - raw) / two_pi == turns:
                break
            ref = math.nextafter(ref, math.inf if (ref - raw) / two_pi < turns else -math.inf)
        if (ref - raw) / two_pi != turns:
            continue
        hits += 1
        ctrl._setpoints[ctrl._k - 1] = [*prev[:5], ref]
        ok, c_out, py_out = _both(ctrl, monkeypatch, xyz)
        assert ok and c_out == py_out
        ctrl._i = ctrl.substeps_per_sample
        k = ctrl._k
        assert native_setpoint(ctrl, xyz, None)
        assert ctrl._setpoints[k][5] == raw + shift
        ctrl._setpoints = {-1: prev}
        ctrl._k = 0
    assert hits >= 2


def test_a_run_of_setpoints_with_the_servo_between_them(arm, monkeypatch):
    """Consecutive set-points with the sub-steps between them (the bookkeeping drops the old
    set-points, the references span three): the same state after each, C or Python."""
    robot, ctrl = arm
    states = []
    for native in (True, False):
        ctrl.reset(WORK_TCP)
        with monkeypatch.context() as m:
            if not native:
                m.setattr(joint_servo, "_arm_setpoint", None)
            got = []
            for k in range(12):
                ctrl.set_setpoint(np.asarray(WORK_TCP) + np.array([0.001 * k, -0.0005 * k, 0.0]))
                for _ in range(ctrl.substeps_per_sample):
                    ctrl.substep()
                    robot.pb.stepSimulation(physicsClientId=robot.cid)
                got.append(_state(ctrl) + repr(ctrl._last_tau))
        states.append(got)
    assert states[0] == states[1]
    assert len(ctrl._setpoints) <= 4  # the old ones were dropped


@pytest.mark.parametrize(("xyz", "error"), [
    ((0.60, 0.0, 2.0), "wrist centre out of reach"),
    ((0.0, 0.0, 0.3), "wrist centre too close"),
    ((0.1, 0.2, 0.3), "needs joint_3 = -239.4 deg, beyond its limits"),
    ((-0.3, 0.1, 0.3), "needs joint_1 = 189.9 deg, beyond its limits"),
    ((float("nan"), 0.0, 0.3), "set-point must be finite"),
    ((0.60, float("inf"), 0.3), "set-point must be finite"),
])
def test_errors_are_the_python_paths(arm, monkeypatch, xyz, error):
    _, ctrl = arm
    ok, c_out, py_out = _both(ctrl, monkeypatch, np.array(xyz))
    assert not ok
    assert c_out == py_out
    assert error in c_out


def test_order_checks_and_the_python_forms_asked_for(monkeypatch):
    params = load_params()
    with pybullet_client() as cid:
        ctrl = PhysicalArmController(Robot(cid, arm="physical"), params)
        assert not native_setpoint(ctrl, np.array(WORK_TCP), None)  # before reset()
        with pytest.raises(RuntimeError, match="reset"):
            ctrl.set_setpoint(WORK_TCP)
        ctrl.reset(WORK_TCP)
        assert ctrl._native_plan is not None
        assert native_setpoint(ctrl, np.array(WORK_TCP), None)
        assert not native_setpoint(ctrl, np.array(WORK_TCP), None)  # the sub-steps not done
        with pytest.raises(RuntimeError, match="sub-steps"):
            ctrl.set_setpoint(WORK_TCP)
        ctrl._i = ctrl.substeps_per_sample
        # what the C path does not read hands over: other shapes, dtypes, containers
        for xyz in ([0.6, 0.0], np.array(WORK_TCP, dtype=np.float32), np.array([WORK_TCP] * 2),
                    "abc", (0.6, 0, 0.3)):
            assert not native_setpoint(ctrl, xyz, None)
        assert native_setpoint(ctrl, list(WORK_TCP), None)
        ctrl._i = ctrl.substeps_per_sample
        ctrl.native = None  # the Python forms asked for
        assert not native_setpoint(ctrl, np.array(WORK_TCP), None)
        ctrl.set_setpoint(WORK_TCP)
        # another tcp rotation: no plan (numpy's wrist pose product is not exact then)
        rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        ctrl = PhysicalArmController(Robot(cid, arm="physical"), params, tcp_rotation=rz)
        ctrl.reset(WORK_TCP)
        assert ctrl._native_plan is None
        ctrl.set_setpoint(WORK_TCP)


@pytest.mark.parametrize("xyz", [(0.0, 0.5, 0.3), (-0.0, 0.5, 0.3), (0.6, 0.0, 0.3),
                                 (0.6, -0.0, 0.3), (0.5, 0.1, -0.24555)])
def test_zero_wrist_coordinates_take_numpys_sign(arm, monkeypatch, xyz):
    """A wrist coordinate of exactly zero (+0.0 or -0.0 asked for; z where the tool offset
    cancels it): its sign (atan2 sees it) is the one numpy's product gives."""
    _, ctrl = arm
    ok, c_out, py_out = _both(ctrl, monkeypatch, np.array(xyz))
    assert c_out == py_out
    assert ok == ("joint_" not in c_out)


def test_the_scene_takes_the_c_path_and_keeps_its_own_errors(monkeypatch):
    calls = []
    with Scene("straight", arm="physical") as scene:
        with pytest.raises(CosimError, match="reset"):
            scene.set_setpoint((0.6, 0.0))
        start = scene.start_position(s=0.05, gap=0.001)
        scene.reset(start)
        ctrl = scene.controller
        monkeypatch.setattr(PhysicalArmController, "ik", lambda self, xyz: calls.append(xyz))
        scene.set_setpoint(start)
        assert calls == [] and ctrl._i == 0  # in C, the Python IK not called
        scene.advance_sample()
        with pytest.raises(CosimError, match="2 finite numbers"):
            scene.set_setpoint((float("nan"), 0.0))
        with pytest.raises(CosimError, match="2 finite numbers"):
            scene.set_setpoint((0.6,))
        monkeypatch.undo()
        scene.set_setpoint(start)
        with pytest.raises(RuntimeError, match="sub-steps"):
            scene.set_setpoint(start)
        scene.advance_sample()
        # a controller patched on the instance (a timer, a spy) is called, not bypassed
        seen = []
        orig = ctrl.set_setpoint
        ctrl.set_setpoint = lambda xyz: (seen.append(xyz), orig(xyz))
        scene.set_setpoint(start)
        assert len(seen) == 1 and ctrl._i == 0


def test_the_compiled_loop_reads_the_references_as_lists_or_the_array():
    """The sub-step loop reads the C path's array of references as it reads the Python path's
    lists (the same torques and integral, bit for bit), and refuses other arrays."""
    from bullet_scene._native.substeps import run_substeps

    rng = np.random.default_rng(7)
    rows = rng.normal(size=(4, 6))
    st = [(0.1 * j, 0.01 * j, (0.0,) * 6, 0.0) for j in range(6)]

    def servo(r, ie):
        return (lambda b, j, physicsClientId: st, lambda *a, **k: None, 0, list(range(6)), 2, r,
                1, [10.0] * 6, 20.0, 5.0, ie, [0.5] * 6, [100.0] * 6, 0.001, None)

    out = []
    for r in (rows.tolist(), rows):
        ie = [0.0] * 6
        tau, _ = run_substeps(5, servo(r, ie), None, None, lambda physicsClientId: None, 0)
        out.append(repr((tau, ie)))
    assert out[0] == out[1]
    for bad in (rows.astype(np.float32), rows[:, :5].copy(), rows[:, ::2], np.zeros((0, 6))):
        with pytest.raises(TypeError, match="ref_rows must be"):
            run_substeps(1, servo(bad, [0.0] * 6), None, None, lambda physicsClientId: None, 0)


def test_a_scene_without_the_module_runs_the_python_path_to_the_same_bits(monkeypatch):
    """The module not built (both entries None, as the optional build leaves them): the scene
    and the controller take the Python path, and a short run ends in the same bits."""
    import bullet_scene.scene as scene_module

    got = []
    for built in (True, False):
        with monkeypatch.context() as m:
            if not built:
                m.setattr(scene_module, "native_setpoint", None)
                m.setattr(joint_servo, "_arm_setpoint", None)
            with Scene("straight", arm="physical") as scene:
                start = scene.start_position(s=0.05, gap=0.001)
                scene.reset(start)
                for k in range(10):
                    scene.set_setpoint(start + np.array([0.0005 * k, -0.0002 * k]))
                    scene.advance_sample()
                got.append(_state(scene.controller) + repr(scene.tcp_position().tolist()))
    assert got[0] == got[1]
