"""Previewed force errors (eq. 3) from the preview sensor's edge points, for a roller tool.

The preview sensor measures the edge at the points ``i·spacing`` ahead along the current
tangent (i = 0..Np, row 0 under the tool). A roller of radius r does not touch the edge below
its centre: it touches the closest edge point, which near a convex corner stays at the corner
while the centre swings round it. The force error that the edge ahead *would cause* at sample
k+i is therefore computed from the roller's envelope:

* the edge is the polyline through the points measured now and the points measured under the
  tool in the last samples (the sensor has already travelled over the edge behind the tool;
  :class:`PreviewEstimator` keeps that trail, as far back as the roller can reach);
* the future centre ``c_i = tcp + i·spacing·t`` (the tool continuing along the current
  tangent), its gap ``g_i`` to that polyline minus r, and ``p(k+i) = Kt (g_0 - g_i)``.

This is zero on an aligned straight edge and positive where the edge ahead comes towards the
tool (eq. 3 with our sign convention, see :mod:`controllers.preview`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["NATIVE", "PreviewEstimator", "distance_to_polyline", "previewed_force_errors"]

try:  # the compiled envelope gaps and sort (optional at build time; bit-identical to numpy)
    from bullet_scene._native.preview import along_keys as _along_keys
    from bullet_scene._native.preview import complex_mul as _complex_mul
    from bullet_scene._native.preview import preview_edge as _preview_edge
    from bullet_scene._native.preview import preview_errors as _preview_errors
    from bullet_scene._native.preview import preview_errors_unsorted as _preview_errors_unsorted
    from bullet_scene._native.preview import sense_preview as _sense_preview
except ImportError:  # pragma: no cover - no C compiler at install time
    _complex_mul = _preview_edge = _preview_errors = _along_keys = _preview_errors_unsorted = None
    _sense_preview = None


def _numpy_complex_mode() -> bool | None:
    """How numpy multiplies complex numbers here: True for the fused form its SIMD loops use
    on a CPU with FMA (``fma(ar, br, -ai bi)``, ``fma(ar, bi, ai br)``), False for the plain
    one, None if neither matches (or the C module was not built): then the C path is not used.
    A probe of 256 products of a fixed seed, once at import."""
    if _complex_mul is None:
        return None
    rng = np.random.default_rng(16)
    a = rng.normal(size=256) + 1j * rng.normal(size=256)
    b = rng.normal(size=256) + 1j * rng.normal(size=256)
    got = [(p.real, p.imag) for p in (a * b).tolist()]
    args = list(zip(a.real.tolist(), a.imag.tolist(), b.real.tolist(), b.imag.tolist(),
                    strict=True))
    for fused in (True, False):
        if all(_complex_mul(fused, *x) == g for x, g in zip(args, got, strict=True)):
            return fused
    return None


def _numpy_along_mode() -> int | None:
    """How numpy's ``(edge - tcp) @ t_hat`` (a BLAS matrix-vector product) forms each row's
    sum ``dx tx + dy ty`` here: 0 as ``fma(dx, tx, dy ty)`` (OpenBLAS's kernels on a CPU with
    FMA), 1 as ``fma(dy, ty, dx tx)``, 2 plain; None if none matches every row (or the C
    module was not built): then the sort stays numpy's. The keys only order the points (a
    one-point edge needs none), so the probe is of 2 to 600 rows (every size to 40, then
    spread; the estimator's edge has up to ``max_trail + Np + 1``), random points of a fixed
    seed, once at import; a size past the probed ones keeps numpy's sort."""
    if _along_keys is None:
        return None
    rng = np.random.default_rng(17)
    cases = []
    for M in (*range(2, 41), 47, 64, 65, 100, 128, 200, 257, 401, 406, 512, 600):
        scale = 10.0 ** rng.integers(-4, 1)
        edge = rng.normal(size=(M, 2)) * scale
        tcp, t = rng.normal(size=2) * scale, rng.normal(size=2)
        cases.append((edge, tcp, t, ((edge - tcp) @ t).tobytes()))
    out = np.empty(600)
    for mode in (0, 1, 2):
        ok = True
        for edge, tcp, t, want in cases:
            o = out[:len(edge)]
            _along_keys(edge, float(tcp[0]), float(tcp[1]), float(t[0]), float(t[1]), mode, o)
            if o.tobytes() != want:
                ok = False
                break
        if ok:
            return mode
    return None


_FUSED = _numpy_complex_mode()
#: whether the compiled path is in use (built, and numpy's complex multiply reproduced)
NATIVE = _FUSED is not None
#: the form of numpy's along-tangent sums the C sort reproduces (None: numpy sorts)
_ALONG = _numpy_along_mode() if NATIVE else None
#: the largest edge the probe covered (a larger one is sorted by numpy)
_ALONG_MAX_ROWS = 600


def distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of each of ``points`` (N, 2) to the polyline through ``poly`` (M, 2), m."""
    if len(poly) == 1:
        return np.linalg.norm(points - poly[0], axis=1)
    return _distance_c(_as_complex(points), _as_complex(poly))


def _as_complex(xy: np.ndarray) -> np.ndarray:
    """(N, 2) float points as N complex numbers x + iy (a view when already contiguous)."""
    return np.ascontiguousarray(xy, dtype=float).view(np.complex128)[:, 0]


def _distance_c(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """:func:`distance_to_polyline` on complex points: the same arithmetic, in fewer numpy calls
    (the real part of ``a * conj(b)`` is ``ax bx + ay by``; this runs every sample)."""
    a = poly[:-1]
    ab = poly[1:] - a
    ab_c = ab.conj()
    L2 = (ab * ab_c).real
    L2 = np.where(L2 > 0, L2, 1.0)
    ap = points[:, None] - a
    s = (ap * ab_c).real / L2
    np.minimum(np.maximum(s, 0.0, out=s), 1.0, out=s)  # clip to [0, 1], without np.clip's wrapper
    d = ap - s * ab
    return np.sqrt(np.minimum.reduce((d * d.conj()).real, axis=1))


def _unit_or(d: complex, fallback: complex) -> complex:
    n = math.hypot(d.real, d.imag)
    return d / n if n > 1e-12 else fallback


#: 0, 1, ..., Np as floats, per Np (the look-ahead indices)
_INDEX: dict[int, np.ndarray] = {}


#: shortest chord the ends of the polyline are extended along, in units of the preview noise
#: (std per point), behind the tool and ahead of it. Behind, the readings cluster where the tool
#: rested, and the extension only matters until the trail reaches past the roller: a long
#: chord (angle error ~ a few noise stds / 100). Ahead, the extension carries the last
#: look-ahead points' direction to where the roller will touch, across corners too: a shorter
#: one, which spans fewer corners (measured: 0.1 mm noise on the step, 1.37 N rms with 20,
#: 1.95 N with 100)
CHORD_PER_NOISE_BEHIND = 100.0
CHORD_PER_NOISE_AHEAD = 20.0


def _min_chords(noise: float) -> tuple[float, float]:
    """The shortest chords (behind, ahead) the ends are extended along for a preview noise
    ``noise`` (m): :data:`CHORD_PER_NOISE_BEHIND` and ``_AHEAD`` noise stds, at least 1 µm."""
    return max(1e-6, CHORD_PER_NOISE_BEHIND * noise), max(1e-6, CHORD_PER_NOISE_AHEAD * noise)


def _extension(radius: float, Np: int, spacing: float) -> float:
    """How far the ends are extended straight (m): far enough for the roller (``radius``, m) to
    reach from here to the last look-ahead centre, Np ``spacing`` ahead."""
    return 2.0 * radius + Np * spacing


def _reach(radius: float, Np: int, spacing: float) -> float:
    """How far from the roller centre trail points are kept (m): what the roller can reach from
    here to the last look-ahead centre; farther back the edge may turn so far (a small arc under
    a large roller) that the order along the tangent breaks."""
    return 1.5 * radius + Np * spacing


def previewed_force_errors(tcp: np.ndarray, t_hat: np.ndarray, spacing: float, Np: int,
                           edge: np.ndarray, radius: float, Kt: float,
                           noise: float = 0.0, centres: np.ndarray | None = None,
                           native: bool = True) -> np.ndarray:
    """``p(k+1) … p(k+Np)`` in N from measured edge points (see the module docstring).

    Parameters
    ----------
    tcp, t_hat : ndarray (2,)
        Roller centre now (m) and unit tangent (travel direction).
    spacing : float
        Distance the tool travels per sample, m.
    Np : int
        Preview length.
    edge : ndarray (M, 2)
        Measured edge points around and ahead of the tool (m), finite rows only.
    radius : float
        Roller radius, m.
    Kt : float
        Contact stiffness, N/m.
    noise : float
        Standard deviation of the measured points across the edge, m (the preview sensor's
        noise; 0: exact points).
    centres : ndarray (Np + 1, 2), optional
        The roller centres now and at the next Np samples, m (default: along the current
        tangent, ``tcp + i spacing t``; :mod:`cosim.study_lookahead` predicts them instead).
    native : bool
        Use the compiled form (:mod:`bullet_scene._native.preview`, the same numbers bit for
        bit) where it was built (:data:`NATIVE`); False: the numpy form.
    """
    if Np == 0 or len(edge) == 0:
        return np.zeros(Np)
    if native and _ALONG is not None and len(edge) <= _ALONG_MAX_ROWS:
        out = _native_errors(edge, tcp, t_hat, spacing, Np, radius, Kt, noise, centres,
                             sort=True)
        if out is not None:
            return out
    along = (edge - tcp) @ t_hat
    if native and _FUSED is not None:
        out = _native_errors(edge[along.argsort(kind="stable")], tcp, t_hat, spacing, Np,
                             radius, Kt, noise, centres)
        if out is not None:
            return out
    # points as complex numbers x + iy from here on (same arithmetic, fewer numpy calls)
    poly = _as_complex(edge[along.argsort(kind="stable")])
    t_c = complex(float(t_hat[0]), float(t_hat[1]))
    # straight continuations beyond the measured ends, far enough for the roller to reach
    ext = _extension(radius, Np, spacing)
    # each along the chord to the nearest point at least 1 µm away: exact points lie on the
    # edge, so a short chord on one face is exact, while (nearly) coincident points, as the
    # sensor gives at rest, would aim it anywhere, and a long chord could span a corner. Noisy
    # points need longer chords (CHORD_PER_NOISE_*): over a cluster of readings taken at rest,
    # a 1 µm chord between two noisy points can point 0.4 rad off, and the 20 mm extension
    # along it then passes millimetres from the roller
    behind, ahead = _min_chords(noise)
    d0 = _end_direction(poly, behind, t_c)
    d1 = -_end_direction(poly[::-1], ahead, -t_c)
    poly = np.concatenate(((poly[0] - ext * d0,), poly, (poly[-1] + ext * d1,)))
    if centres is None:
        index = _INDEX.get(Np)
        if index is None:
            index = _INDEX.setdefault(Np, np.arange(Np + 1, dtype=float))
        c = complex(float(tcp[0]), float(tcp[1])) + (index * spacing) * t_c
    else:
        c = _as_complex(centres)
    gap = _distance_c(c, poly) - radius
    return Kt * (gap[0] - gap[1:])


def _native_errors(edge: np.ndarray, tcp: np.ndarray, t_hat: np.ndarray, spacing: float,
                   Np: int, radius: float, Kt: float, noise: float,
                   centres: np.ndarray | None, sort: bool = False) -> np.ndarray | None:
    """:func:`previewed_force_errors` in C: from the sorted ``edge``, or None where an end's
    first chord is too short (the numpy path's fallback then runs); with ``sort``, from the
    unsorted ``edge`` (sorted in C as numpy's stable argsort of the keys of form
    :data:`_ALONG` orders it, a short first chord searched as the fallback does), or None
    where that search was undecided (the numpy path then runs)."""
    out = np.empty(Np)
    if centres is not None:
        centres = np.ascontiguousarray(centres, dtype=float)
    args = (np.ascontiguousarray(edge, dtype=float), out, centres,
            float(tcp[0]), float(tcp[1]), float(t_hat[0]), float(t_hat[1]), spacing,
            _extension(radius, Np, spacing), radius, Kt, *_min_chords(noise), math.hypot, _FUSED)
    done = _preview_errors_unsorted(*args, _ALONG) if sort else _preview_errors(*args)
    return out if done else None


def _end_direction(poly: np.ndarray, min_chord: float, default: complex) -> complex:
    """Unit vector (complex) from ``poly[0]`` to the first point at least ``min_chord`` away
    (else ``default``)."""
    if len(poly) > 1:  # the next point, nearly always far enough: no array work
        chord = complex(poly[1] - poly[0])
        if math.hypot(chord.real, chord.imag) >= min_chord:
            return _unit_or(chord, default)
    chord = poly[1:] - poly[0]
    far = np.nonzero(np.abs(chord) >= min_chord)[0]
    return _unit_or(complex(chord[far[0]]), default) if far.size else default


class PreviewEstimator:
    """Previewed force errors with the trail of edge points measured under the tool.

    Parameters
    ----------
    radius : float
        Roller radius, m: trail points farther than ``1.5 radius + Np spacing`` from the roller
        centre are not used.
    Kt : float
        Contact stiffness, N/m.
    max_trail : int
        Most trail points kept (the oldest are dropped first).
    noise : float
        The preview sensor's noise, std per point across the edge, m (0: exact points).
    native : bool
        Use the compiled steps (:mod:`bullet_scene._native.preview`: the trail, the edge
        points, the gaps; the same numbers bit for bit) where they were built (default).
    """

    def __init__(self, radius: float, Kt: float, max_trail: int = 400, noise: float = 0.0,
                 native: bool = True) -> None:
        self.radius = radius
        self.Kt = Kt
        self.noise = float(noise)
        self.max_trail = int(max_trail)
        self.native = bool(native) and NATIVE and _preview_edge is not None
        self._edge = np.empty((0, 2))  # the compiled path's edge points, (max_trail + Np + 1, 2)
        # the trail, oldest first, is _buf[_lo:_hi]; twice the room so that appending is a
        # write and only every max_trail appends the kept points move back to the front
        self._buf = np.empty((2 * self.max_trail, 2))
        self._lo = self._hi = 0
        self._fan_state: tuple | None = None  # update_fan's constants (with _buf and _edge)

    @property
    def fan_ready(self) -> bool:
        """Whether :meth:`update_fan` can run: the compiled steps are in use and the sort's form
        was found (:data:`_ALONG`), on an estimator that is exactly this class."""
        return (self.native and _sense_preview is not None and _ALONG is not None
                and type(self) is PreviewEstimator and "update" not in vars(self))

    def reset(self) -> None:
        """Forget the trail (a new run)."""
        self._lo = self._hi = 0

    def _append(self, point: np.ndarray) -> None:
        if self._hi == len(self._buf):
            n = self._hi - self._lo
            self._buf[:n] = self._buf[self._lo:self._hi]
            self._lo, self._hi = 0, n
        self._buf[self._hi] = point
        self._hi += 1
        if self._hi - self._lo > self.max_trail:
            self._lo += 1

    def update(self, tcp: np.ndarray, t_hat: np.ndarray, spacing: float, hits: np.ndarray,
               fallback_contact: np.ndarray, centres: np.ndarray | None = None) -> np.ndarray:
        """Add this sample's measurement and return ``p(k+1) … p(k+Np)``, N.

        ``hits`` (Np + 1, 2) are the sensor's edge points (NaN rows: no edge seen), row 0 under
        the tool; ``fallback_contact`` stands in for row 0 when that ray saw nothing.
        """
        Np = hits.shape[0] - 1
        if self.native and hits.dtype == float and hits.flags.c_contiguous and hits.ndim == 2:
            return self._update_c(tcp, t_hat, spacing, hits, fallback_contact, centres, Np)
        finite = np.isfinite(hits).all(axis=1)
        under = hits[0] if finite[0] else fallback_contact
        if self._hi == self._lo or math.hypot(*(under - self._buf[self._hi - 1])) > 1e-7:
            self._append(under)
        trail = self._buf[self._lo:self._hi]
        rel = trail - tcp  # only what the roller can reach (_reach)
        keep = np.hypot(rel[:, 0], rel[:, 1]) <= _reach(self.radius, Np, spacing)
        ahead = hits[1:] if finite[1:].all() else hits[1:][finite[1:]]
        edge = np.concatenate((trail[keep] if keep.any() else under[None], ahead))
        return previewed_force_errors(tcp, t_hat, spacing, Np, edge, self.radius, self.Kt,
                                      self.noise, centres)

    def _update_c(self, tcp: np.ndarray, t_hat: np.ndarray, spacing: float, hits: np.ndarray,
                  fallback_contact: np.ndarray, centres: np.ndarray | None, Np: int) -> np.ndarray:
        """:meth:`update` with its trail and edge steps in C (the same points, the same order)."""
        if len(self._edge) < self.max_trail + Np + 1:
            self._edge = np.empty((self.max_trail + Np + 1, 2))
        tx, ty = float(tcp[0]), float(tcp[1])
        self._lo, self._hi, n = _preview_edge(
            self._buf, self._lo, self._hi, self.max_trail, hits, float(fallback_contact[0]),
            float(fallback_contact[1]), tx, ty, _reach(self.radius, Np, spacing), math.hypot,
            self._edge)
        return previewed_force_errors(tcp, t_hat, spacing, Np, self._edge[:n], self.radius,
                                      self.Kt, self.noise, centres)

    def update_fan(self, sensor, tcp_x: float, tcp_y: float, nx: float, ny: float,
                   spacing: float, Np: int, fallback_x: float, fallback_y: float) -> list[float]:
        """:meth:`update` (``centres`` None) on the hits of ``sensor``'s fan, measured in the same
        compiled call: ``sensor.measure((tcp_x, tcp_y), n, t, spacing, Np)`` with the normal
        ``n = (nx, ny)`` and ``t = (-ny, nx)``, then the trail, the edge points and the gaps
        (:mod:`bullet_scene._native.preview` ``sense_preview``: the same pybullet call, the
        same numbers bit for bit, no arrays in between). Only where :attr:`fan_ready`;
        ``sensor`` is a :class:`bullet_scene.sensors.PreviewSensor` (where its ``fan()`` is
        None, its ``measure`` and :meth:`update` run). The fallback contact point is
        ``(fallback_x, fallback_y)``, m. Returns p(k+1) … p(k+Np), N.
        """
        fan = sensor.fan()
        if fan is None:  # the sensor's compiled fan was switched off since: measure, then update
            tcp, t_hat = np.array([tcp_x, tcp_y]), np.array([-ny, nx])
            hits = sensor.measure(tcp, (nx, ny), t_hat, spacing, Np).hits
            return self.update(tcp, t_hat, spacing, hits,
                               np.array([fallback_x, fallback_y])).tolist()
        if (self._fan_state is None or self._fan_state[2] is not self._edge
                or len(self._edge) < self.max_trail + Np + 1):
            if len(self._edge) < self.max_trail + Np + 1:
                self._edge = np.empty((self.max_trail + Np + 1, 2))
            self._fan_state = (self._buf, self.max_trail, self._edge, self.radius, self.Kt,
                               *_min_chords(self.noise), math.hypot, _FUSED, _ALONG,
                               _ALONG_MAX_ROWS)
        self._lo, self._hi, n, foreign, p = _sense_preview(
            fan, self._fan_state, self._lo, self._hi, tcp_x, tcp_y, nx, ny, spacing, Np,
            fallback_x, fallback_y, _reach(self.radius, Np, spacing),
            _extension(self.radius, Np, spacing))
        if foreign:
            sensor.foreign_hits += foreign
        if p is None:  # the compiled gaps declined: the numpy path decides, on the same edge
            p = previewed_force_errors(np.array([tcp_x, tcp_y]), np.array([-ny, nx]), spacing, Np,
                                       self._edge[:n], self.radius, self.Kt, self.noise).tolist()
        return p
