"""The contact normal estimated on line from what the robot measures (Fig. 2: n and t = n rotated by +90°).

The paper derives the normal "from force measurements" and updates the rotation "using on-line
force measurements" (section 2); it does not say how the force is filtered. Three estimators:

``per-sample`` — n = f/|f| of each sample, the paper's formula taken literally (the default).
    No lag at all: at a corner the normal turns as soon as the force does. Its error is the
    sensor noise across the force: about sigma/|f| rad per sample (0.2 N / 11.25 N = 18 mrad
    with our default noise), fed straight into the tangential motion and the preview rays.

``low-pass`` — n = g/|g| with g the force vector low-passed to first order with time constant
    tau (backward Euler, g(k) = g(k-1) + T/(tau+T) (f(k) - g(k-1)), started at the first
    contact reading). Averaging the vector, not the angle, keeps it well-defined through any
    turn. The noise std falls by about sqrt(T/(2 tau)); the price is a lag: on a contour of
    curvature kappa followed at speed v the normal turns at kappa v rad/s and the estimate
    trails it by about tau kappa v rad. A tau well below 1/(kappa v) of the sharpest curve that
    matters keeps the lag small (the 50 mm arc at 20 mm/s: 1/(kappa v) = 2.5 s).

``balanced`` — ``low-pass`` with the tau that minimises the mean-square normal error, lag
    against noise, for the run at hand: the lag on the sharpest curve of the follow window,
    (tau omega)^2 with omega = kappa v (exact for this filter on a steadily turning normal),
    plus the filtered noise, (sigma/f_d)^2 T/(2 tau + T) (sigma the force noise std per axis,
    so sigma/f_d the per-sample angle noise). kappa is the largest curvature of the nominal
    contour over the follow window, bounded by 1/r: round a corner the roller's contact normal
    turns with the roller centre, at v/r. The optimum solves omega^2 tau (2 tau + T)^2 =
    (sigma/f_d)^2 T; it is capped at a third of the settle time (the filter must forget the
    approach's expected normal within the settle phase), which is what a straight edge
    (kappa = 0) gets. With our defaults at 20 mm/s: 1/3 s on ``straight``, 12.6 ms on
    ``curved``, 2.1 ms (per-sample in effect) on ``step``, whose corner bounds kappa by 1/r. The tau chosen is
    recorded in the run's summary (``normal_tau_s``).

Tried and rejected: the normal of a least-squares line through the recent tcp positions
(immune to friction, which the paper names as the bias of any force-based normal, "since
friction is present between the tool and the workpiece, the computed normal and tangential
directions differ from the actual directions (Yong, 1993)", section 2). The tcp's path is not
a measurement of the edge: it is the loop's own output, the tool moving where the estimated
tangent told it, so the estimate follows itself; in the design-model world on the straight
edge it wandered by ±0.5 rad and gave 5.8 N rms force error (per-sample: 0.32 N).

:func:`make_normal_estimator` builds one by name; the run's choice is
:attr:`cosim.config.RunConfig.normal_estimator` (``--normal-estimator``) with tau =
``normal_filter`` (``--normal-filter S`` alone selects ``low-pass``, as it always has);
:func:`normal_estimator_for` builds the run's estimator.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from bullet_scene.force_noise import reading_noise_std
from bullet_scene.workpieces import Workpiece
from controllers.errors import CosimError
from cosim.config import RunConfig

__all__ = ["CURVATURE_STEP", "KINDS", "LowPassNormal", "NormalEstimator", "PerSampleNormal",
           "balanced_tau", "make_normal_estimator", "max_curvature", "normal_estimator_for"]

#: the estimator names :func:`make_normal_estimator` knows
KINDS = ("per-sample", "low-pass", "balanced")
#: grid on which the nominal contour's curvature is taken, m
CURVATURE_STEP = 5e-4


class NormalEstimator(Protocol):
    """Fed only with readings in contact; returns the new unit normal, or None to keep the last."""

    def update(self, f: np.ndarray, tcp: np.ndarray) -> np.ndarray | None:
        """One contact sample: measured force ``f`` (x, y) in N, the tcp (x, y) in m."""


def _unit(v: np.ndarray) -> np.ndarray | None:
    mag = math.hypot(v[0], v[1])
    return v / mag if mag > 0.0 else None


class PerSampleNormal:
    """n = f/|f| of each sample (the paper's formula)."""

    def update(self, f: np.ndarray, tcp: np.ndarray) -> np.ndarray | None:
        return _unit(f)


class LowPassNormal:
    """n = g/|g|, g the force low-passed with time constant ``tau`` s at sample period ``T`` s."""

    def __init__(self, tau: float, T: float) -> None:
        self.alpha = T / (tau + T)
        self._g: np.ndarray | None = None

    def update(self, f: np.ndarray, tcp: np.ndarray) -> np.ndarray | None:
        g = self._g
        self._g = g = f.copy() if g is None else g + self.alpha * (f - g)
        return _unit(g)


def balanced_tau(noise: float, f_d: float, T: float, kappa: float, speed: float,
                 tau_max: float) -> float:
    """The low-pass time constant (s) minimising lag² + noise variance of the normal angle.

    Solves omega^2 tau (2 tau + T)^2 = (noise/f_d)^2 T, omega = kappa speed (see the module
    docstring), capped at ``tau_max``; ``noise`` in N (std per axis), ``f_d`` in N, ``T`` in s,
    ``kappa`` in 1/m, ``speed`` in m/s.
    """
    omega = kappa * speed
    var = (noise / f_d) ** 2
    if var == 0.0:
        return 0.0
    if omega == 0.0:
        return tau_max
    roots = np.roots([4.0 * omega**2, 4.0 * omega**2 * T, omega**2 * T**2, -var * T])
    tau = max(float(r.real) for r in roots if abs(r.imag) < 1e-12 * max(1.0, abs(r.real)))
    return min(tau, tau_max)


def max_curvature(contour: Workpiece, s0: float, s1: float, radius: float) -> float:
    """Largest curvature (1/m) of the nominal contour between arc lengths ``s0`` and ``s1`` (m),
    from its normal's turning on a :data:`CURVATURE_STEP` grid, bounded by 1/``radius``."""
    s = np.linspace(s0, s1, max(2, math.ceil((s1 - s0) / CURVATURE_STEP) + 1))
    n = contour.normal_at(s)
    theta = np.unwrap(np.arctan2(n[:, 1], n[:, 0]))
    kappa = float(np.max(np.abs(np.diff(theta)) / np.diff(s)))
    return min(kappa, 1.0 / radius)


def make_normal_estimator(kind: str, tau: float, T: float) -> NormalEstimator:
    """The estimator ``kind`` (one of :data:`KINDS`) with time constant ``tau`` s (for
    ``balanced``: the one :func:`balanced_tau` chose)."""
    if kind == "per-sample":
        return PerSampleNormal()
    if kind == "low-pass":
        return LowPassNormal(tau, T)
    if kind == "balanced":
        return LowPassNormal(tau, T)
    raise CosimError(f"unknown normal estimator {kind!r}: use one of {', '.join(KINDS)}")


def normal_estimator_for(config: RunConfig, contour: Workpiece, s_stop: float,
                         radius: float) -> tuple[NormalEstimator, float]:
    """The run's normal estimator and its time constant (s; 0 for per-sample)."""
    kind = config.normal_estimator_kind
    tau = config.normal_filter
    if kind == "balanced":
        kappa = max_curvature(contour, config.start_s, s_stop, radius)
        tau = balanced_tau(reading_noise_std(config.noise_model, T=config.T, std=config.white_noise,
                                             full_scale=config.sensor_full_scale,
                                             noise_counts=config.sensor_noise_counts,
                                             stage=config.sensor_filter),
                           config.f_d, config.T, kappa, config.speed,
                           config.settle_time / 3.0)
    return make_normal_estimator(kind, tau, config.T), tau
