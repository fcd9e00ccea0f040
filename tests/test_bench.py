"""``cosim bench``: the figures exist under their stable keys and are sane (no timing asserted);
its hooks (the pybullet proxy, the scene's part wrapper, the loop's factories) and public test
doubles do what they say."""

import json
import math

import numpy as np
import pytest

from cosim.bench import (
    PARTS,
    BenchOptions,
    CallRecorder,
    NullEstimator,
    NullWorld,
    Timed,
    Timers,
    format_table,
    record_run,
    replay,
    run_config,
)
from cosim.cli import main
from cosim.config import RunConfig
from cosim.master import run_loop

KEYS = ("overhead_ratio", "interface_overhead_ratio", "real_time_factor", "fmu_us_per_sample",
        "python_controller_us_per_sample", "master_vs_libcosim_ratio",
        "master_vs_libcosim_controller_ratio", "sweep_speedup_2_workers", "peak_rss_mb_60s",
        "breakdown_us_per_sample")


@pytest.fixture(scope="module")
def quick_json(tmp_path_factory):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        status = main(["bench", "--json", "--quick"])
    assert status == 0
    return json.loads(buf.getvalue())


def test_bench_json_has_the_stable_keys(quick_json):
    for key in (*KEYS, "reproduce_wall_s", "arm", "load_average_1min_end"):
        assert key in quick_json, key
    assert set(quick_json["breakdown_us_per_sample"]) == set(PARTS)
    assert quick_json["arm"] == "physical" and quick_json["reproduce_wall_s"] is None


def test_bench_figures_are_sane(quick_json):
    r = quick_json
    for key in KEYS[:-1]:
        assert math.isfinite(r[key]) and r[key] > 0, key
    assert r["overhead_ratio_cpu"] > 0 and r["overhead_ratio_contact_as_physics"] > 0
    assert r["overhead_ratio_contact_as_physics"] <= r["overhead_ratio"]
    # the interface floor is the physics floor plus the reading calls
    assert r["interface_overhead_ratio"] == pytest.approx(
        r["full_run_s"] / r["interface_floor_s"], rel=1e-2)
    assert r["replay_tcp_deviation_m"] == 0.0  # the replay reproduces the run exactly
    assert r["interface_replay_tcp_deviation_m"] == 0.0
    q = r["queries_per_sample"]
    # the physical arm's servo reads the joints before each of the 28 physics steps; the
    # penalty contact reads the roller as often; the sensors read once per sample
    assert q["getLinkState"] >= 28 and q["getJointStates"] >= 28
    assert q["rayTestBatch"] == pytest.approx(1.0, abs=0.05)
    assert r["interface_floor_ratio"] > 0 and r["python_floor_ratio"] > 0
    assert r["fmu_loop_ours_us_per_sample"] > 0 and r["fmu_loop_libcosim_us_per_sample"] > 0
    assert r["scene_replay_tcp_deviation_m"] == 0.0 and r["overhead_ratio_vs_scene"] > 0
    assert r["recorded_equals_timed_run"]
    # 28 sub-steps per advanced sample (the last sample ends the run) and 3 settling samples
    assert r["physics_steps"] == (r["samples"] - 1 + 3) * 28
    assert all(v >= 0 for v in r["breakdown_us_per_sample"].values())
    assert r["breakdown_us_per_sample"]["physics"] > 0
    assert len(r["scaling"]["vs_duration"]) == 2 and len(r["scaling"]["vs_np"]) == 2
    assert r["peak_rss_mb_60s"] < 4096
    assert 0 < r["sweep_2_worker_cpu_share"] <= 1.1 and 0 < r["sweep_1_worker_cpu_share"] <= 1.1
    # the machine's ceiling is measured beside the sweep, and the sweep is judged against it
    # (its value is the host's, a wall-clock ratio a test cannot bound: on a tiny --quick loop it
    # read 2.55 once, the 1-worker pass slowed by the host; what is checked is its making)
    assert r["machine_1_worker_s"] > 0 and r["machine_2_worker_s"] > 0
    assert r["machine_speedup_2_workers"] == pytest.approx(
        r["machine_1_worker_s"] / r["machine_2_worker_s"], rel=1e-2)  # (rounded)
    assert r["sweep_speedup_vs_machine"] == pytest.approx(
        r["sweep_speedup_2_workers"] / r["machine_speedup_2_workers"], rel=1e-2)  # (rounded)
    table = format_table(r)
    assert "full / interface floor" in table and "the two FMUs" in table


def test_bench_keys_stay_when_parts_are_skipped(capsys):
    assert main(["bench", "--json", "--quick", "--no-sweep", "--no-memory", "--no-fmu-loop",
                 "--arm", "ideal"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["sweep_speedup_2_workers"] is None and r["peak_rss_mb_60s"] is None
    assert r["master_vs_libcosim_ratio"] is None and r["arm"] == "ideal"
    assert r["overhead_ratio"] > 0 and r["replay_tcp_deviation_m"] == 0.0
    assert "getJointStates" not in r["queries_per_sample"]  # the ideal arm's servo is pybullet's
    assert "master / libcosim, the two FMUs" not in format_table(r)


def test_bench_rejects_bad_options(capsys):
    assert main(["bench", "--quick", "--duration", "0"]) == 2
    assert "--duration" in capsys.readouterr().err


def test_replay_of_the_recorded_pybullet_calls_is_exact():
    config = run_config(0.2)
    rec = record_run(config)
    names = {c[0] for c in rec.calls}
    assert {"stepSimulation", "setJointMotorControlArray", "applyExternalForce"} <= names
    assert {"getLinkState", "getJointState", "getJointStates", "rayTestBatch"} <= names
    assert "loadURDF" not in names  # the set-up is not in the log
    np.testing.assert_array_equal(replay(config, rec.calls).tcp, rec.tcp)
    np.testing.assert_array_equal(replay(config, rec.calls, queries=True).tcp, rec.tcp)
    # the set-points the master sent drive a fresh scene to the same state (scene floor)
    assert len(rec.setpoints) == rec.samples - 1


def test_call_recorder_forwards_and_logs_only_while_recording(tmp_path):
    import pybullet

    from bullet_scene.scene import Scene

    rec = CallRecorder()
    assert rec.DIRECT == pybullet.DIRECT and rec.getQuaternionFromEuler is pybullet.getQuaternionFromEuler
    with Scene("straight", arm="ideal", pybullet=rec) as scene:
        assert scene.pb is rec and scene.robot.pb is rec
        scene.reset(scene.start_position())
        assert rec.calls == []  # not recording yet
        rec.recording = True
        scene.set_setpoint(scene.start_position())
        scene.advance_sample()
        rec.recording = False
        assert rec.count("stepSimulation") == 28 and rec.count("applyExternalForce") == 0
        # every call went to this scene's client (dropped from the log, put back by the replay)
        assert all("physicsClientId" not in kw for _, _, kw in rec.calls)


def test_workpiece_body_and_stiffness_probe_call_through_the_scene_pybullet():
    from bullet_scene.arm_stiffness import pd_compliance
    from bullet_scene.scene import Scene

    names = ("createCollisionShape", "createMultiBody", "calculateJacobian")
    rec = CallRecorder(names=names)
    rec.recording = True
    with Scene("straight", arm="physical", pybullet=rec) as scene:
        assert rec.count("createCollisionShape") == 1  # the workpiece's curtain
        assert rec.count("createMultiBody") == 2  # the workpiece and the floor
        q = scene.controller.ik(np.array([*scene.start_position(gap=0.0), scene.tcp_height]))
        before = rec.count("calculateJacobian")
        assert pd_compliance(scene.robot, scene.controller.params, q, (1.0, 0.0)) > 0
        assert rec.count("calculateJacobian") == before + 1


def test_timed_decorator_times_named_methods_and_forwards_the_rest():
    class Thing:
        size = 3

        def work(self, x):
            return 2 * x

    timers = Timers()
    target = Thing()
    thing = Timed(target, timers, {"work": "contact"})
    assert thing.work(4) == 8 and thing.size == 3
    assert timers.n["contact"] == 1 and timers.t["contact"] > 0
    thing.size = 5  # a write reaches the target (the scene's contact.enabled = False)
    assert target.size == 5 and thing.size == 5
    inner, total = Timers.overheads(1000)
    assert 0 < inner <= total


def test_scene_uses_the_parts_its_wrap_part_hook_returns():
    from bullet_scene.scene import Scene

    timers, seen = Timers(), {}

    def wrap(name, part):
        seen[name] = part
        if name == "substeps":
            return part
        return Timed(part, timers, {"substep": "inverse_kinematics"} if name == "controller"
                     else {"apply": "contact"})

    with Scene("straight", arm="ideal", wrap_part=wrap) as scene:
        assert set(seen) == {"controller", "contact", "substeps"}
        assert scene.controller._target is seen["controller"]
        assert scene.contact._target is seen["contact"]
        scene.reset(scene.start_position(), settle_samples=1)
        scene.advance_sample()
        assert timers.n["contact"] == timers.n["inverse_kinematics"] == 2 * 28
        scene.contact.enabled = False  # what reset does: it must reach the contact itself
        assert not seen["contact"].enabled


def test_a_timed_substep_runner_keeps_the_compiled_loop():
    """The breakdown times the scene's sub-step runner as one part: the controller and the
    contact stay the project's own classes, so the compiled loop runs (and the physics timer
    inside it still sees every stepSimulation)."""
    from bullet_scene.native_loop import NATIVE, native_substeps
    from bullet_scene.scene import Scene, SubSteps
    from cosim.bench.pybullet_proxy import TimedPybullet

    timers = Timers()
    pb = TimedPybullet(timers, {"stepSimulation": "physics"})

    def wrap(name, part):
        return Timed(part, timers, {"run": "substeps"}) if name == "substeps" else part

    with Scene("straight", arm="physical", wrap_part=wrap, pybullet=pb) as scene:
        assert isinstance(scene.substeps._target, SubSteps)
        assert (native_substeps(scene) is not None) == NATIVE
        scene.reset(scene.start_position(), settle_samples=1)
        n0 = timers.n["physics"]
        scene.advance_sample()
        assert timers.n["substeps"] == 2 and timers.n["physics"] - n0 == 28
        assert timers.t["substeps"] > timers.t["physics"] > 0


def test_the_breakdown_times_the_compiled_loop_and_its_parts_add_up():
    from cosim.bench.breakdown import breakdown
    from cosim.bench.options import run_config

    config = run_config(0.3)
    parts, samples = breakdown(config, clean_wall=0.5)
    assert set(parts) == set(PARTS) and samples > 0
    assert parts["substeps"] > 0 and parts["physics"] > 0 and parts["inverse_kinematics"] > 0
    assert parts["contact"] == 0.0  # fused into the compiled loop's part
    assert sum(parts.values()) == pytest.approx(0.5 / samples * 1e6, rel=1e-3)


def test_null_world_runs_the_master_through_every_phase():
    from controllers.presets import design_pair
    from cosim.fmu_slave import ControllerSlave
    from fmus.export import cached_fmu

    pair = design_pair()
    config = RunConfig(duration=50 * pair.preview.T, settle_time=0.0, approach_gap=0.0)
    rows = []
    with ControllerSlave(cached_fmu(pair.preview, 2)) as slave:
        res = run_loop(config, NullWorld(config), slave, rows.append,
                       preview_estimator=NullEstimator)
    assert res.completed and res.end_reason == "duration reached"
    assert res.samples == 52 and len(rows) == 52
    assert rows[-1].split(",")[1] == "stopped" and rows[2].split(",")[1] == "follow"


def test_run_loop_hooks_reach_the_robot_side_and_the_observers():
    from controllers.presets import design_pair
    from cosim.fmu_slave import ControllerSlave
    from cosim.observers import TableObserver
    from fmus.export import cached_fmu

    pair = design_pair()
    config = RunConfig(duration=20 * pair.preview.T, settle_time=0.0, approach_gap=0.0)
    made, seen, tables = [], [], []

    def estimator(radius, Kt, **kw):
        made.append((radius, Kt))
        return NullEstimator(radius, Kt, **kw)

    class Count:
        def observe(self, sample, phases):
            seen.append(sample.time_s)

    def table(write):
        tables.append(write)
        return TableObserver(write)

    rows = []
    with ControllerSlave(cached_fmu(pair.preview, 2)) as slave:
        res = run_loop(config, NullWorld(config), slave, rows.append, preview_estimator=estimator,
                       table_observer=table, observers=[Count()])
    assert len(made) == 1 and made[0][1] == config.Kt
    assert tables == [rows.append] and len(seen) == res.samples == len(rows)
    # the free estimator gives zero previews: the table's preview columns are zeros
    assert all(float(v) == 0.0 for v in rows[5].split(",")[-config.Np:])


def test_quick_preset_is_small():
    q = BenchOptions.quick_preset()
    assert q.duration < 1 and q.repeats == 1 and q.sweep_runs >= 2
    assert q.arm == "physical" and not q.include_reproduce
