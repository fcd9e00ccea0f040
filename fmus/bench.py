"""Measure the controller FMUs: export time and per-sample cost through fmpy and through C.

``python -m fmus.bench`` prints the numbers as JSON; :func:`bench` returns them as a dict (the
``cosim bench`` command calls it). A sample is one cycle of the co-simulation: set the inputs
(``f_n`` and ``preview[1..Np]``), read ``v_n``, ``doStep(t_k, T)``.

* through fmpy: fmpy's low-level ``FMU2Slave`` / ``FMU3Slave`` functions with value-reference and
  value arrays built once as ctypes arrays (the cheapest way to drive an FMU from Python);
* through the C API: :file:`fmus/c/harness.c` linked against the FMU's own binary.
"""

from __future__ import annotations

import ctypes
import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import fmpy
import numpy as np

from controllers.design import LinearDesign, PreviewDesign
from controllers.errors import CosimError
from fmus.build import c_source_dir, compiler, fmi_include_dir
from fmus.export import binary_dir, export_fmu

__all__ = ["bench", "bench_c", "bench_fmpy", "build_harness", "open_slave"]


def build_harness(fmu: str | os.PathLike, workdir: str | os.PathLike,
                  extra_flags: tuple[str, ...] = ()) -> Path:
    """Compile :file:`fmus/c/harness.c` against an FMU (extracted into ``workdir``).

    Parameters
    ----------
    fmu : path-like
        One of our controller FMUs.
    workdir : path-like
        Directory to extract the FMU into and to write the ``harness`` executable to.
    extra_flags : tuple of str
        Extra compiler flags (``("-g",)`` for valgrind).

    Returns
    -------
    Path
        The executable; run ``harness bench N`` or ``harness exercise``.
    """
    workdir = Path(workdir)
    unzip = workdir / "fmu"
    fmpy.extract(str(fmu), str(unzip))
    md = fmpy.read_model_description(str(unzip))
    version = int(md.fmiVersion[0])
    lib = unzip / "binaries" / binary_dir(version) / f"{md.coSimulation.modelIdentifier}.so"
    exe = workdir / "harness"
    cmd = [compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", *extra_flags,
           f"-I{unzip / 'sources'}", f"-I{fmi_include_dir()}", str(c_source_dir() / "harness.c"),
           str(lib), f"-Wl,-rpath,{lib.parent}", "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise CosimError(f"building the C harness failed: {proc.stderr.strip()[:2000]}")
    return exe


def bench_c(fmu: str | os.PathLike, samples: int = 2_000_000) -> float:
    """Nanoseconds per sample (set inputs + get v_n + doStep) through the C API directly."""
    with tempfile.TemporaryDirectory(prefix="fmu-bench-") as tmp:
        exe = build_harness(fmu, tmp)
        out = subprocess.run([str(exe), "bench", str(samples)], capture_output=True, text=True,
                             check=True).stdout
    values = dict(line.split(maxsplit=1) for line in out.splitlines() if line.strip())
    return float(values["ns_per_sample"])


class open_slave:
    """Context manager: an initialised fmpy low-level slave of an FMU, plus its variables.

    Yields ``(fmu, md, vrs)`` where ``vrs`` maps variable names to value references.
    """

    def __init__(self, path: str | os.PathLike, instance_name: str = "bench") -> None:
        self.path = str(path)
        self.instance_name = instance_name

    def __enter__(self):
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        self.md = fmpy.read_model_description(self.path)
        self.unzip = fmpy.extract(self.path)
        version = int(self.md.fmiVersion[0])
        cls = FMU2Slave if version == 2 else FMU3Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=self.unzip,
                       modelIdentifier=self.md.coSimulation.modelIdentifier,
                       instanceName=self.instance_name)
        self.fmu.instantiate()
        if version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        self.fmu.exitInitializationMode()
        vrs = {v.name: v.valueReference for v in self.md.modelVariables}
        return self.fmu, self.md, vrs

    def __exit__(self, *exc: object) -> None:
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.unzip, ignore_errors=True)


def bench_fmpy(fmu: str | os.PathLike, samples: int = 100_000) -> float:
    """Microseconds per sample (set inputs + get v_n + doStep) through fmpy's low-level API."""
    with open_slave(fmu) as (slave, md, vrs):
        version = int(md.fmiVersion[0])
        T = float(md.defaultExperiment.stepSize)
        if version == 2:
            preview = sorted((int(n[8:-1]), vr) for n, vr in vrs.items()
                             if n.startswith("preview["))
            refs_in = [vrs["f_n"], *(vr for _, vr in preview)]
            n_values = len(refs_in)
        else:
            refs_in = [vrs["f_n"], *([vrs["preview"]] if "preview" in vrs else [])]
            n_values = 1
            if "preview" in vrs:
                v = next(x for x in md.modelVariables if x.name == "preview")
                n_values += int(v.dimensions[0].start)
        in_vr = (ctypes.c_uint32 * len(refs_in))(*refs_in)
        out_vr = (ctypes.c_uint32 * 1)(vrs["v_n"])
        values = (ctypes.c_double * n_values)(*([11.0] + [0.01] * (n_values - 1)))
        out = (ctypes.c_double * 1)()
        comp = slave.component
        n_vr = len(refs_in)
        f_n = np.random.default_rng(0).normal(11.25, 0.5, samples)
        if version == 2:
            set_, get_, step_ = slave.fmi2SetReal, slave.fmi2GetReal, slave.fmi2DoStep
            t0 = time.perf_counter()
            for k in range(samples):
                values[0] = f_n[k]
                set_(comp, in_vr, n_vr, values)
                get_(comp, out_vr, 1, out)
                step_(comp, k * T, T, 1)
            dt = time.perf_counter() - t0
        else:
            set_, get_, step_ = slave.fmi3SetFloat64, slave.fmi3GetFloat64, slave.fmi3DoStep
            ev, term, early, last = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(),
                                     ctypes.c_double())
            refs = (ctypes.byref(ev), ctypes.byref(term), ctypes.byref(early), ctypes.byref(last))
            t0 = time.perf_counter()
            for k in range(samples):
                values[0] = f_n[k]
                set_(comp, in_vr, n_vr, values, n_values)
                get_(comp, out_vr, 1, out, 1)
                step_(comp, k * T, T, True, *refs)
            dt = time.perf_counter() - t0
    return dt / samples * 1e6


def bench(designs: dict[str, PreviewDesign | LinearDesign] | None = None,
          fmpy_samples: int = 100_000, c_samples: int = 2_000_000) -> dict:
    """Export time and per-sample costs of each controller FMU (FMI 2 and 3).

    Parameters
    ----------
    designs : dict, optional
        ``{"preview": PreviewDesign, "linear": LinearDesign}``; default the paper preset.
    fmpy_samples, c_samples : int
        Samples timed through fmpy and through the C API.

    Returns
    -------
    dict
        ``{"machine": ..., "results": [{"controller", "fmi", "export_s", "fmpy_us_per_sample",
        "c_ns_per_sample"}, ...]}``. Wall-clock numbers of this machine; nothing is asserted.
    """
    if designs is None:
        from controllers.presets import design_pair

        pair = design_pair()
        designs = {"preview": pair.preview, "linear": pair.linear}
    results = []
    with tempfile.TemporaryDirectory(prefix="fmu-bench-") as tmp:
        for controller, design in designs.items():
            for version in (2, 3):
                path = Path(tmp) / f"{controller}{version}.fmu"
                t0 = time.perf_counter()
                export_fmu(design, version, path)
                export_s = time.perf_counter() - t0
                results.append({
                    "controller": controller,
                    "fmi": version,
                    "export_s": round(export_s, 3),
                    "fmpy_us_per_sample": round(bench_fmpy(path, fmpy_samples), 3),
                    "c_ns_per_sample": round(bench_c(path, c_samples), 1),
                })
    return {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
        "fmpy": fmpy.__version__,
        "fmpy_samples": fmpy_samples,
        "c_samples": c_samples,
        "results": results,
    }


if __name__ == "__main__":
    print(json.dumps(bench(), indent=2))
