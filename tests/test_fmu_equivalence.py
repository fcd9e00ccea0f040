"""FMU = Python reference (eqs. 13-16, eq. 21), time semantics, and the FMUs in OSP libcosim."""

from __future__ import annotations

import dataclasses
import zlib

import numpy as np
import pytest
from _fmu_support import CASES, designs, fmu
from numpy.testing import assert_allclose

from fmus.bench import open_slave
from fmus.reference import reference_for

N_SAMPLES = 10_000


def _io_refs(slave_md, vrs, version, controller):
    """Input VRs/#values and output VRs/#values for the slave's variable table."""
    def elems(name):
        return [v.valueReference for v in slave_md.modelVariables if v.name.startswith(name + "[")]

    if version == 2:
        ins = [vrs["f_n"], *elems("preview")]
        outs = [vrs["v_n"], vrs["e"], vrs["u"], *elems("x_hat")]
        return ins, len(ins), outs, len(outs)
    ins = [vrs["f_n"]] + ([vrs["preview"]] if controller == "preview" else [])
    outs = [vrs["v_n"], vrs["e"], vrs["u"]] + ([vrs["x_hat"]] if controller == "preview" else [])
    return ins, None, outs, None


class _Slave:
    """Uniform set/get/step over fmpy's FMU2Slave / FMU3Slave."""

    def __init__(self, fmu_obj, version):
        self.f, self.v = fmu_obj, version

    def set(self, vrs, values):
        (self.f.setReal if self.v == 2 else self.f.setFloat64)(vrs, list(values))

    def get(self, vrs, n=None):
        if self.v == 2:
            return list(self.f.getReal(vrs))
        return list(self.f.getFloat64(vrs, nValues=n) if n else self.f.getFloat64(vrs))

    def step(self, t, h):
        self.f.doStep(t, h)


@pytest.mark.parametrize(("controller", "which", "version"), CASES)
def test_fmu_equals_reference_over_10000_random_samples(controller, which, version):
    design = designs()[(controller, which)]
    ref = reference_for(design)
    Np = getattr(design, "Np", 0)
    n = getattr(design, "n", 0)
    rng = np.random.default_rng(zlib.crc32(f"{controller}{which}{version}".encode()))
    f_n = design.f_d + rng.normal(0.0, 3.0, N_SAMPLES)
    preview = rng.normal(0.0, 2.0, (N_SAMPLES, Np))
    got = np.empty((N_SAMPLES, 3 + n))
    want = np.empty_like(got)
    with open_slave(fmu(controller, which, version)) as (f, md, vrs):
        s = _Slave(f, version)
        ins, _, outs, _ = _io_refs(md, vrs, version, controller)
        n_out = 3 + n
        for k in range(N_SAMPLES):
            s.set(ins, [f_n[k], *preview[k]])
            got[k] = s.get(outs, n_out if version == 3 else None)
            o = ref.outputs(f_n[k], preview[k]) if controller == "preview" else ref.outputs(f_n[k])
            want[k, :3] = (o.v_n, o.e, o.u)
            if n:
                want[k, 3:] = o.x_hat
            v = ref.step(f_n[k], preview[k]) if controller == "preview" else ref.step(f_n[k])
            assert v == o.v_n
            s.step(k * design.T, design.T)
    for j in range(got.shape[1]):
        scale = np.sqrt(np.mean(want[:, j] ** 2))
        # relative to each value, with a floor of 1e-12 of the signal's RMS near zero crossings
        assert_allclose(got[:, j], want[:, j], rtol=1e-12, atol=1e-12 * scale)
    assert np.all(np.isfinite(got))
    assert np.std(got[:, 0]) > 0


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("controller", ["preview", "linear"])
def test_a_step_of_m_samples_holds_the_inputs(controller, version):
    design = designs()[(controller, "other")]
    ref = reference_for(design)
    Np = getattr(design, "Np", 0)
    T = design.T
    with open_slave(fmu(controller, "other", version)) as (f, md, vrs):
        s = _Slave(f, version)
        ins, _, _, _ = _io_refs(md, vrs, version, controller)
        t, k = 0.0, 0
        rng = np.random.default_rng(5)
        for m in (1, 3, 1, 7, 2):
            x = [design.f_d + rng.normal(), *rng.normal(size=Np)]
            s.set(ins, x)
            before = s.get([vrs["v_n"]])[0]
            for j in range(m):
                expect = ref.step(x[0], x[1:]) if Np else ref.step(x[0])
                if j == 0:  # v_n read at t_k is the first of the m samples
                    assert before == pytest.approx(expect, rel=1e-12, abs=1e-15)
            s.step(t, m * T)
            k += m
            t = k * T  # the next communication point: t0 + k T
        # after the last step, with the inputs held, v_n is the output of the next sample
        o = ref.outputs(x[0], x[1:]) if Np else ref.outputs(x[0])
        assert s.get([vrs["v_n"]])[0] == pytest.approx(o.v_n, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("version", [2, 3])
def test_direct_feedthrough_reads_do_not_advance_the_state(version):
    design = designs()[("preview", "paper")]
    ref = reference_for(design)
    with open_slave(fmu("preview", "paper", version)) as (f, md, vrs):
        s = _Slave(f, version)
        ins, _, _, _ = _io_refs(md, vrs, version, "preview")
        p = [0.5] * design.Np
        s.set(ins, [12.0, *p])
        a = s.get([vrs["v_n"]])[0]
        assert s.get([vrs["v_n"]])[0] == a  # reading twice: same sample
        s.set(ins, [13.0, *p])  # new inputs at the same time point: recomputed at once
        b = s.get([vrs["v_n"]])[0]
        assert b == pytest.approx(ref.outputs(13.0, p).v_n, rel=1e-12)
        assert b != a
        s.step(0.0, design.T)
        ref.step(13.0, p)
        assert s.get([vrs["v_n"]])[0] == pytest.approx(ref.outputs(13.0, p).v_n, rel=1e-12)


@pytest.mark.parametrize("version", [2, 3])
def test_parameters_set_before_initialisation_are_used(version, tmp_path):
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    design = designs()[("preview", "paper")]
    changed = dataclasses.replace(design, f_d=8.0, K=tuple(2 * k for k in design.K),
                                  Kt=1.0e4)
    path = fmu("preview", "paper", version)
    md = fmpy.read_model_description(str(path))
    unzip = fmpy.extract(str(path), str(tmp_path / "u"))
    cls = FMU2Slave if version == 2 else FMU3Slave
    f = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="p")
    f.instantiate()
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    s = _Slave(f, version)
    if version == 2:
        s.set([vrs["f_d"], vrs["Kt"]], [8.0, 1.0e4])
        s.set([vrs[f"K[{i + 1}]"] for i in range(design.n)], changed.K)
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
    else:
        s.set([vrs["f_d"], vrs["Kt"], vrs["K"]], [8.0, 1.0e4, *changed.K])
        f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    ins, _, _, _ = _io_refs(md, vrs, version, "preview")
    ref = reference_for(changed)
    for k in range(50):
        x = [9.0 + 0.1 * k, *([0.2] * design.Np)]
        s.set(ins, x)
        assert s.get([vrs["v_n"]])[0] == pytest.approx(ref.step(x[0], x[1:]), rel=1e-12)
        s.step(k * design.T, design.T)
    f.terminate()
    f.freeInstance()


@pytest.mark.parametrize(("controller", "which"), [("preview", "paper"), ("linear", "paper"),
                                                    ("preview", "other"), ("linear", "other")])
def test_fmi2_fmus_run_in_libcosim(controller, which):
    libcosim = pytest.importorskip("libcosimpy.CosimExecution")
    from fmpy import read_model_description
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    design = designs()[(controller, which)]
    path = fmu(controller, which, 2)
    vr = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
    Np = getattr(design, "Np", 0)
    step_ns = round(design.T * 1e9)
    ex = libcosim.CosimExecution.from_step_size(step_size=step_ns)
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="ctrl"))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    man = CosimManipulator.create_override()
    ex.add_manipulator(man)
    x1 = [design.f_d + 1.5, *np.linspace(-0.5, 0.5, Np)]
    in_vr = [vr["f_n"], *[vr[f"preview[{i + 1}]"] for i in range(Np)]]
    for r, val in zip(in_vr, x1, strict=True):
        ex.real_initial_value(idx, r, float(val))
    ref = reference_for(design)
    assert ex.step(10)
    for _ in range(10):
        ref.step(x1[0], x1[1:]) if Np else ref.step(x1[0])
    got = obs.last_real_values(idx, [vr["v_n"], vr["e"], vr["u"]])
    o = ref.outputs(x1[0], x1[1:]) if Np else ref.outputs(x1[0])
    assert_allclose(got, [o.v_n, o.e, o.u], rtol=1e-12)
    # change the inputs through the override manipulator and run on
    x2 = [design.f_d - 2.0, *([0.3] * Np)]
    man.slave_real_values(idx, in_vr, [float(v) for v in x2])
    assert ex.step(5)
    for _ in range(5):
        ref.step(x2[0], x2[1:]) if Np else ref.step(x2[0])
    got = obs.last_real_values(idx, [vr["v_n"]])
    o = ref.outputs(x2[0], x2[1:]) if Np else ref.outputs(x2[0])
    assert got[0] == pytest.approx(o.v_n, rel=1e-12)
    assert np.isfinite(got[0]) and got[0] != 0.0
