"""The per-sample FMI calls in C (:mod:`cosim._native.fmi_calls`) against fmpy's path: the same
outputs bit for bit over a run, the same exception and end reason on an FMU error, FMI 2 and 3;
fmpy's path whenever an ``fmiCallLogger`` is set or a subclass overrides the calls."""

from __future__ import annotations

import ctypes
import math
import re
import struct

import fmpy.fmi1
import pytest
from _fmu_support import fmu
from cosim._native.fmi_calls import FmiCalls
from fmpy.fmi1 import FMICallException

import cosim.fmu_slave as fs
import cosim.runner
from cosim.config import RunConfig
from cosim.fmu_slave import ControllerSlave
from cosim.runner import execute

CASES = [("preview", "paper", 2), ("preview", "other", 3), ("linear", "paper", 3),
         ("linear", "other", 2)]
#: the FMI functions of a sample, as fmpy's _call names them
SAMPLE = {f"fmi{v}{n}" for v, ns in ((2, ("SetReal", "GetReal", "DoStep")),
                                      (3, ("SetFloat64", "GetFloat64", "DoStep"))) for n in ns}


def _bits(values: list[float]) -> bytes:
    return struct.pack(f"{len(values)}d", *values)


def _samples(slave: ControllerSlave, n: int = 120) -> list[float]:
    """Outputs of n samples with varied inputs, then of a restart (reset) and n more."""
    T = slave.info.T
    out: list[float] = []
    for t0 in (0.0, 0.5):
        slave.start(t0)
        for k in range(n):
            f_n = 10.0 + 3.0 * math.sin(0.1 * k) + k * 1e-3
            preview = [2.0 * math.sin(0.1 * k + 0.3 * i) - 1.0 for i in range(slave.Np)]
            out += slave.exchange(f_n, preview if slave.Np else None)
            slave.do_step(t0 + k * T, T)
    return out


@pytest.fixture
def fmpy_calls(monkeypatch):
    """The FMI functions that went through fmpy's ``_call``, by name."""
    seen: list[str] = []
    call = fmpy.fmi1._FMU._call

    def counting(self, fname, *args):
        seen.append(fname)
        return call(self, fname, *args)

    monkeypatch.setattr(fmpy.fmi1._FMU, "_call", counting)
    return seen


@pytest.mark.parametrize(("controller", "which", "version"), CASES)
def test_compiled_calls_give_fmpys_outputs_bit_for_bit(controller, which, version, fmpy_calls):
    path = fmu(controller, which, version)
    with ControllerSlave(path) as c, ControllerSlave(path) as p:
        assert c._native is not None
        p._native = None  # fmpy's path
        fast = _samples(c)
        assert not SAMPLE & set(fmpy_calls)  # the compiled path never went through fmpy
        slow = _samples(p)
        assert SAMPLE & set(fmpy_calls)
    assert len(fast) == 6 * 120 and all(math.isfinite(x) for x in fast)
    assert _bits(fast) == _bits(slow)


def test_a_missing_output_reads_nan_through_both_paths(tmp_path):
    from test_fmu_user import _edit_model_description

    def drop_e(text: str) -> str:
        text = re.sub(r'\s*<Float64 name="e"[^>]*/>', "", text)
        return re.sub(r'\s*<(Output|InitialUnknown) valueReference="3"[^>]*/>', "", text)

    path = _edit_model_description(fmu("linear", "paper", 3), tmp_path / "no-e.fmu", drop_e)
    with ControllerSlave(path) as c, ControllerSlave(path) as p:
        p._native = None
        for s in (c, p):
            s.start(0.0)
        fast, slow = c.exchange(12.0), p.exchange(12.0)
    assert math.isnan(fast[1]) and math.isnan(slow[1])
    assert _bits([fast[0], fast[2]]) == _bits([slow[0], slow[2]])


def _errors(s: ControllerSlave) -> list[tuple[str, str, int]]:
    """What each failing call raises: a NaN input (set refuses it), a step that is no multiple of
    T (doStep refuses it), an unknown output reference (get refuses it; both paths read this
    buffer)."""
    s.start(0.0)
    bad = [lambda: s.exchange(math.nan, [0.0] * s.Np), lambda: s.do_step(0.0, 0.5 * s.info.T),
           lambda: s.exchange(1.0, [0.0] * s.Np)]
    out = []
    for i, call in enumerate(bad):
        if i == 2:
            s._out_vr[0] = 9999
        with pytest.raises(FMICallException) as err:
            call()
        out.append((str(err.value), err.value.function, err.value.status))
    return out


@pytest.mark.parametrize("version", [2, 3])
def test_an_error_status_raises_fmpys_exception_through_both_paths(version):
    path = fmu("preview", "paper", version)
    with ControllerSlave(path) as c, ControllerSlave(path) as p:
        p._native = None
        got = {"C": _errors(c), "fmpy": _errors(p)}
    assert got["C"] == got["fmpy"]
    set_, get, step = fs._SAMPLE_CALLS[version]
    assert [e[1] for e in got["C"]] == [set_, step, get] and {e[2] for e in got["C"]} == {3}
    assert got["C"][0][0] == f"{set_} failed with status 3 (error)."


class _DropoutSlave(ControllerSlave):
    """The sensor reads NaN from sample ``after`` on: the FMU refuses it (its set call fails).
    Overrides ``exchange``, not one of the calls: the compiled path still runs."""

    after = 40

    def exchange(self, f_n, preview=None):
        self.n = getattr(self, "n", 0) + 1
        return super().exchange(math.nan if self.n > self.after else f_n, preview)


@pytest.mark.parametrize("version", [2, 3])
def test_an_fmu_fault_mid_run_ends_the_run_alike_through_both_paths(tmp_path, monkeypatch, version):
    monkeypatch.setattr(cosim.runner, "ControllerSlave", _DropoutSlave)
    cfg = RunConfig(world="model", fmi_version=version, duration=3.0)
    fast = execute(cfg, tmp_path / "c.csv")
    monkeypatch.setattr(fs, "FmiCalls", None)
    slow = execute(cfg, tmp_path / "p.csv")
    set_ = fs._SAMPLE_CALLS[version][0]
    assert fast.end_reason == slow.end_reason == f"FMU fault: {set_} failed with status 3 (error)."
    assert fast.samples == slow.samples and not fast.completed
    assert (tmp_path / "c.csv").read_bytes() == (tmp_path / "p.csv").read_bytes()


@pytest.mark.parametrize("version", [2, 3])
def test_a_run_is_the_same_table_through_both_paths(tmp_path, monkeypatch, fmpy_calls, version):
    cfg = RunConfig(world="model", contour="step", fmi_version=version, duration=2.0)
    fast = execute(cfg, tmp_path / "c.csv")
    assert fast.completed and not SAMPLE & set(fmpy_calls)
    monkeypatch.setattr(fs, "FmiCalls", None)
    slow = execute(cfg, tmp_path / "p.csv")
    assert SAMPLE & set(fmpy_calls)
    assert (tmp_path / "c.csv").read_bytes() == (tmp_path / "p.csv").read_bytes()
    assert fast.summary == slow.summary


def test_a_call_logger_sees_every_call():
    path = fmu("preview", "paper", 2)
    with ControllerSlave(path) as c, ControllerSlave(path) as p:
        messages: list[str] = []
        p._fmu.fmiCallLogger = messages.append
        assert _bits(_samples(c, 10)) == _bits(_samples(p, 10))
    per_call = [m.split("(")[0] for m in messages if m.split("(")[0] in SAMPLE]
    assert per_call == ["fmi2SetReal", "fmi2GetReal", "fmi2DoStep"] * 20


def test_a_subclass_that_overrides_a_call_runs_fmpys_path():
    class Seen(ControllerSlave):
        def outputs(self):
            return super().outputs()

    with Seen(fmu("linear", "paper", 2)) as s, ControllerSlave(fmu("linear", "paper", 2)) as c:
        assert s._native is None and c._native is not None


def test_the_compiled_calls_refuse_bad_arguments():
    u3, d3 = (ctypes.c_uint * 3)(), (ctypes.c_double * 3)()
    good = dict(version=2, set_fn=1, get_fn=1, step_fn=1, component=1, in_vr=u3, n_in_vr=1,
                inputs=d3, n_in=1, out_vr=u3, slots=(0, 1, 2), outputs=d3, error=FMICallException,
                names=("s", "g", "d"))
    FmiCalls(*good.values())
    for bad, message in (({"version": 4}, "version must be 2 or 3"),
                         ({"slots": (0, -1, 2)}, "slots are not 0..n-1"),
                         ({"component": 0}, "a null component"),
                         ({"n_in_vr": 2}, "1 <= n_in_vr <= n_in"),
                         ({"n_in": 2, "inputs": (ctypes.c_double * 1)()}, "inputs holds 8 bytes")):
        with pytest.raises(ValueError, match=re.escape(message)):
            FmiCalls(*{**good, **bad}.values())
