"""Shared helpers of the FMU tests: the designs, FMUs built once per session, a ctypes driver.

FMUs are exported on first use into one temporary directory per test process (removed at exit),
so every test module reuses the same binaries.
"""

from __future__ import annotations

import atexit
import ctypes
import dataclasses
import functools
import shutil
import tempfile
from ctypes import CFUNCTYPE, POINTER, c_bool, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import fmpy

from controllers.design import LinearDesign, PreviewDesign
from controllers.plant import arm_from_zpk
from controllers.presets import design_pair
from fmus.export import binary_dir, export_fmu

BUILD_DIR = Path(tempfile.mkdtemp(prefix="test-fmus-"))
atexit.register(shutil.rmtree, BUILD_DIR, True)

CASES = [(c, w, v) for c in ("preview", "linear") for w in ("paper", "other") for v in (2, 3)]


@functools.cache
def designs() -> dict[tuple[str, str], PreviewDesign | LinearDesign]:
    """Paper preset and one other design per controller.

    other preview: a 2nd-order user arm (poles 0.6, 0.2), rho = 1000, Np = 12 (n = 3);
    other linear: a 2nd-order D(z) with a leading denominator coefficient 2 and a numerator
    shorter than the denominator (normalisation and padding).
    """
    paper = design_pair()
    arm = arm_from_zpk([], [0.6, 0.2], 0.32, 0.028)
    other = design_pair(arm, rho=1000.0, Np=12, f_d=10.0, Kt=20000.0)
    lin2 = dataclasses.replace(other.linear, D_num=(30.0, -12.0), D_den=(2.0, 0.3, -0.2),
                               name="second-order")
    return {
        ("preview", "paper"): paper.preview,
        ("linear", "paper"): paper.linear,
        ("preview", "other"): other.preview,
        ("linear", "other"): lin2,
    }


@functools.cache
def fmu(controller: str, which: str, version: int) -> Path:
    """The exported FMU (built once per process)."""
    path = BUILD_DIR / f"{controller}-{which}-fmi{version}.fmu"
    return export_fmu(designs()[(controller, which)], version, path)


LOG2 = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
LOG3 = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)


class Callbacks2(ctypes.Structure):
    _fields_ = [("logger", LOG2), ("allocateMemory", c_void_p), ("freeMemory", c_void_p),
                ("stepFinished", c_void_p), ("componentEnvironment", c_void_p)]


OK, ERROR = 0, 3


class CDriver:
    """Drive an FMU's shared library through ctypes, returning raw status codes.

    ``messages`` collects ``(status, category, text)`` of every log call.
    """

    def __init__(self, path: Path) -> None:
        self.md = fmpy.read_model_description(str(path))
        self.version = int(self.md.fmiVersion[0])
        self.unzip = Path(tempfile.mkdtemp(prefix="cdriver-", dir=BUILD_DIR))
        fmpy.extract(str(path), str(self.unzip))
        mi = self.md.coSimulation.modelIdentifier
        self.lib = ctypes.CDLL(str(self.unzip / "binaries" / binary_dir(self.version) / f"{mi}.so"))
        self.token = self.md.guid.encode()
        self.T = float(self.md.defaultExperiment.stepSize)
        self.messages: list[tuple[int, str, str]] = []
        self.variables = {v.name: v for v in self.md.modelVariables}
        L = self.lib
        h, vp = c_void_p, POINTER(c_uint)
        dp = POINTER(c_double)
        if self.version == 2:
            self._log = LOG2(lambda env, name, st, cat, msg: self.messages.append(
                (st, cat.decode(), msg.decode())))
            self._cb = Callbacks2(logger=self._log)
            L.fmi2Instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, POINTER(Callbacks2),
                                          c_int, c_int]
            L.fmi2Instantiate.restype = h
            L.fmi2SetupExperiment.argtypes = [h, c_int, c_double, c_double, c_int, c_double]
            for f in ("EnterInitializationMode", "ExitInitializationMode", "Terminate", "Reset"):
                getattr(L, "fmi2" + f).argtypes = [h]
            L.fmi2FreeInstance.argtypes = [h]
            L.fmi2FreeInstance.restype = None
            L.fmi2SetReal.argtypes = [h, vp, c_size_t, dp]
            L.fmi2GetReal.argtypes = [h, vp, c_size_t, dp]
            L.fmi2DoStep.argtypes = [h, c_double, c_double, c_int]
        else:
            self._log = LOG3(lambda env, st, cat, msg: self.messages.append(
                (st, cat.decode(), msg.decode())))
            L.fmi3InstantiateCoSimulation.argtypes = [
                c_char_p, c_char_p, c_char_p, c_bool, c_bool, c_bool, c_bool, c_void_p, c_size_t,
                c_void_p, LOG3, c_void_p]
            L.fmi3InstantiateCoSimulation.restype = h
            L.fmi3EnterInitializationMode.argtypes = [h, c_bool, c_double, c_double, c_bool,
                                                      c_double]
            for f in ("ExitInitializationMode", "Terminate", "Reset"):
                getattr(L, "fmi3" + f).argtypes = [h]
            L.fmi3FreeInstance.argtypes = [h]
            L.fmi3FreeInstance.restype = None
            L.fmi3SetFloat64.argtypes = [h, vp, c_size_t, dp, c_size_t]
            L.fmi3GetFloat64.argtypes = [h, vp, c_size_t, dp, c_size_t]
            bp = POINTER(c_bool)
            L.fmi3DoStep.argtypes = [h, c_double, c_double, c_bool, bp, bp, bp, dp]

    # -------------------------------------------------------------------- value references
    def refs(self, name: str) -> tuple[list[int], int]:
        """(value references, number of values) of a variable, whole array."""
        if name in self.variables:
            v = self.variables[name]
            size = 1
            for d in getattr(v, "dimensions", None) or []:
                size *= int(d.start)
            return [v.valueReference], size
        elems = [v.valueReference for n, v in self.variables.items() if n.startswith(name + "[")]
        return elems, len(elems)

    # -------------------------------------------------------------------- calls
    def instantiate(self, name: str = "inst", token: bytes | None = None) -> int | None:
        tok = self.token if token is None else token
        if self.version == 2:
            return self.lib.fmi2Instantiate(name.encode(), 1, tok, None, ctypes.byref(self._cb),
                                            0, 0)
        return self.lib.fmi3InstantiateCoSimulation(name.encode(), tok, None, False, False, False,
                                                    False, None, 0, None, self._log, None)

    def enter_init(self, c: int, t0: float = 0.0) -> int:
        if self.version == 2:
            st = self.lib.fmi2SetupExperiment(c, 0, 0.0, t0, 0, 0.0)
            return st or self.lib.fmi2EnterInitializationMode(c)
        return self.lib.fmi3EnterInitializationMode(c, False, 0.0, t0, False, 0.0)

    def exit_init(self, c: int) -> int:
        return getattr(self.lib, f"fmi{self.version}ExitInitializationMode")(c)

    def start(self, c: int, t0: float = 0.0) -> int:
        return self.enter_init(c, t0) or self.exit_init(c)

    def set_raw(self, c: int, vrs: list[int], values: list[float], n_values: int | None = None,
                ) -> int:
        n_values = len(values) if n_values is None else n_values
        vr = (c_uint * max(1, len(vrs)))(*vrs)
        val = (c_double * max(1, len(values)))(*values)
        if self.version == 2:
            return self.lib.fmi2SetReal(c, vr, len(vrs), val)
        return self.lib.fmi3SetFloat64(c, vr, len(vrs), val, n_values)

    def get_raw(self, c: int, vrs: list[int], n_values: int) -> tuple[int, list[float]]:
        vr = (c_uint * max(1, len(vrs)))(*vrs)
        val = (c_double * max(1, n_values))()
        if self.version == 2:
            st = self.lib.fmi2GetReal(c, vr, len(vrs), val)
        else:
            st = self.lib.fmi3GetFloat64(c, vr, len(vrs), val, n_values)
        return st, list(val)[:n_values]

    def set(self, c: int, name: str, values: list[float] | float) -> int:
        vals = [values] if isinstance(values, int | float) else list(values)
        vrs, n = self.refs(name)
        assert n == len(vals), (name, n, len(vals))
        return self.set_raw(c, vrs, vals)

    def get(self, c: int, name: str) -> tuple[int, list[float]]:
        vrs, n = self.refs(name)
        return self.get_raw(c, vrs, n)

    def step(self, c: int, t: float, h: float) -> int:
        if self.version == 2:
            return self.lib.fmi2DoStep(c, t, h, 1)
        b = [c_bool() for _ in range(3)]
        last = c_double()
        return self.lib.fmi3DoStep(c, t, h, True, *(ctypes.byref(x) for x in b),
                                   ctypes.byref(last))

    def reset(self, c: int) -> int:
        return getattr(self.lib, f"fmi{self.version}Reset")(c)

    def terminate(self, c: int) -> int:
        return getattr(self.lib, f"fmi{self.version}Terminate")(c)

    def free(self, c: int | None) -> None:
        getattr(self.lib, f"fmi{self.version}FreeInstance")(c)

    def last_error(self) -> str:
        """Text of the last logged error ('' if none)."""
        errs = [m for m in self.messages if m[0] == ERROR]
        return errs[-1][2] if errs else ""
