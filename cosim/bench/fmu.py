"""The FMU against Python, and our master against OSP libcosim.

* :func:`fmu_vs_python` — the controller FMU through ``ControllerSlave`` against the same
  controller in numpy (:class:`fmus.reference.PreviewReference`), per sample;
* :func:`master_vs_libcosim_controller` — our master stepping only the controller FMU (over
  :class:`~cosim.bench.doubles.NullWorld`) against libcosim stepping that FMU;
* :func:`fmu_loop_vs_libcosim` — the whole loop as FMUs: our master
  (:func:`cosim.plant_fmu.fmu_master.run_fmus`) against libcosim
  (:func:`cosim.libcosim_master.run_system`) stepping the same plant FMU and controller FMU
  with the same schedule (libcosim's fixed-step, ``jacobi``), per sample.

libcosim runs in fresh processes: in one process, executions created after others were
destroyed stepped 5-10x slower (libcosimpy 0.0.6).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from cosim.bench.doubles import NullEstimator, NullWorld
from cosim.config import RunConfig

__all__ = ["fmu_loop_vs_libcosim", "fmu_vs_python", "libcosim_child", "libcosim_system_child",
           "master_vs_libcosim_controller", "ours_system_child"]

_ROOT = Path(__file__).resolve().parent.parent.parent


def fmu_vs_python(samples: int) -> dict[str, float]:
    """µs per sample of the FMU (set inputs and read v_n: ``exchange``; doStep) and of the numpy
    controller."""
    from controllers.presets import design_pair
    from cosim.fmu_slave import ControllerSlave
    from fmus.export import cached_fmu
    from fmus.reference import PreviewReference

    design = design_pair().preview
    T = design.T
    rng = np.random.default_rng(0)
    f_n = (11.25 + 0.3 * rng.standard_normal(samples)).tolist()
    prev = (0.2 * rng.standard_normal((samples, design.Np))).tolist()
    with ControllerSlave(cached_fmu(design, 2)) as slave:
        slave.start(0.0)
        exchange, do_step = slave.exchange, slave.do_step  # the master's calls
        t0 = time.perf_counter()
        for k in range(samples):
            exchange(f_n[k], prev[k])
            do_step(k * T, T)
        fmu = time.perf_counter() - t0
    ref = PreviewReference(design)
    t0 = time.perf_counter()
    for k in range(samples):
        ref.step(f_n[k], prev[k])
    py = time.perf_counter() - t0
    return {"fmu_us_per_sample": fmu / samples * 1e6,
            "python_controller_us_per_sample": py / samples * 1e6}


def _master_loop_us(pair: object, path: str, samples: int, estimate: bool) -> float:
    """µs per sample of ``run_loop`` over the null world (best of 3)."""
    from cosim.fmu_slave import ControllerSlave
    from cosim.master import run_loop

    T = pair.preview.T  # type: ignore[attr-defined]
    config = RunConfig(duration=samples * T, settle_time=0.0, approach_gap=0.0)
    estimator = None if estimate else NullEstimator
    best = math.inf
    with ControllerSlave(path) as slave:
        for _ in range(3):
            t0 = time.perf_counter()
            result = run_loop(config, NullWorld(config), slave, None, preview_estimator=estimator)
            best = min(best, (time.perf_counter() - t0) / result.samples)
    return best * 1e6


def master_vs_libcosim_controller(samples: int) -> dict[str, float]:
    """Our master stepping only the controller FMU (no physics, no sensing) against libcosim.

    Ours: ``run_loop`` over :class:`NullWorld` with the preview estimation stubbed
    (:class:`NullEstimator`; the breakdown counts it as preview sensing). libcosim: the same
    FMI 2 FMU, ``step(n)`` (its own per-step cost, the inputs held), and driven sample by
    sample from Python (override the inputs, ``step(1)``, read ``v_n``).
    """
    from controllers.presets import design_pair
    from cosim.fmu_slave import ControllerSlave
    from fmus.export import cached_fmu

    pair = design_pair()
    path = str(cached_fmu(pair.preview, 2))
    T = pair.preview.T
    ours = _master_loop_us(pair, path, samples, estimate=False)
    with_estimation = _master_loop_us(pair, path, samples, estimate=True)
    with ControllerSlave(path) as slave:  # the FMU calls alone, in the master's order
        f = [11.25 + 1e-3 * (k % 7) for k in range(samples)]
        prev = [0.0] * pair.preview.Np
        slave.start(0.0)
        t0 = time.perf_counter()
        for k in range(samples):
            slave.exchange(f[k], prev)
            slave.do_step(k * T, T)
        calls = (time.perf_counter() - t0) / samples * 1e6
    lib = _best_child(f"libcosim_child({path!r}, {T!r}, {samples!r}, 'native')") * 1e6
    lib_driven = _best_child(f"libcosim_child({path!r}, {T!r}, {samples!r}, 'driven')") * 1e6
    return {"master_us_per_sample": ours,
            "master_with_preview_estimation_us_per_sample": with_estimation,
            "master_fmu_calls_us_per_sample": calls,
            "libcosim_us_per_sample": lib, "libcosim_driven_us_per_sample": lib_driven,
            "master_vs_libcosim_controller_ratio": ours / lib,
            "master_vs_libcosim_driven_ratio": ours / lib_driven}


def _best_child(call: str, repeats: int = 3) -> float:
    """The smallest figure ``call`` (a function of this module) prints, in fresh processes."""
    code = f"from cosim.bench.fmu import *; {call}"
    best = math.inf
    for _ in range(repeats):  # libcosim's worker threads suffer most from a busy machine
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, cwd=_ROOT)
        best = min(best, float(res.stdout.strip().splitlines()[-1]))
    return best


def _pin_one_cpu() -> None:
    if hasattr(os, "sched_setaffinity"):
        # libcosim hands every step to a worker thread; on this VM waking an idle second CPU
        # for it made a step cost ~50 us instead of ~3 us. One CPU: libcosim at its best
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def libcosim_child(path: str, T: float, samples: int, mode: str) -> None:
    """Print libcosim's seconds per sample of the controller FMU (a child of the bench)."""
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    _pin_one_cpu()
    vr = {v.name: v.valueReference for v in read_model_description(path).modelVariables}
    Np = sum(1 for n in vr if n.startswith("preview["))
    inputs = [vr["f_n"]] + [vr[f"preview[{i}]"] for i in range(1, Np + 1)]
    ex = CosimExecution.from_step_size(step_size=round(T * 1e9))
    slave = ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name="controller"))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    override = CosimManipulator.create_override()
    ex.add_manipulator(override)
    ex.real_initial_value(slave, vr["f_n"], 11.25)
    ex.step(10)  # initialisation outside the timing
    if mode == "native":
        t0 = time.perf_counter()
        ex.step(samples)
    else:
        zeros = [0.0] * Np
        out = [vr["v_n"]]
        t0 = time.perf_counter()
        for k in range(samples):
            override.slave_real_values(slave, inputs, [11.25 + 1e-3 * (k % 7), *zeros])
            ex.step(1)
            observer.last_real_values(slave, out)
    print((time.perf_counter() - t0) / samples)


class _RowClock:
    """A table writer that notes when the first and the last row came (set-up excluded)."""

    def __init__(self) -> None:
        self.first = self.last = math.nan
        self.rows = 0
        self._perf = time.perf_counter

    def __call__(self, row: str) -> None:
        self.last = self._perf()
        if not self.rows:
            self.first = self.last
        self.rows += 1

    def report(self) -> None:
        """Print seconds per sample between the first and the last row."""
        print((self.last - self.first) / max(1, self.rows - 1))


def libcosim_system_child(system_dir: str) -> None:
    """Print libcosim's seconds per sample of an exported system (the first row to the last)."""
    from cosim.libcosim_master import run_system

    _pin_one_cpu()
    clock = _RowClock()
    run_system(system_dir, clock)
    clock.report()


def ours_system_child(system_dir: str) -> None:
    """Print our master's seconds per sample of an exported system (pinned to one CPU, as
    libcosim is; the same schedule, ``jacobi``; the first row to the last)."""
    import json

    from cosim.plant_fmu.fmu_master import run_fmus

    _pin_one_cpu()
    system = Path(system_dir)
    run = json.loads((system / "run.json").read_text(encoding="utf-8"))
    clock = _RowClock()
    run_fmus(system / run["plant_fmu"], system / run["controller_fmu"], schedule="jacobi",
             write=clock)
    clock.report()


def fmu_loop_vs_libcosim(config: RunConfig, repeats: int = 2) -> dict[str, float]:
    """The whole loop as FMUs, ours against libcosim, µs per sample.

    Both masters step the same exported system (plant FMU + controller FMU, libcosim's
    fixed-step schedule, so call for call the same FMU work) in fresh processes pinned to one
    CPU; the time from the first table row to the last over the samples between them (the
    set-up, loading the FMUs and building the plant's pybullet scene, excluded). Alternated,
    the best of ``repeats`` each.
    """
    from cosim.system_export import export_system

    with tempfile.TemporaryDirectory() as tmp:
        export_system(config, tmp, "jacobi")
        ours = lib = math.inf
        for _ in range(max(1, repeats)):
            ours = min(ours, _best_child(f"ours_system_child({tmp!r})", 1))
            lib = min(lib, _best_child(f"libcosim_system_child({tmp!r})", 1))
    return {"fmu_loop_ours_us_per_sample": ours * 1e6, "fmu_loop_libcosim_us_per_sample": lib * 1e6,
            "master_vs_libcosim_ratio": ours / lib}
