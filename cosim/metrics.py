"""Summary metrics of a run, accumulated sample by sample (memory does not grow with duration)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from cosim.config import BAND

__all__ = ["FollowMetrics"]


@dataclass
class FollowMetrics:
    """Force and tracking statistics over the *follow* phase.

    The band test uses the true contact force (what the workpiece feels); the rms of the
    measured force error (what the controller sees, noise included) is kept beside it.
    """

    f_d: float
    T: float
    band: tuple[float, float] = BAND
    n: int = 0
    sum_e: float = 0.0
    sum_e2: float = 0.0
    peak_e: float = 0.0
    sum_meas_e2: float = 0.0
    outside: int = 0
    run_outside: int = 0
    longest_outside: int = 0
    sum_track2: float = 0.0
    peak_track: float = 0.0
    min_force: float = math.inf
    max_force: float = -math.inf
    s_start: float | None = None
    s_end: float | None = None

    def add(self, f_true: float, e_meas: float, tracking: float, s: float) -> None:
        """One follow-phase sample: true force magnitude (N), measured error (N), tracking error (m).

        The peaks and extremes are kept as ``max``/``min`` keep them (a value replaces the
        kept one only when it compares greater/smaller), written as comparisons.
        """
        e = f_true - self.f_d
        self.n += 1
        self.sum_e += e
        self.sum_e2 += e * e
        if abs(e) > self.peak_e:
            self.peak_e = abs(e)
        self.sum_meas_e2 += e_meas * e_meas
        lo, hi = self.band
        if not (lo <= f_true <= hi):
            self.outside += 1
            self.run_outside += 1
            if self.run_outside > self.longest_outside:
                self.longest_outside = self.run_outside
        else:
            self.run_outside = 0
        self.sum_track2 += tracking * tracking
        if abs(tracking) > self.peak_track:
            self.peak_track = abs(tracking)
        if f_true < self.min_force:
            self.min_force = f_true
        if f_true > self.max_force:
            self.max_force = f_true
        if self.s_start is None:
            self.s_start = s
        self.s_end = s

    def summary(self) -> dict[str, float | int | None]:
        """The metrics with units in the key names."""
        n = self.n
        if n == 0:
            return {"follow_samples": 0, "follow_time_s": 0.0}
        return {
            "follow_samples": n,
            "follow_time_s": n * self.T,
            "follow_distance_m": (self.s_end or 0.0) - (self.s_start or 0.0),
            "mean_force_N": self.f_d + self.sum_e / n,
            "mean_force_rel_error": self.sum_e / n / self.f_d,
            "rms_force_error_N": math.sqrt(self.sum_e2 / n),
            "peak_force_error_N": self.peak_e,
            "rms_measured_force_error_N": math.sqrt(self.sum_meas_e2 / n),
            "min_force_N": self.min_force,
            "max_force_N": self.max_force,
            "time_outside_band_s": self.outside * self.T,
            "fraction_outside_band": self.outside / n,
            "longest_outside_band_s": self.longest_outside * self.T,
            "rms_tracking_error_m": math.sqrt(self.sum_track2 / n),
            "peak_tracking_error_m": self.peak_track,
        }
