"""The preview estimator's envelope gaps in C (bullet_scene._native.preview) are pinned equal, bit
for bit, to the numpy form they replace (issue 16: a fast path must not change a table), and
their error handling."""

import math

import numpy as np
import pytest
from _blas_forms import needs_form
from bullet_scene._native.preview import complex_mul, preview_errors

import cosim.preview_estimator as pe
from cosim.preview_estimator import PreviewEstimator, previewed_force_errors

R, KT = 0.01, 13850.0


@needs_form(pe._FUSED, "the preview estimator's complex multiply")
def test_the_compiled_path_was_built_and_reproduces_numpys_complex_multiply():
    assert pe.NATIVE
    rng = np.random.default_rng(5)
    a = rng.normal(size=64) * 10.0 ** rng.integers(-6, 3, 64) + 1j * rng.normal(size=64)
    b = rng.normal(size=64) + 1j * rng.normal(size=64) * 1e-3
    for x, y, p in zip(a.tolist(), b.tolist(), (a * b).tolist(), strict=True):
        assert complex_mul(pe._FUSED, x.real, x.imag, y.real, y.imag) == (p.real, p.imag)


def _edge(rng, M, noise, shape):
    """M edge points around the tool: a straight edge, a convex or concave corner, an arc, or
    a cluster of readings taken at rest (duplicates), with noise across the edge."""
    s = np.sort(rng.uniform(-0.03, 0.01, M))
    if shape == "straight":
        y = np.zeros(M)
    elif shape == "corner":
        y = np.where(s > 0.002, (s - 0.002) * rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 2), 0.0)
    elif shape == "arc":
        y = 0.02 - np.sqrt(np.maximum(0.02**2 - s**2, 0.0))
    else:  # at rest: a few points read again and again
        s = rng.choice(s[: max(1, M // 4)], M)
        y = np.zeros(M)
    pts = np.column_stack([s, y + noise * rng.normal(size=M)])
    return pts[rng.permutation(M)]


def test_previewed_force_errors_equal_the_numpy_form_bit_for_bit():
    """600 cases: edges of 1 to 60 points (straight, corners, arcs, clusters at rest), Np 1 to
    12, spacing 0 to 1 mm, no noise and noisy points, the tangent's centres or given ones: the
    compiled form's errors equal the numpy form's byte for byte (the sign of zero included)."""
    rng = np.random.default_rng(16)
    native = 0
    for case in range(600):
        M = int(rng.integers(1, 61))
        shape = ("straight", "corner", "arc", "rest")[case % 4]
        noise = (0.0, 1e-5, 1e-4)[case % 3]
        edge = _edge(rng, M, noise, shape)
        Np = int(rng.integers(1, 13))
        spacing = float(rng.choice([0.0, rng.uniform(0, 1e-3)]))
        ang = rng.normal(0.0, 0.3)
        t_hat = np.array([math.cos(ang), math.sin(ang)])
        tcp = np.array([rng.uniform(-0.005, 0.005), R + rng.normal(0.0, 2e-4)])
        centres = None
        if case % 5 == 0:
            centres = tcp + np.arange(Np + 1)[:, None] * spacing * np.array([[1.0, 0.05]])
        args = (tcp, t_hat, spacing, Np, edge, R, KT, noise, centres)
        a = previewed_force_errors(*args, native=True)
        b = previewed_force_errors(*args, native=False)
        assert a.dtype == b.dtype and a.shape == b.shape == (Np,)
        assert a.tobytes() == b.tobytes(), (case, a, b)
        order = ((edge - tcp) @ t_hat).argsort(kind="stable")
        native += pe._native_errors(edge[order], tcp, t_hat, spacing, Np, R, KT, noise,
                                    centres) is not None
    assert 150 < native < 600  # both: the compiled path, and the fallback (short end chords)


@needs_form(pe._FUSED, "the preview estimator's complex multiply")
@pytest.mark.parametrize("max_trail", [400, 7])  # 7: the trail buffer wraps, oldest dropped
def test_the_estimator_along_a_corner_equals_the_numpy_form(max_trail):
    """Two estimators, compiled and numpy, fed the same readings of a tool resting, then
    travelling round a convex corner (the trail, the look-ahead points, rays that saw nothing,
    a jump away from the trail): the same previews every sample, and the same trail."""
    rng = np.random.default_rng(3)
    ests = [PreviewEstimator(R, KT, max_trail=max_trail, noise=1e-5, native=n)
            for n in (True, False)]
    assert ests[0].native and not ests[1].native
    spacing, Np = 0.56e-3, 5
    for k in range(160):
        x = -0.03 + max(0, k - 20) * spacing  # 20 samples at rest first
        tcp = np.array([x, R + 1e-4 * math.sin(k / 7)])
        if k == 100:
            tcp = tcp + 0.05  # far from every trail point: no trail point is kept
        t_hat = np.array([1.0, 0.02 * math.cos(k / 5)])
        t_hat /= np.hypot(*t_hat)
        xs = x + np.arange(Np + 1) * (spacing if k >= 20 else 0.0)
        hits = np.column_stack([xs, np.where(xs > 0.0, 0.5 * xs, 0.0) + 1e-5 * rng.normal(size=Np + 1)])
        if k % 17 == 0:
            hits[rng.integers(0, Np + 1)] = np.nan  # a ray that saw nothing
        if k % 29 == 0:
            hits[:] = np.nan  # none saw anything: the contact point stands in
        fallback = tcp - np.array([0.0, R])
        a, b = (est.update(tcp, t_hat, spacing, hits, fallback) for est in ests)
        assert a.tobytes() == b.tobytes(), k
        trails = [e._buf[e._lo:e._hi] for e in ests]
        assert trails[0].tobytes() == trails[1].tobytes(), k


def test_preview_edge_error_handling():
    from bullet_scene._native.preview import preview_edge

    buf, hits, out = np.zeros((8, 2)), np.zeros((3, 2)), np.zeros((7, 2))
    args = (0.0, 0.0, 0.0, 0.0, 1.0, math.hypot)
    assert preview_edge(buf, 0, 0, 4, hits, *args, out) == (0, 1, 3)
    with pytest.raises(ValueError, match="inconsistent"):
        preview_edge(buf, 0, 0, 3, hits, *args, out)  # buf is not 2 max_trail rows
    with pytest.raises(ValueError, match="inconsistent"):
        preview_edge(buf, 2, 1, 4, hits, *args, out)  # hi < lo
    with pytest.raises(ValueError, match="inconsistent"):
        preview_edge(buf, 0, 0, 4, hits, *args, np.zeros((6, 2)))  # out too small
    with pytest.raises(ValueError, match="hits must be"):
        preview_edge(buf, 0, 0, 4, hits.T, *args, out)
    with pytest.raises(ValueError, match="buf must be"):
        preview_edge(np.frombuffer(bytes(128)).reshape(8, 2), 0, 0, 4, hits, *args, out)
    with pytest.raises(TypeError, match="hypot must be callable"):
        preview_edge(buf, 0, 0, 4, hits, *args[:-1], None, out)

    def broken(a, b):
        raise RuntimeError("hypot failed")

    with pytest.raises(RuntimeError, match="hypot failed"):  # the move test asks hypot
        preview_edge(buf, 0, 1, 4, hits, *args[:-1], broken, out)


def _call(poly=None, out=None, centres=None, hypot=math.hypot, **kw):
    poly = np.array([[0.0, 0.0], [0.001, 0.0], [0.002, 0.0]]) if poly is None else poly
    out = np.empty(3) if out is None else out
    a = dict(tcp=(0.0, 0.01), t=(1.0, 0.0), spacing=5e-4, ext=0.025, mins=(1e-6, 1e-6))
    a.update(kw)
    return preview_errors(poly, out, centres, *a["tcp"], *a["t"], a["spacing"], a["ext"], R, KT,
                          *a["mins"], hypot, True)


def test_preview_errors_error_handling():
    assert _call() is True
    with pytest.raises(ValueError, match="poly must be"):
        _call(poly=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="poly must be"):
        _call(poly=np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="poly must be"):
        _call(poly=np.zeros((4, 2))[::2])  # not contiguous
    with pytest.raises(ValueError, match="at least one point"):
        _call(poly=np.zeros((0, 2)))
    with pytest.raises(ValueError, match="out must be"):
        _call(out=np.empty((3, 1)))
    with pytest.raises(ValueError, match="out must be a writable"):
        _call(out=np.frombuffer(b"12345678" * 3))  # read-only
    with pytest.raises(ValueError, match="centres must be"):
        _call(centres=np.zeros((3, 2)))  # Np + 1 = 4 rows wanted
    with pytest.raises(TypeError, match="hypot must be callable"):
        _call(hypot=None)

    def broken(a, b):
        raise RuntimeError("hypot failed")

    with pytest.raises(RuntimeError, match="hypot failed"):
        _call(hypot=broken)
    with pytest.raises(TypeError):
        preview_errors(np.zeros((2, 2)), np.empty(2))  # too few arguments
    # a first chord shorter than its minimum: not handled (False), out untouched
    out = np.full(3, 7.0)
    assert _call(out=out, mins=(0.01, 1e-6)) is False
    assert _call(out=out, mins=(1e-6, 0.01)) is False
    assert (out == 7.0).all()


@needs_form(pe._ALONG, "the preview estimator's keys along the tangent")
def test_the_sort_along_the_tangent_reproduces_numpys_keys_and_order():
    """The C sort's keys are numpy's ``(edge - tcp) @ t_hat`` byte for byte on the test edges
    (the import-time probe found their form), and its order numpy's stable argsort's, ties
    (points at rest read again and again) included."""
    from bullet_scene._native.preview import along_keys

    assert pe._ALONG is not None
    rng = np.random.default_rng(8)
    for case in range(200):
        M = int(rng.integers(2, 120))
        edge = _edge(rng, M, (0.0, 1e-5)[case % 2], ("straight", "corner", "arc", "rest")[case % 4])
        tcp = np.array([rng.uniform(-0.005, 0.005), R])
        t_hat = np.array([1.0, rng.normal(0.0, 0.1)])
        t_hat /= np.hypot(*t_hat)
        keys = np.empty(M)
        along_keys(edge, *tcp.tolist(), *t_hat.tolist(), pe._ALONG, keys)
        assert keys.tobytes() == ((edge - tcp) @ t_hat).tobytes(), case


@needs_form(pe._ALONG, "the preview estimator's keys along the tangent")
def test_the_unsorted_compiled_path_equals_the_numpy_form_and_searches_short_chords():
    """previewed_force_errors' C path from unsorted points (the sort and the short-chord search
    in C): the numpy form's errors byte for byte, on edges with clusters at rest (short first
    chords), and it decides nearly every case (None: left to numpy)."""
    rng = np.random.default_rng(21)
    decided = searched = 0
    for case in range(400):
        M = int(rng.integers(1, 61))
        shape = ("rest", "straight", "rest", "corner")[case % 4]
        noise = (0.0, 1e-5, 1e-7)[case % 3]
        edge = _edge(rng, M, noise, shape)
        Np = int(rng.integers(1, 9))
        spacing = float(rng.choice([0.0, rng.uniform(0, 1e-3)]))
        t_hat = np.array([1.0, rng.normal(0.0, 0.05)])
        t_hat /= np.hypot(*t_hat)
        tcp = np.array([rng.uniform(-0.005, 0.005), R])
        args = (edge, tcp, t_hat, spacing, Np, R, KT, noise, None)
        c = pe._native_errors(*args, sort=True)
        b = previewed_force_errors(tcp, t_hat, spacing, Np, edge, R, KT, noise, native=False)
        order = ((edge - tcp) @ t_hat).argsort(kind="stable")
        searched += pe._native_errors(edge[order], *args[1:]) is None  # a short first chord
        if c is not None:
            decided += 1
            assert c.tobytes() == b.tobytes(), case
    assert decided >= 395 and searched > 50


@needs_form(pe._ALONG, "the preview estimator's keys along the tangent")
def test_preview_errors_unsorted_error_handling():
    from bullet_scene._native.preview import along_keys, preview_errors_unsorted

    poly, out = np.array([[0.002, 0.0], [0.0, 0.0], [0.001, 0.0]]), np.empty(3)
    args = (0.0, 0.01, 1.0, 0.0, 5e-4, 0.025, R, KT, 1e-6, 1e-6, math.hypot, True)
    assert preview_errors_unsorted(poly, out, None, *args, pe._ALONG) is True
    with pytest.raises(ValueError, match="mode must be"):
        preview_errors_unsorted(poly, out, None, *args, 3)
    with pytest.raises(ValueError, match="poly must be"):
        preview_errors_unsorted(poly.T, out, None, *args, 0)
    nan = poly.copy()
    nan[1, 0] = np.nan  # numpy sorts NaN last: left to it
    assert preview_errors_unsorted(nan, out, None, *args, 0) is False
    with pytest.raises(ValueError, match="out must be"):
        along_keys(poly, 0.0, 0.0, 1.0, 0.0, 0, np.empty(2))
