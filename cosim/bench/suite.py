"""``bench()``: every measurement, one flat-ish dict under the stable keys."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from cosim.bench.breakdown import breakdown
from cosim.bench.floors import record_run, replay, scene_replay
from cosim.bench.fmu import fmu_loop_vs_libcosim, fmu_vs_python, master_vs_libcosim_controller
from cosim.bench.options import BenchOptions, run_config
from cosim.bench.pybullet_proxy import QUERY_CALLS
from cosim.bench.runs import timed_run
from cosim.bench.scaling import memory, scaling
from cosim.bench.sweep_speedup import sweep_speedup
from cosim.config import RunConfig
from cosim.native_status import missing as missing_native

__all__ = ["bench", "reproduce_wall_s"]


def _floors(config: RunConfig, repeats: int, say: Callable[[str], None]) -> dict[str, Any]:
    """The full run against the physics, interface and scene floors (interleaved, best of each)."""
    say("physics floor: recording the run's pybullet calls")
    rec = record_run(config)
    calls = rec.calls
    full, floor, steps, full_cpu, floor_cpu, interface, scene = [], [], [], [], [], [], []
    for i in range(repeats):
        say(f"full run and replays {i + 1}/{repeats}")
        run = timed_run(config)
        full.append(run.wall)
        full_cpu.append(run.cpu)
        rep = replay(config, calls)
        floor.append(rep.wall)
        steps.append(rep.step_only)
        floor_cpu.append(rep.cpu)
        rep_q = replay(config, calls, queries=True)
        interface.append(rep_q.wall)
        w, tcp_scene = scene_replay(config, rec.start, rec.setpoints)
        scene.append(w)
    n, T = run.samples, config.T
    full_s, floor_s = min(full), min(floor)
    return {
        "samples": n, "simulated_s": round(n * T, 6), "setup_s": round(run.setup, 4),
        "full_run_s": round(full_s, 4), "physics_floor_s": round(floor_s, 4),
        "step_only_s": round(min(steps), 4),
        "physics_steps": sum(1 for c in calls if c[0] == "stepSimulation"),
        "overhead_ratio": round(full_s / floor_s, 3),
        "overhead_ratio_cpu": round(min(full_cpu) / min(floor_cpu), 3),
        "real_time_factor": round(n * T / full_s, 2),
        "full_us_per_sample": round(full_s / n * 1e6, 1),
        "floor_us_per_sample": round(floor_s / n * 1e6, 1),
        "replay_tcp_deviation_m": float(np.max(np.abs(rep.tcp - rec.tcp))),
        "interface_replay_tcp_deviation_m": float(np.max(np.abs(rep_q.tcp - rec.tcp))),
        "interface_floor_s": round(min(interface), 4),
        "interface_floor_ratio": round(min(interface) / floor_s, 3),
        "interface_overhead_ratio": round(full_s / min(interface), 3),
        "scene_floor_s": round(min(scene), 4),
        "overhead_ratio_vs_scene": round(full_s / min(scene), 3),
        "scene_replay_tcp_deviation_m": float(np.max(np.abs(tcp_scene - rec.tcp))),
        "queries_per_sample": {name: round(sum(1 for c in calls if c[0] == name) / n, 2)
                               for name in ("getLinkState", *QUERY_CALLS)
                               if any(c[0] == name for c in calls)},
        "recorded_equals_timed_run": bool(rec.samples == n and np.array_equal(rec.tcp, run.tcp)),
    }


def _fmu_figures(opts: BenchOptions, out: dict[str, Any], say: Callable[[str], None]) -> None:
    say("FMU against the Python controller")
    out.update({k: round(v, 3) for k, v in fmu_vs_python(opts.fmu_samples).items()})
    out["fmu_vs_python_ratio"] = round(out["fmu_us_per_sample"]
                                       / out["python_controller_us_per_sample"], 3)
    say("master (no physics) against libcosim, the controller FMU alone")
    out.update({k: round(v, 3) for k, v in master_vs_libcosim_controller(opts.fmu_samples).items()})
    # the cheapest any Python master of this scene and FMU could be: the physics, the
    # pybullet calls the run makes and the three FMI calls per sample through fmpy
    n = out["samples"]
    python_floor = out["interface_floor_s"] + n * out["master_fmu_calls_us_per_sample"] * 1e-6
    out["python_floor_ratio"] = round(python_floor / out["physics_floor_s"], 3)
    out["master_fmu_calls_vs_libcosim_ratio"] = round(
        out["master_fmu_calls_us_per_sample"] / out["libcosim_us_per_sample"], 3)
    # the whole loop as FMUs (plant FMU + controller FMU): ours against libcosim
    out["master_vs_libcosim_ratio"] = None
    if opts.include_fmu_loop:
        say("the whole loop as FMUs: our master against libcosim")
        try:
            loop = fmu_loop_vs_libcosim(run_config(opts.fmu_loop_duration, opts.arm))
        except subprocess.CalledProcessError as exc:  # a master's child failed: say so, go on
            lines = (exc.stderr or "").strip().splitlines()
            out["fmu_loop_error"] = lines[-1] if lines else f"exit status {exc.returncode}"
        else:
            out.update({k: round(v, 3) for k, v in loop.items()})


def reproduce_wall_s(workers: int = 2) -> float:
    """Wall seconds of a default ``cosim reproduce`` into a fresh folder (no cached runs; the
    FMU cache as it is, warmed by the bench's own runs)."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "cosim.cli", "reproduce", "--out-dir", tmp,
                        "--workers", str(workers), "--no-progress"], check=True,
                       capture_output=True, cwd=Path(__file__).resolve().parent.parent.parent)
        return time.perf_counter() - t0


def bench(opts: BenchOptions | None = None, log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every measurement; one flat-ish dict with the stable keys of the issue."""
    opts = opts or BenchOptions()
    say = log or (lambda _m: None)
    config = run_config(opts.duration, opts.arm)
    out: dict[str, Any] = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(), "duration_s": opts.duration, "quick": opts.duration < 1,
        "arm": opts.arm, "load_average_1min_start": round(os.getloadavg()[0], 2),
        "native_missing": missing_native(),  # the compiled fast paths not built: timings slower
    }
    say("warm-up run (FMU export and caches)")
    timed_run(run_config(min(opts.duration, 0.3), opts.arm))
    out.update(_floors(config, opts.repeats, say))
    say("breakdown by part")
    bd, _ = breakdown(config, out["full_run_s"])
    out["breakdown_us_per_sample"] = bd
    # for reference: the ratio if the penalty contact's evaluation counted as physics (it
    # replaces pybullet's own contact, whose cost would be inside stepSimulation). In the
    # compiled sub-step loop the contact law is fused with the servo (the breakdown's
    # ``substeps``) and not timed apart: ``contact`` is then 0 and this is overhead_ratio
    out["overhead_ratio_contact_as_physics"] = out["overhead_ratio"] if not bd["contact"] else round(
        out["full_run_s"] / (out["physics_floor_s"] + bd["contact"] * out["samples"] * 1e-6), 3)
    _fmu_figures(opts, out, say)
    out["sweep_speedup_2_workers"] = out["peak_rss_mb_60s"] = None  # (keys kept when skipped)
    if opts.include_sweep:
        say(f"sweep of {opts.sweep_runs} runs with 1 and 2 workers")
        res = sweep_speedup(opts.sweep_runs, opts.sweep_duration, opts.repeats, opts.arm)
        out.update({k: (round(v, 3) if isinstance(v, float) else v) for k, v in res.items()})
    say("cost against duration and Np")
    out["scaling"] = scaling(opts)
    if opts.include_memory:
        say("peak memory")
        out.update(memory(opts))
    out["reproduce_wall_s"] = None
    if opts.include_reproduce:
        say("cosim reproduce from scratch (minutes)")
        out["reproduce_wall_s"] = round(reproduce_wall_s(), 1)
    out["load_average_1min_end"] = round(os.getloadavg()[0], 2)
    return out
