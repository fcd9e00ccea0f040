"""The compiled sub-step loop (bullet_scene.native_loop) and the physical arm's reference
shaping in C (bullet_scene._native.servo.servo_refs) are pinned equal, bit for bit, to the
Python forms they replace (issue 16: a fast path must not change a table), and their error
handling."""

import math

import numpy as np
import pytest
from bullet_scene._native.servo import servo_refs
from bullet_scene._native.substeps import run_plan, run_substeps, substeps_plan

import bullet_scene.native_loop as native_loop
from bullet_scene.edges import ArcFloats, Corner, SegmentFloats
from bullet_scene.scene import Scene


def test_the_compiled_loop_was_built_and_is_used_for_our_own_parts():
    assert native_loop.NATIVE
    for arm in ("physical", "ideal"):
        with Scene("straight", arm=arm) as scene:
            assert native_loop.native_substeps(scene) is not None
            scene.contact.apply = scene.contact.apply  # patched on the instance (a timer)
            assert native_loop.native_substeps(scene) is None
    with Scene("straight", arm="physical") as scene:
        scene.controller.native = None  # the Python torque law asked for: the Python loop
        assert native_loop.native_substeps(scene) is None


def _state(scene):
    robot = scene.robot
    st = robot.pb.getJointStates(robot.body, robot.arm_joints, physicsClientId=robot.cid)
    ctrl, model = scene.controller, scene.contact.model
    servo = ((list(ctrl._ie), list(ctrl._last_tau), ctrl._i)
             if hasattr(ctrl, "_ie") else (ctrl._i,))
    return ([s[:2] for s in st], list(scene.contact.last), servo, model._ref,
            list(model._cand), scene.tcp_position().tolist())


CASES = [
    ("straight", "physical", {}),
    ("step", "physical", {"roller_friction": 0.0019}),  # convex corner, rolling friction
    ("step-concave", "physical", {"friction": 0.2, "damping": 30.0}),  # two contacts, sliding
    ("curved", "physical", {}),  # arcs
    ("curved-concave", "ideal", {"roller_friction": 0.0019}),  # the ideal arm's Python substep
]


@pytest.mark.parametrize(("contour", "arm", "settings"), CASES,
                         ids=[f"{c}-{a}-{','.join(s) or 'k'}" for c, a, s in CASES])
def test_the_compiled_loop_equals_the_python_loop_bit_for_bit(monkeypatch, contour, arm, settings):
    """Two identical scenes, one stepped by the C loop and one by the Python loop, through
    free space, into the edge and along it across its feature (corner, arc): after every
    sample the joint states, torques, error integral, contacts and candidate features are
    identical."""
    scenes = [Scene(contour, arm=arm, **settings) for _ in range(2)]
    if arm == "physical":  # all of the Python form: torque law and reference shaping too
        scenes[1].controller.native = None
    try:
        s0 = 0.1 if contour.startswith("step") else 0.05
        for scene in scenes:
            scene.reset(scene.start_position(s=s0, gap=0.001))
        wp = scenes[0].workpiece
        contacts = 0
        for k in range(36):
            s = s0 + 0.0015 * max(0, k - 6)
            xy = wp.point_at(s) - wp.normal_at(s) * (scenes[0].contact_model.radius - 0.0008)
            got = []
            for scene, native in zip(scenes, (True, False), strict=True):
                with monkeypatch.context() as m:
                    if not native:
                        m.setattr(native_loop, "_run_substeps", None)
                    scene.set_setpoint(xy)
                    scene.advance_sample()
                got.append(_state(scene))
            assert repr(got[0]) == repr(got[1]), f"sample {k}"  # repr: -0.0 too
            contacts += len(got[0][1])
        assert contacts > 30  # the contact law ran, not only free space
    finally:
        for scene in scenes:
            scene.close()


def _servo(get_states=None, ie=None, fric=None, rows=None):
    st = [(0.1 * j, 0.01 * j, (0.0,) * 6, 0.0) for j in range(6)]
    return (get_states or (lambda b, j, physicsClientId: st), lambda *a, **k: None, 0,
            list(range(6)), 2, rows if rows is not None else [[0.1] * 6] * 3, 0, [10.0] * 6,
            20.0, 0.0, [0.0] * 6 if ie is None else ie, [0.0] * 6, [100.0] * 6, 0.001, fric)


def _contact(cand, reselect=None, ref=(0.4505, 0.0)):
    pos = (None,) * 4 + ((0.4505, 0.0, 0.3), None, (0.0, -0.02, 0.0))
    return (lambda *a: pos, lambda *a, **k: None, 0, 7, 7, 2, True, 13850.0, 0.0, 0.0019, 1e-3,
            0.01, 0.96, 5e-3, ref, cand, reselect, (SegmentFloats, ArcFloats, Corner), math.hypot)


def _step(physicsClientId):
    return None


def test_the_compiled_loop_rejects_bad_input_with_clear_errors():
    with pytest.raises(TypeError, match="ie must be a list of 6"):
        run_substeps(1, _servo(ie=[0.0] * 5), None, None, _step, 0)
    with pytest.raises(TypeError, match="ref_rows"):
        run_substeps(1, _servo(rows=[]), None, None, _step, 0)
    with pytest.raises(ValueError, match="states must have 6 items"):
        run_substeps(1, _servo(get_states=lambda b, j, physicsClientId: [(0.0, 0.0)] * 5),
                     None, None, _step, 0)
    bad_buf = ([1.0] * 6, [0.0] * 6, [0.0] * 6, [0.0] * 6, 1.0, np.tanh, np.zeros(5))
    with pytest.raises(TypeError, match="float64 array of 6"):
        run_substeps(1, _servo(fric=bad_buf), None, None, _step, 0)
    with pytest.raises(TypeError, match="substep must be callable"):
        run_substeps(1, None, None, None, _step, 0)
    with pytest.raises(TypeError, match="reselect must return a list"):
        run_substeps(1, None, lambda: None, _contact([], lambda x, y: (), ref=None), _step, 0)
    with pytest.raises(TypeError, match="real number"):
        run_substeps(1, None, lambda: None, _contact([SegmentFloats(0.0, 0.0, 1.0, 0.0, 0.0, "x")]),
                     _step, 0)


def test_the_compiled_loop_passes_errors_through_and_keeps_the_integral():
    """An exception of a pybullet call ends the loop with it; the error integral is left as
    far as the steps got (as the Python loop leaves it)."""
    ie = [0.0] * 6
    calls = []

    def step(physicsClientId):
        calls.append(physicsClientId)
        if len(calls) == 2:
            raise RuntimeError("physics server gone")

    with pytest.raises(RuntimeError, match="physics server gone"):
        run_substeps(5, _servo(ie=ie), None, None, step, 3)
    assert calls == [3, 3]
    e = [0.1 - 0.1 * j for j in range(6)]  # ref - q, far from saturation
    assert ie == [0.0 + 0.001 * e[j] + 0.001 * e[j] for j in range(6)]


class _Line:
    """A feature of a type the C loop does not know: it answers through interior()."""

    def interior(self, x, y):
        return SegmentFloats(0.46, 0.1, 0.0, -1.0, -math.inf, math.inf).interior(x, y)


def test_other_features_answer_through_their_interior():
    seg = SegmentFloats(0.46, 0.1, 0.0, -1.0, -math.inf, math.inf)
    got = [run_substeps(1, None, lambda: None, _contact([f]), _step, 0)[1]
           for f in (seg, _Line())]
    assert got[0] == got[1] and len(got[0]) == 1


def test_the_compiled_reference_shaping_equals_numpy_and_lfilter_bit_for_bit():
    """servo_refs against PhysicalArmController._shaped (np.stack, fancy indexing,
    scipy.signal.lfilter) over random set-points, delays, filter constants and states."""
    rng = np.random.default_rng(16)
    with Scene("straight", arm="physical") as scene:
        ctrl = scene.controller
        for _ in range(300):
            n = int(rng.integers(1, 40))
            ctrl.substeps_per_sample = n
            beta = math.exp(-1e-3 / rng.uniform(1e-4, 0.05))
            ctrl._sb, ctrl._sa = np.array([1.0 - beta]), np.array([1.0, -beta])
            ctrl._zi = rng.normal(size=6).tolist()
            t0 = int(rng.integers(0, 5)) * n - int(rng.integers(0, 2 * n))
            j0, j1 = t0 // n, (t0 + n - 1) // n
            rows = [rng.normal(size=6) * 10 ** rng.uniform(-3, 1) for _ in range(j1 - j0 + 2)]
            want = ctrl._shaped(rows, t0, j0)
            got = servo_refs([r.tolist() for r in rows], t0, n, ctrl._zi, 1.0 - beta, -beta)
            assert repr(got) == repr(want)


def test_the_compiled_reference_shaping_rejects_bad_input():
    row = [0.0] * 6
    with pytest.raises(ValueError, match=r"rows must hold the 2 set-points -1\.\.0"):
        servo_refs([row], 0, 28, row, 0.5, -0.5)
    with pytest.raises(ValueError, match="n must be >= 1"):
        servo_refs([row, row], 0, 0, row, 0.5, -0.5)
    with pytest.raises(ValueError, match="zi must have 6 items"):
        servo_refs([row, row], 0, 28, [0.0] * 5, 0.5, -0.5)
    with pytest.raises(ValueError, match="set-point must have 6 items"):
        servo_refs([row, [0.0] * 7], 0, 28, row, 0.5, -0.5)
    with pytest.raises(TypeError, match="rows must be a list"):
        servo_refs((row, row), 0, 28, row, 0.5, -0.5)


@pytest.mark.parametrize(("contour", "settings"), [
    ("straight", {}), ("step", {"roller_friction": 0.0019}),
    ("step-concave", {"friction": 0.2, "damping": 30.0}), ("curved", {})])
def test_the_compiled_contact_force_equals_the_contact_law(contour, settings):
    """The truth probe's force (Scene.true_force) by the compiled contact law: at 300 roller
    centres round the edge's features, moving or not, the same total force bit for bit as
    EdgeContact.force, and the same candidate features left selected."""
    rng = np.random.default_rng(11)
    scenes = [Scene(contour, arm="ideal", **settings) for _ in range(2)]
    try:
        wp = scenes[0].workpiece
        r = scenes[0].roller_radius
        for i in range(300):
            s = rng.uniform(0.0, min(wp.length, 0.2))
            xy = wp.point_at(s) + (r + rng.normal(0.0, 5e-4)) * wp.normal_at(s)
            v = rng.normal(0.0, 0.02, 2) if i % 2 else np.zeros(2)
            a = native_loop.native_contact_force(scenes[0].contact, xy[0], xy[1], v[0], v[1])
            b = scenes[1].contact_model.force(xy, v)
            assert repr(list(a)) == repr(b.tolist()), i
            m0, m1 = scenes[0].contact_model, scenes[1].contact_model
            assert m0._ref == m1._ref and m0._cand == m1._cand
        # a wrapped contact (a timer): not the project's own class, no compiled answer
        scenes[0].contact.apply = scenes[0].contact.apply
        assert native_loop.native_contact_force(scenes[0].contact, 0.0, 0.0, 0.0, 0.0) is None
    finally:
        for sc in scenes:
            sc.close()


def test_contact_force_error_handling():
    from bullet_scene._native.substeps import contact_force

    with pytest.raises(TypeError):
        contact_force((), 0.0, 0.0, 0.0, 0.0)  # not a contact tuple
    with Scene("straight", arm="ideal") as scene:
        args = list(native_loop._contact_args(scene.contact))
        args[15] = ("not", "a list")  # the candidate features
        with pytest.raises(TypeError, match="cand must be a list"):
            contact_force(tuple(args), 0.0, 0.0, 0.0, 0.0)
        args = list(native_loop._contact_args(scene.contact))
        args[14] = None  # no reference: the law re-selects, and a failing re-selection raises
        args[16] = lambda x, y: 1 / 0
        with pytest.raises(ZeroDivisionError):
            contact_force(tuple(args), 0.45, 0.0, 0.0, 0.0)


def test_a_plan_runs_the_loop_of_its_tuples():
    """run_plan over substeps_plan(servo, contact, ...) with the tuples' state is run_substeps
    of the same tuples: the same torques, contacts and integral; its state comes from its
    arguments (the servo's step index, references, integral, gravity; the contact's switch,
    reference point and candidates), its constants from the plan."""
    cand = [SegmentFloats(0.46, -1.0, 0.0, 1.0, 0.0, 2.0)]
    ie_a, ie_b = [0.0] * 6, [0.0] * 6
    out_a = run_substeps(3, _servo(ie=ie_a), None, _contact(cand), _step, 0)
    plan = substeps_plan(_servo(ie=[9.0] * 6), _contact([]), _step, 0)
    rows = [[0.1] * 6] * 3
    out_b = run_plan(plan, 3, None, 0, rows, ie_b, [0.0] * 6, True, (0.4505, 0.0), cand)
    assert repr(out_a) == repr(out_b) and out_a[1]  # in contact
    assert ie_a == ie_b
    assert run_plan(plan, 3, None, 0, rows, ie_b, [0.0] * 6, False, None, cand)[1] is None
    with pytest.raises(TypeError, match="10 arguments"):
        run_plan(plan, 3)
    with pytest.raises(TypeError, match="ie must be a list of 6"):
        run_plan(plan, 1, None, 0, rows, [0.0] * 5, [0.0] * 6, True, None, cand)
    with pytest.raises(TypeError, match="cand must be a list"):
        run_plan(plan, 1, None, 0, rows, ie_b, [0.0] * 6, True, None, ())
    free = substeps_plan(None, None, _step, 0)  # the ideal arm's: its Python substep
    calls = []
    assert run_plan(free, 2, lambda: calls.append(1), 0, None, None, None, True, None,
                    []) == (None, None)
    assert calls == [1, 1]


def test_the_friction_calls_numpys_tanh_loop_as_numpys_call_does():
    """The compiled friction's tanh: numpy's own float64 loop called directly (where its probe
    found it equal to calling np.tanh) gives the torques of np.tanh called as a function (a
    stand-in that is not a ufunc), bit for bit, over joint speeds from rest to saturation,
    signed zeros included."""
    from bullet_scene._native.servo import servo_torques

    def tanh_call(a, out):  # not a numpy.ufunc: the compiled friction calls it
        return np.tanh(a, out)

    rng = np.random.default_rng(5)
    consts = ([6.0, 7.0, 5.0, 8.0, 9.0, 10.0], [0.01] * 6, [0.3] * 6, [0.2] * 6, 1.0)
    for k in range(300):
        qd = rng.normal(size=6) * 10.0 ** rng.integers(-6, 1) if k % 30 else np.array(
            [0.0, -0.0, 1e-300, -1e-300, 3.0, -3.0])
        st = [(0.0, float(v), (0.0,) * 6, 0.0) for v in qd]
        got = [servo_torques(st, [0.0] * 6, [1.0] * 6, 1.0, 0.0, [0.0] * 6, [0.0] * 6,
                             [1e9] * 6, 0.001, (*consts, fn, np.zeros(6)))
               for fn in (np.tanh, tanh_call)]
        assert repr(got[0]) == repr(got[1]), k
