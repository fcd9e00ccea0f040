"""The sweep's throughput with 1 and with 2 workers (its own pool, warm workers).

The pool is the sweep's own, public :class:`cosim.pool.Pool` (what :func:`cosim.sweep.sweep`
runs its rounds in), and each task the sweep's public :func:`cosim.sweep.run_summary`.
"""

from __future__ import annotations

import os
import time
from typing import Any

from cosim.bench.options import run_config

__all__ = ["sweep_speedup"]


def _warm_worker(config_dict: dict[str, Any]) -> dict[str, Any]:
    """A sweep task that also waits, so that each worker of a pool gets one (warm-up)."""
    from cosim.sweep import run_summary

    out = run_summary(config_dict)
    time.sleep(1.0)
    return out


def _cpu_timed_run(config_dict: dict[str, Any]) -> float:
    """A sweep task (:func:`cosim.sweep.run_summary`) that returns the CPU seconds its thread
    used (not the process's: idle BLAS threads spin and would count)."""
    from cosim.sweep import run_summary

    c0 = time.thread_time()
    run_summary(config_dict)
    return time.thread_time() - c0


#: iterations of :func:`_cpu_loop`: ~0.1-0.2 s of one core, about a sweep run's CPU time
_LOOP = 3_000_000


def _cpu_loop(task: dict[str, int]) -> dict[str, float]:
    """Pure-Python integer work (``task["n"]`` iterations) with no memory traffic to speak of:
    the machine's own ceiling, what two CPU-bound processes get from these cores. A pool task
    like the sweep's (a dict in, a dict out: the thread's CPU seconds)."""
    c0 = time.thread_time()
    s = 0
    for i in range(task["n"]):
        s += i * i % 7
    return {"cpu_s": time.thread_time() - c0}


def sweep_speedup(runs: int, duration: float, repeats: int = 1, arm: str = "physical"
                  ) -> dict[str, float]:
    """Throughput of the sweep's pool with 1 and 2 workers, and the CPU share the runs got.

    Each pool size is timed ``repeats`` times, alternating (1, 2, 1, 2, ...) so that a drift of
    the machine's speed touches both; the best of each counts, as for the other figures.
    ``sweep_N_worker_cpu_share`` is the runs' CPU time over N x the wall time of that best
    sweep: near 1 on an otherwise idle machine; below it, other processes took the cores and
    the speed-up says more about the machine than about the sweep. ``sweep_N_worker_cpu_s``
    is the runs' CPU time: more with 2 workers than with 1 means the runs slow each other down.

    ``machine_speedup_2_workers`` is the same measurement, in the same pools and the same
    alternation, of a task that is pure-Python arithmetic (``runs`` tasks of :data:`_LOOP`
    iterations): the ceiling these cores give two CPU-bound processes (2.0 on two idle, unshared
    cores; less where the host shares them or lowers the clock under load).
    ``sweep_speedup_vs_machine`` is the sweep's speed-up over that ceiling;
    ``machine_N_worker_s`` the best wall time of that task with N workers.
    """
    from cosim.pool import Pool

    configs = [run_config(duration, arm, speed=round(0.010 + 0.002 * i, 6)).to_dict()
               for i in range(runs)]
    best: dict[int, tuple[float, float]] = {}
    ceiling: dict[int, float] = {}
    for _ in range(max(1, repeats)):
        for workers in (1, 2):
            pool = Pool(workers, None)
            try:
                # warm every worker (interpreter, imports, caches) before timing the throughput:
                # each warm-up task holds its worker long enough that the other takes the next
                warm = [run_config(0.05, arm).to_dict()] * workers
                for _ in pool.map_unordered(_warm_worker, warm):
                    pass
                t0 = time.perf_counter()
                cpu = sum(c for _, c in pool.map_unordered(_cpu_timed_run, configs))
                wall = time.perf_counter() - t0
                t0 = time.perf_counter()
                for _ in pool.map_unordered(_cpu_loop, [{"n": _LOOP}] * runs):
                    pass
                loop_wall = time.perf_counter() - t0
            finally:
                pool.close()
            if workers not in best or wall < best[workers][0]:
                best[workers] = (wall, cpu)
            ceiling[workers] = min(loop_wall, ceiling.get(workers, loop_wall))
    out: dict[str, float] = {}
    for workers, (wall, cpu) in best.items():
        out[f"sweep_{workers}_worker_s"] = wall
        out[f"sweep_{workers}_worker_cpu_s"] = cpu
        out[f"sweep_{workers}_worker_cpu_share"] = cpu / (workers * wall)
    out["sweep_speedup_2_workers"] = out["sweep_1_worker_s"] / out["sweep_2_worker_s"]
    out["machine_1_worker_s"], out["machine_2_worker_s"] = ceiling[1], ceiling[2]
    out["machine_speedup_2_workers"] = ceiling[1] / ceiling[2]
    out["sweep_speedup_vs_machine"] = out["sweep_speedup_2_workers"] / out["machine_speedup_2_workers"]
    out["sweep_runs"] = runs
    out["sweep_repeats"] = max(1, repeats)
    out["cpu_count"] = os.cpu_count() or 0
    return out
