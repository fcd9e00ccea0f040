"""The JR3 sensor model's step in C (bullet_scene._native.jr3) is pinned equal, bit for bit, to
the numpy step it replaces (issue 16: a fast path must not change a table), and its error
handling."""

import numpy as np
import pytest
from _blas_forms import require_form
from bullet_scene._native.jr3 import jr3_plan, jr3_run, jr3_step, small_matmul

from bullet_scene.force_noise import Jr3Sensor


def _pair(stage, quantise, noise_counts=1.0):
    made = [Jr3Sensor(0.028, np.random.default_rng(4), stage=stage, quantise=quantise,
                      noise_counts=noise_counts) for _ in range(2)]
    require_form(made[0]._mode, "the JR3 filter's matmul")
    assert made[0]._mode is not None  # built, and numpy's matmul reproduced
    made[1]._mode = None  # the numpy step
    return made


@pytest.mark.parametrize("stage", [1, 3, 6])
@pytest.mark.parametrize("quantise", [True, False])
def test_the_compiled_step_equals_the_numpy_step(stage, quantise):
    """600 steps of forces from 1 mN to 10 N, zero forces among them, a reset half-way: the
    same readings and the same filter state, byte for byte (the sign of zero included), from
    the same draws."""
    a, b = _pair(stage, quantise)
    f = np.array([3.0, -11.0])
    assert a.reset(f).tobytes() == b.reset(f).tobytes()
    rng = np.random.default_rng(1)
    for k in range(600):
        f = rng.normal(size=2) * 10.0 ** rng.integers(-3, 2) if k % 50 else np.zeros(2)
        if k == 300:  # a new state array: the compiled step's plan is made anew
            assert a.reset(f).tobytes() == b.reset(f).tobytes()
        ya, yb = a.step(f), b.step(f)
        assert ya.tobytes() == yb.tobytes(), k
        assert a._x.tobytes() == b._x.tobytes(), k
    assert a.rng.random() == b.rng.random()  # the same number of draws


def test_a_noiseless_sensor_at_zero_force_reads_the_same_signed_zeros():
    a, b = _pair(3, True, noise_counts=0.0)
    for f in (np.zeros(2), -np.zeros(2), np.array([-1e-9, 0.0])):
        a.reset(f), b.reset(f)
        for _ in range(5):
            assert a.step(f).tobytes() == b.step(f).tobytes()


def test_the_probe_tells_the_forms_apart():
    """The plain sum (form 2) is not numpy's matmul here, so the probe is not vacuous."""
    rng = np.random.default_rng(2)
    x, m = rng.normal(size=(2, 3)), rng.normal(size=(3, 3))
    out = np.empty((2, 3))
    differ = 0
    for _ in range(50):
        x, m = rng.normal(size=(2, 3)), rng.normal(size=(3, 3))
        small_matmul(x, np.ascontiguousarray(m.T), 2, out)
        differ += out.tobytes() != (x @ m).tobytes()
    assert differ > 10


def test_jr3_step_error_handling():
    s = 3
    x, ad, dr, lq, w, y = (np.zeros((2, s)), np.eye(s), np.zeros(s), np.eye(s), np.zeros((2, s)),
                           np.empty(2))
    jr3_step(x, ad, dr, lq, w, 1.0, 2.0, 0.01, True, 0, y)
    with pytest.raises(ValueError, match="mode must be"):
        jr3_step(x, ad, dr, lq, w, 1.0, 2.0, 0.01, True, 3, y)
    with pytest.raises(ValueError, match="x must be"):
        jr3_step(np.zeros((3, s)), ad, dr, lq, w, 1.0, 2.0, 0.01, True, 0, y)
    with pytest.raises(ValueError, match="x must be a writable"):
        jr3_step(np.zeros((2, 2 * s))[:, ::2], ad, dr, lq, w, 1.0, 2.0, 0.01, True, 0, y)
    with pytest.raises(ValueError, match="Ad must be"):
        jr3_step(x, np.eye(s + 1), dr, lq, w, 1.0, 2.0, 0.01, True, 0, y)
    with pytest.raises(ValueError, match="Lq must be"):
        jr3_step(x, ad, dr, np.eye(s).T[:, :2], w, 1.0, 2.0, 0.01, True, 0, y)
    with pytest.raises(ValueError, match="y must be a writable"):
        jr3_step(x, ad, dr, lq, w, 1.0, 2.0, 0.01, True, 0, np.frombuffer(bytes(16)))
    with pytest.raises(ValueError, match="B must be"):
        small_matmul(x, np.zeros((2, 3)), 0, np.empty((2, 3)))


def test_jr3_plan_steps_as_jr3_step_and_checks_its_operands():
    """jr3_run over a plan is jr3_step with the same operands (x updated in place, the same
    reading); the plan checks the operands as jr3_step does."""
    rng = np.random.default_rng(3)
    s = 3
    ad, dr, lq = rng.normal(size=(s, s)), rng.normal(size=s), rng.normal(size=(s, s))
    x1, w = rng.normal(size=(2, s)), rng.normal(size=(2, s))
    x2, y1, y2 = x1.copy(), np.empty(2), np.empty(2)
    plan = jr3_plan(x2, ad, dr, lq, w, 0.01, True, 0)
    for k in range(3):
        jr3_step(x1, ad, dr, lq, w, 1.0 + k, -2.0, 0.01, True, 0, y1)
        jr3_run(plan, 1.0 + k, -2.0, y2)
        assert (x1.tobytes(), y1.tobytes()) == (x2.tobytes(), y2.tobytes())
    with pytest.raises(ValueError, match="Lq must be"):
        jr3_plan(x2, ad, dr, np.eye(s + 1), w, 0.01, True, 0)
    with pytest.raises(ValueError, match="mode must be"):
        jr3_plan(x2, ad, dr, lq, w, 0.01, True, 5)
    with pytest.raises(TypeError, match="4 arguments"):
        jr3_run(plan, 1.0, 2.0)
    with pytest.raises(ValueError, match="y must be a writable"):
        jr3_run(plan, 1.0, 2.0, np.empty(3))
