"""What becomes of a sample after the controller answers, pinned to the forms it replaced
(issue 16: a fast path must not change a table or a summary): the truth probe's normal error
in C against the numpy form, bit for bit; the metrics' comparisons against max/min; the table
writer's gathered lines against one write a line."""

import math
from dataclasses import astuple

import numpy as np
import pytest
from _blas_forms import needs_form
from cosim._native.rows import dot2, normal_error

import cosim.observers as observers
from bullet_scene.workpiece import EdgeQuery
from cosim.metrics import FollowMetrics
from cosim.observers import TruthProbe
from cosim.sample import Sample, format_row
from cosim.table import AtomicCsvWriter


def _unit(v):
    return v / np.linalg.norm(v)


def _normal_pairs(rng, n):
    """(true normal, estimate) pairs: random, nearly parallel, opposite, signed zeros."""
    out = []
    for i in range(n):
        a = _unit(rng.normal(size=2))
        b = _unit(a + rng.normal(size=2) * 10.0 ** rng.integers(-9, 1)) if i % 3 else -a
        out.append((a, b))
    out += [(np.array([-1.0, 0.0]), np.array([-1.0, -0.0])),
            (np.array([0.0, -0.0]), np.array([-0.0, 0.0])),
            (np.array([1.0, 0.0]), np.array([math.nan, 0.0]))]
    return out


@needs_form(observers._DOT_MODE, "the truth probe's 2-vector dot")
def test_the_probe_found_numpys_dot_and_the_forms_differ():
    """The probe chose a form here (the C module is built), and the other form is not numpy's
    dot on these vectors, so choosing matters."""
    assert observers._DOT_MODE in (0, 1)
    rng = np.random.default_rng(5)
    other = 1 - observers._DOT_MODE
    pairs = [(rng.normal(size=2), rng.normal(size=2)) for _ in range(200)]
    assert sum(dot2(*a.tolist(), *b.tolist(), other) != float(a @ b) for a, b in pairs) > 10


@needs_form(observers._DOT_MODE, "the truth probe's 2-vector dot")
def test_normal_error_equals_the_numpy_form_bit_for_bit():
    rng = np.random.default_rng(11)
    mode = observers._DOT_MODE
    for a, b in _normal_pairs(rng, 3000):
        want = math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b))
        got = normal_error(*a.tolist(), *b.tolist(), mode)
        assert got.hex() == want.hex() or (math.isnan(got) and math.isnan(want)), (a, b)


def test_normal_error_error_handling():
    with pytest.raises(TypeError, match="5 arguments"):
        normal_error(1.0, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="mode must be"):
        normal_error(1.0, 0.0, 1.0, 0.0, 2)
    with pytest.raises(TypeError):
        dot2(1.0, "x", 1.0, 0.0, 0)


class _Truth:
    def __init__(self, f):
        self.f = f

    def true_force(self):
        return self.f


class _Edges:
    def __init__(self, q):
        self.q = q

    def at(self, tcp):
        return self.q


def _filled(q, f, n_hat, mode, monkeypatch):
    monkeypatch.setattr(observers, "_DOT_MODE", mode)
    s = Sample()
    TruthProbe(_Truth(f), _Edges(q), 0.004).fill(s, 3, np.zeros(2), n_hat)
    return s


@needs_form(observers._DOT_MODE, "the truth probe's 2-vector dot")
def test_the_probes_two_paths_fill_the_same_sample(monkeypatch):
    """The compiled path and the numpy form (the C module missing, or numpy's dot of a form
    the probe does not know) write the same row, character for character."""
    rng = np.random.default_rng(12)
    mode = observers._DOT_MODE
    assert mode is not None
    for a, b in _normal_pairs(rng, 300):
        q = EdgeQuery(float(rng.normal()) * 1e-3, rng.normal(size=2), a, np.array([-a[1], a[0]]),
                      float(rng.uniform(0.0, 1.0)))
        f = rng.normal(size=2) * 10.0
        fast = _filled(q, f, b, mode, monkeypatch)
        slow = _filled(q, f, b, None, monkeypatch)
        assert format_row(fast) == format_row(slow)


def _max_min_add(m, f_true, e_meas, tracking, s):
    """FollowMetrics.add as it was written with max and min (the form the comparisons keep)."""
    e = f_true - m.f_d
    m.n += 1
    m.sum_e += e
    m.sum_e2 += e * e
    m.peak_e = max(m.peak_e, abs(e))
    m.sum_meas_e2 += e_meas * e_meas
    if not (m.band[0] <= f_true <= m.band[1]):
        m.outside += 1
        m.run_outside += 1
        m.longest_outside = max(m.longest_outside, m.run_outside)
    else:
        m.run_outside = 0
    m.sum_track2 += tracking * tracking
    m.peak_track = max(m.peak_track, abs(tracking))
    m.min_force = min(m.min_force, f_true)
    m.max_force = max(m.max_force, f_true)
    if m.s_start is None:
        m.s_start = s
    m.s_end = s


def test_metrics_add_keeps_what_max_and_min_kept():
    """Forces in and out of the band, nans among them (a comparison with nan is false, as in
    max and min): the same state after every sample."""
    rng = np.random.default_rng(13)
    a, b = FollowMetrics(f_d=10.0, T=0.028), FollowMetrics(f_d=10.0, T=0.028)
    for k in range(2000):
        f = float(rng.normal(10.0, 2.0)) if k % 97 else math.nan
        args = (f, float(rng.normal()), float(rng.normal()) * 1e-3 if k % 89 else math.nan,
                k * 1e-3)
        a.add(*args)
        _max_min_add(b, *args)
        assert repr(vars(a)) == repr(vars(b)), k
    assert a.longest_outside > 1 and repr(a.summary()) == repr(b.summary())


def test_the_writer_gathers_lines_and_writes_them_all_in_order(tmp_path):
    n = 3 * AtomicCsvWriter.ROWS_PER_WRITE + 7
    out = tmp_path / "run.csv"
    with AtomicCsvWriter(out, ["a", "b"]) as w:
        for i in range(n):
            w.write(f"{i},{-i}")
        w.commit()
    assert out.read_text() == "a,b\n" + "".join(f"{i},{-i}\n" for i in range(n))
    with pytest.raises(RuntimeError), AtomicCsvWriter(tmp_path / "x.csv", ["a"]) as w:
        for i in range(n):
            w.write(str(i))
        raise RuntimeError("interrupted")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


def test_robot_sample_fills_each_field_by_name():
    """RobotSide.sample calls Sample positionally (its fields' order): each value lands in the
    field of its name, and the truth fields are left to the probe (nan)."""
    from types import SimpleNamespace

    from cosim.robot_side import RobotSide

    robot = SimpleNamespace(
        t=1.0, phases=SimpleNamespace(label="follow"), tcp=np.array([2.0, 3.0]),
        spx=4.0, spy=5.0, f=np.array([6.0, 7.0]), f_n=8.0, n_hat=np.array([9.0, 10.0]),
        v_n=11.0, v_t=12.0, vpx=13.0, vpy=14.0, preview=[15.0])
    got = RobotSide.sample(robot, 16.0, 17.0)
    want = Sample(time_s=1.0, phase="follow", tcp_x_m=2.0, tcp_y_m=3.0, setpoint_x_m=4.0,
                  setpoint_y_m=5.0, force_meas_x_N=6.0, force_meas_y_N=7.0,
                  force_meas_normal_N=8.0, force_error_N=16.0, normal_est_x=9.0,
                  normal_est_y=10.0, v_n_cmd_m_per_s=11.0, v_t_cmd_m_per_s=12.0,
                  v_x_cmd_m_per_s=13.0, v_y_cmd_m_per_s=14.0, u_N_per_s=17.0, preview=[15.0])
    assert repr(got) == repr(want)
    assert all(type(v) is float for v in astuple(got) if not isinstance(v, (str, list)))


def test_format_slots_error_handling_and_the_other_paths():
    """The compiled line reads a Sample's own slots only: a subclass, a preview that is not a
    list and an unset field take the other paths or fail as attribute access fails."""
    from cosim._native.rows import format_slots

    from cosim.sample import _FIXED_SLOTS, _PREVIEW_SLOT, format_row_py

    s = Sample(1.0, "follow", preview=[0.5])
    assert format_slots(s, _FIXED_SLOTS, _PREVIEW_SLOT, np.floating) == format_row_py(s)

    class Sub(Sample):
        __slots__ = ()

    r = Sub(1.0, "follow", preview=[0.5])
    assert format_row(r) == format_row_py(r)
    s.preview = (0.5,)
    assert format_slots(s, _FIXED_SLOTS, _PREVIEW_SLOT, np.floating) is None
    assert format_row(s) == format_row_py(s)
    with pytest.raises(AttributeError, match="preview"):
        format_row(Sample.__new__(Sample))
    s.preview = [0.5]
    with pytest.raises(TypeError, match="member descriptor"):
        format_slots(s, (Sample.__dict__["__init__"],), _PREVIEW_SLOT, np.floating)
    with pytest.raises(TypeError, match="slot of this type"):
        format_slots(object(), _FIXED_SLOTS, _PREVIEW_SLOT, np.floating)
    with pytest.raises(TypeError, match="tuple"):
        format_slots(s, list(_FIXED_SLOTS), _PREVIEW_SLOT, np.floating)
