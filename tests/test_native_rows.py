"""The run table's CSV line in C (cosim._native.rows) is pinned equal, character for character,
to the Python form (issue 16: a fast path must not change a table), and its error handling."""

import math
import struct

import numpy as np
import pytest
from cosim._native.rows import fast_float_repr, float_repr
from cosim._native.rows import format_row as format_row_c

from cosim.sample import _FIXED, Sample, format_row, format_row_py


def _random_float(rng):
    kind = rng.integers(0, 6)
    if kind == 0:  # any bit pattern: subnormals, huge, tiny, signed zeros, nan, inf
        return struct.unpack("<d", rng.bytes(8))[0]
    if kind == 1:
        return float(rng.choice([0.0, -0.0, math.inf, -math.inf, math.nan, 1e16, 1e-5, 0.1]))
    if kind == 2:
        return np.float64(rng.normal() * 10.0 ** rng.integers(-20, 20))
    if kind == 3:
        return np.float32(rng.normal())
    if kind == 4:
        return int(rng.integers(-5, 5))  # not a float: str
    return float(rng.normal() * 10.0 ** rng.integers(-300, 300))


def test_format_row_equals_the_python_form_character_for_character():
    rng = np.random.default_rng(7)
    for _ in range(400):
        values = {f.name: _random_float(rng) for f in _FIXED if f.name != "phase"}
        s = Sample(phase=str(rng.choice(["approach", "follow", "stopped"])), **values,
                   preview=[_random_float(rng) for _ in range(rng.integers(0, 12))])
        assert format_row(s) == format_row_py(s)
    s.preview = tuple(s.preview)  # not a list: the Python form answers, the same text
    assert format_row(s) == format_row_py(s)


def test_format_row_c_error_handling():
    assert format_row_c((1.5, "x", True, None), [np.float16(0.5)], np.floating) == "1.5,x,True,None,0.5"
    with pytest.raises(TypeError):
        format_row_c([1.0], [], np.floating)  # values must be a tuple
    with pytest.raises(TypeError):
        format_row_c((1.0,), (2.0,), np.floating)  # preview must be a list
    with pytest.raises(TypeError):
        format_row_c((1.0, object()), [], 3)  # isinstance(v, 3)

    class Bad:
        def __str__(self):
            raise ValueError("no text")

    with pytest.raises(ValueError, match="no text"):
        format_row_c((1.0, Bad()), [], np.floating)


def _repr_cases(rng, n):
    """Doubles of a run table's kinds and the hard ones: log-uniform magnitudes over the fast
    form's range and beyond, short decimals, random bit patterns, neighbours of the powers of
    ten and two (the interval's edges, the asymmetric interval below a power of two)."""
    out = list(10.0 ** rng.uniform(-17.0, 17.0, n)) + list(rng.normal(0.0, 1.0, n // 4))
    out += [round(float(a), int(d)) for a, d in zip(rng.uniform(-100.0, 100.0, n // 4),
                                                     rng.integers(0, 9, n // 4), strict=True)]
    out += list(rng.integers(0, 2**63, n // 4, dtype=np.int64).view(np.float64))
    for base in [10.0 ** i for i in range(-16, 17)] + [2.0 ** i for i in range(-55, 55)]:
        lo = hi = base
        for _ in range(8):
            lo, hi = np.nextafter(lo, 0.0), np.nextafter(hi, math.inf)
            out += [lo, hi]
        out.append(base)
    out += [0.0, -0.0, math.inf, -math.inf, math.nan, math.copysign(math.nan, -1.0), 5e-324,
            2.2250738585072014e-308]
    return [float(v) * sign for v in out for sign in (1.0, -1.0)]


def test_the_fast_float_repr_equals_repr():
    """The exact-integer repr (float_repr.h) is CPython's repr on ~250,000 doubles, and it
    answers for nearly all of a run table's magnitudes (the rest go to CPython's)."""
    rng = np.random.default_rng(3)
    handled = 0
    for v in _repr_cases(rng, 40_000):
        fast = fast_float_repr(v)
        if fast is not None:
            handled += 1
            assert fast == repr(v), v
        assert float_repr(v) == repr(v), v
    # above 1e13 a double's binary fraction is short enough for exact ties between two
    # 17-digit candidates (e.g. ...268.25): those dtoa breaks, and so does the fallback
    mags = 10.0 ** rng.uniform(-15.0, 13.0, 20_000)
    assert sum(fast_float_repr(float(v)) is not None for v in mags) > 0.999 * len(mags)
    assert handled > 100_000
    for v in (0.0, -0.0, math.inf, -math.inf, math.nan, math.copysign(math.nan, -1.0)):
        assert fast_float_repr(v) == repr(v)  # written by the fast form, not left to dtoa


def test_format_row_direct_buffer_equals_the_python_form():
    """Rows of floats, numpy.float64 and the phase label (the usual row, written straight into
    one buffer), long rows (a buffer of their own) and rows with cells of other kinds (the
    general path) give the Python form's text."""
    rng = np.random.default_rng(9)
    for i in range(300):
        vals = list(10.0 ** rng.uniform(-16.0, 3.0, 26) * rng.choice([-1.0, 1.0], 26))
        vals = [np.float64(v) if j % 3 == 0 else float(v) for j, v in enumerate(vals)]
        s = Sample(*vals[:1], str(rng.choice(["approach", "settle", "follow", "stopped"])),
                   *vals[1:25], preview=list(rng.normal(0.0, 1.0, int(rng.integers(0, 8)))))
        assert format_row(s) == format_row_py(s)
        s.preview = list(rng.normal(0.0, 1.0, 400 if i % 50 == 0 else 3))  # > 4 kB: malloc
        assert format_row(s) == format_row_py(s)

    class Label(str):
        def __str__(self):
            return "relabelled"

    for odd in ("föllow", Label("follow"), np.float32(0.25), 3):
        s = Sample(1.5, odd, 0.25, preview=[1e-7])
        assert format_row(s) == format_row_py(s)
