"""Observers of a run: the ground truth, the summary metrics and the table (libcosim's observers).

The loop steps the robot side and the controller; after each sample it hands the
:class:`~cosim.sample.Sample` to its observers in order. :class:`TruthProbe` comes first: it
reads the world's ground truth (the true force, the workpiece's edge) and fills the sample's
truth fields, which the others then use; the loop itself never reads them. The force-band
judge of a speed sweep (``stop_outside_band``) is a question about the truth too: the phase
machine asks the probe (:meth:`TruthProbe.band_check`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np

from bullet_scene.workpieces import EdgeQuery, Workpiece
from cosim.config import BAND
from cosim.metrics import FollowMetrics
from cosim.phases import COMPLETED, FOLLOW, PhaseMachine
from cosim.sample import Sample, format_row
from cosim.world import GroundTruth

try:  # the normal error in C (optional at build time; the same bits)
    from cosim._native.rows import dot2 as _dot2
    from cosim._native.rows import normal_error as _normal_error
except ImportError:  # pragma: no cover - no C compiler at install time
    _dot2 = _normal_error = None

_F64 = np.dtype(np.float64)


def _dot_mode() -> int | None:
    """The form in which numpy's ``n @ h`` of two float64 2-vectors sums (its BLAS decides: on
    a CPU with FMA, OpenBLAS accumulates by fused multiply-adds): the ``mode`` of
    :func:`cosim._native.rows.dot2` that gives numpy's bits on every probe, or None (the C
    module not built, or no form matches: the numpy form runs). The probes, of a fixed seed,
    are unit and random vectors of many magnitudes, and signed zeros."""
    if _dot2 is None:
        return None
    rng = np.random.default_rng(23)
    pairs = [(rng.normal(size=2) * 10.0 ** rng.integers(-3, 3), rng.normal(size=2))
             for _ in range(64)]
    pairs += [(np.array([-0.0, -0.0]), np.array([1.0, 1.0])), (np.array([-0.0, 0.0]),
              np.array([0.0, -0.0])), (np.array([1e-200, -1e-200]), np.array([-1e-200, 1e-200]))]
    for mode in (0, 1):
        if all(_dot2(*n.tolist(), *h.tolist(), mode).hex() == float(n @ h).hex() for n, h in pairs):
            return mode
    return None


#: the form of numpy's 2-vector dot here (None: the numpy form runs)
_DOT_MODE = _dot_mode()

__all__ = ["EdgeQueries", "MetricsObserver", "Observer", "TableObserver", "TruthProbe"]


class Observer(Protocol):
    """Sees every sample once it is complete (the controller has answered)."""

    def observe(self, sample: Sample, phases: PhaseMachine) -> None:
        """One sample; ``phases`` tells the phase and how (whether) the run ended."""


class EdgeQueries:
    """The closest edge point of a workpiece at the tcp, remembered for the sample.

    The robot's progress along the nominal contour and the truth probe's edge distance are
    the same query when the nominal contour is the workpiece: it runs once per sample.
    """

    __slots__ = ("_q", "_tcp", "workpiece")

    def __init__(self, workpiece: Workpiece) -> None:
        self.workpiece = workpiece
        self._tcp: np.ndarray | None = None
        self._q: EdgeQuery | None = None

    def at(self, tcp: np.ndarray) -> EdgeQuery:
        """The workpiece's one-point query at ``tcp`` (the same array object: the cached answer)."""
        if tcp is not self._tcp:
            self._q = self.workpiece.query(tcp)  # one point: the workpiece's plain-float path
            self._tcp = tcp
        return self._q  # type: ignore[return-value]


class TruthProbe:
    """The ground truth of each sample: true force, true normal, edge distance and tracking error.

    Parameters
    ----------
    truth : GroundTruth
        The world's truth (its true force and its workpiece). Where it offers
        ``true_force_xy()`` (the force as two floats, as :class:`cosim.bullet_world.BulletWorld`
        does), that is read instead of ``true_force()`` (the same numbers, no array).
    edges : EdgeQueries
        Closest-point queries on ``truth.workpiece`` (shared with the robot side's progress
        when the nominal contour is the workpiece).
    track_ref : float
        The ideal distance of the tcp from the edge, r - f_d/Kt, m.
    """

    def __init__(self, truth: GroundTruth, edges: EdgeQueries, track_ref: float) -> None:
        self.truth = truth
        self.edges = edges
        self.track_ref = track_ref
        self._k = -1
        self._f = (0.0, 0.0)
        self._fmag = 0.0
        self._force_xy = getattr(truth, "true_force_xy", None) or self._force_from_array

    def _force_from_array(self) -> tuple[float, float]:
        fx, fy = self.truth.true_force().tolist()
        return fx, fy

    def force(self, k: int) -> tuple[tuple[float, float], float]:
        """The true force (x, y) and its magnitude, N, of sample ``k`` (read once per sample)."""
        if k != self._k:
            f = self._force_xy()
            self._k, self._f, self._fmag = k, f, math.hypot(f[0], f[1])
        return self._f, self._fmag

    def band_check(self, k: int) -> str | None:
        """A ``stop_check`` for the phase machine: why to stop if the true force of sample ``k``
        is outside the band :data:`BAND`, else None."""
        fmag = self.force(k)[1]
        return None if BAND[0] <= fmag <= BAND[1] else f"force left the band ({fmag:.2f} N)"

    def fill(self, sample: Sample, k: int, tcp: np.ndarray, n_hat: np.ndarray) -> None:
        """Write the truth fields of ``sample`` (sample ``k`` at ``tcp``, estimated normal ``n_hat``).

        The normal error is the angle from the true normal n to ``n_hat`` = h,
        atan2(n x h, n . h), rad.
        """
        (sample.force_true_x_N, sample.force_true_y_N), sample.force_true_N = self.force(k)
        q = self.edges.at(tcp)
        dist = float(q.distance)
        n_true = q.normal
        if _DOT_MODE is not None and n_true.dtype is _F64 and n_hat.dtype is _F64:
            nx, ny = n_true.tolist()
            hx, hy = n_hat.tolist()
            sample.normal_error_rad = _normal_error(nx, ny, hx, hy, _DOT_MODE)
        else:  # the numpy form the compiled one reproduces
            nx, ny = n_true[0], n_true[1]
            sample.normal_error_rad = math.atan2(nx * n_hat[1] - ny * n_hat[0],
                                                 float(n_true @ n_hat))
        sample.normal_true_x, sample.normal_true_y = nx, ny
        sample.edge_arc_length_m = float(q.arc_length)
        sample.edge_distance_m = dist
        sample.tracking_error_m = dist - self.track_ref


class MetricsObserver:
    """:class:`~cosim.metrics.FollowMetrics` over the follow phase (true force, measured error).

    The last sample of a run that ended early counts: it is the evidence of why it ended (the
    force beyond the limit, the force outside the band). The last sample of a completed run
    does not: it lies past the end of the follow window. Nor does a sample without controller
    outputs (the FMU failed on it).
    """

    def __init__(self, metrics: FollowMetrics) -> None:
        self.metrics = metrics

    def observe(self, sample: Sample, phases: PhaseMachine) -> None:
        if (phases.phase == FOLLOW and not (phases.end_reason and phases.end_kind == COMPLETED)
                and math.isfinite(sample.force_error_N)):
            self.metrics.add(sample.force_true_N, sample.force_error_N, sample.tracking_error_m,
                             sample.edge_arc_length_m)


class TableObserver:
    """Each sample as one CSV line to ``write`` (see :func:`cosim.sample.format_row`)."""

    def __init__(self, write: Callable[[str], None]) -> None:
        self.write = write
        self.format = format_row

    def observe(self, sample: Sample, phases: PhaseMachine) -> None:
        self.write(self.format(sample))
