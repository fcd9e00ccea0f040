"""The benchmark's figures as a plain-text table, with the targets they are held to."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

__all__ = ["TARGETS", "format_table"]

#: key -> (comparison, limit): the performance targets (issue 16)
TARGETS = {"interface_overhead_ratio": ("<=", 1.15), "real_time_factor": (">=", 25.0),
           "reproduce_wall_s": ("<=", 180.0), "master_vs_libcosim_ratio": ("<=", 1.0),
           "fmu_us_per_sample": ("<=", 10.0), "sweep_speedup_2_workers": (">=", 1.8)}

Row = Callable[..., None]


def format_table(res: dict[str, Any]) -> str:
    """The figures as a plain-text table."""
    lines = [f"cosim bench: straight edge, {res.get('arm', 'physical')} arm, "
             f"{res['duration_s']:g} s following, {res['samples']} samples "
             f"({res['simulated_s']:g} s simulated), {res['machine']}", ""]

    def row(name: str, value: Any, unit: str = "", key: str | None = None) -> None:
        target = ""
        if key in TARGETS and value is not None:
            op, lim = TARGETS[key]
            ok = value <= lim if op == "<=" else value >= lim
            target = f"target {op} {lim:g}: {'met' if ok else 'NOT met'}"
        val = f"{value:.3f}" if isinstance(value, float) else str(value)
        lines.append(f"  {name:<44} {val:>12} {unit:<8} {target}")

    _run_rows(res, row, lines)
    _fmu_rows(res, row)
    _scale_rows(res, row)
    return "\n".join(lines)


def _run_rows(res: dict[str, Any], row: Row, lines: list[str]) -> None:
    row("physics floor (replay), s", res["physics_floor_s"])
    row("interface floor (every pybullet call), s", res["interface_floor_s"])
    row("full co-simulation, s", res["full_run_s"])
    row("full / interface floor", res["interface_overhead_ratio"], key="interface_overhead_ratio")
    row("overhead ratio (full / physics floor)", res["overhead_ratio"])
    row("  the same in CPU time", res["overhead_ratio_cpu"])
    row("  with the penalty contact counted as physics", res["overhead_ratio_contact_as_physics"])
    row("  interface floor / physics floor", res["interface_floor_ratio"])
    row("  Python floor (interface + 3 FMI calls)", res["python_floor_ratio"])
    row("  full / the scene alone (set-points replayed)", res["overhead_ratio_vs_scene"])
    row("real-time factor (simulated / wall)", res["real_time_factor"], key="real_time_factor")
    row("replay tcp deviation, m", res["replay_tcp_deviation_m"])
    lines.append("  per-sample breakdown of the full run (us):")
    for k, v in res["breakdown_us_per_sample"].items():
        row(f"    {k}", v, "us")


def _fmu_rows(res: dict[str, Any], row: Row) -> None:
    row("FMU calls, us/sample", res["fmu_us_per_sample"], "us", key="fmu_us_per_sample")
    row("Python (numpy) controller, us/sample", res["python_controller_us_per_sample"], "us")
    row("master without physics or sensing, us/sample", res["master_us_per_sample"], "us")
    row("  the same with preview estimation, us/sample",
        res["master_with_preview_estimation_us_per_sample"], "us")
    row("libcosim step(n), us/sample", res["libcosim_us_per_sample"], "us")
    row("libcosim driven per sample, us/sample", res["libcosim_driven_us_per_sample"], "us")
    row("master / libcosim, the controller FMU alone", res["master_vs_libcosim_controller_ratio"])
    row("  the 3 FMI calls alone / libcosim", res["master_fmu_calls_vs_libcosim_ratio"])
    if res.get("master_vs_libcosim_ratio") is not None:
        row("plant + controller FMUs, ours, us/sample", res["fmu_loop_ours_us_per_sample"], "us")
        row("plant + controller FMUs, libcosim, us/sample",
            res["fmu_loop_libcosim_us_per_sample"], "us")
        row("master / libcosim, the two FMUs", res["master_vs_libcosim_ratio"],
            key="master_vs_libcosim_ratio")


def _scale_rows(res: dict[str, Any], row: Row) -> None:
    if res.get("sweep_speedup_2_workers") is not None:
        row(f"sweep of {res['sweep_runs']} runs, 1 worker, s", res["sweep_1_worker_s"])
        row(f"sweep of {res['sweep_runs']} runs, 2 workers, s", res["sweep_2_worker_s"])
        row("sweep speed-up with 2 workers", res["sweep_speedup_2_workers"],
            key="sweep_speedup_2_workers")
        row("  CPU share the runs got, 1 / 2 workers",
            f"{res['sweep_1_worker_cpu_share']:.2f} / {res['sweep_2_worker_cpu_share']:.2f}")
        row("  the runs' CPU time, 1 / 2 workers, s",
            f"{res['sweep_1_worker_cpu_s']:.2f} / {res['sweep_2_worker_cpu_s']:.2f}")
        row("  the machine's own 2-worker speed-up (pure-Python loops, same window)",
            res["machine_speedup_2_workers"])
        row("  sweep speed-up / the machine's", res["sweep_speedup_vs_machine"])
    sc = res["scaling"]
    for r in sc["vs_duration"]:
        row(f"  {r['duration_s']:g} s at {sc['scaling_speed_mm_s']:g} mm/s: us/sample",
            r["us_per_sample"], "us")
    row("cost per sample, longest / shortest", sc["duration_linearity"])
    for r in sc["vs_np"]:
        row(f"  Np = {r['Np']}: us/sample", r["us_per_sample"], "us")
    if res.get("peak_rss_mb_60s") is not None:
        for r in res["peak_rss_mb"]:
            row(f"  peak RSS, {r['duration_s']:g} s run, MB", r["mb"], "MB")
        row("peak RSS growth, MB per simulated minute", res["rss_growth_mb_per_min"], "MB")
    if res.get("reproduce_wall_s") is not None:
        row("cosim reproduce from scratch, s", res["reproduce_wall_s"], "s", key="reproduce_wall_s")
    row("load average (1 min), start / end",
        f"{res['load_average_1min_start']:.2f} / {res['load_average_1min_end']:.2f}")
