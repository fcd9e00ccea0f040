"""Noise models of the wrist force/torque sensor's (x, y) force reading.

Two models, both seeded and stepped once per controller sample:

``white``
    Isotropic Gaussian noise of a given std per axis on each reading, independent from sample
    to sample (the project's original model).

``jr3``
    A strain-gauge 6-axis wrist sensor of the kind used on PUMA 560s around 1990 (JR3), read the
    way its DSP receiver delivers it. What is taken from the source, and what is argued:

    * *Sampling and filtering (source).* The sensor streams its gauges at 8 kHz; the DSP board
      decouples them and passes them through cascaded low-pass filters, each with a quarter of
      the previous cutoff, filter1 at 1/16 of the sample rate: 500, 125, 31.25, 7.813, 1.953,
      0.4883 Hz (JR3 DSP memory map, as transcribed in the Linux comedi driver header
      ``drivers/staging/comedi/drivers/jr3_pci.h``, torvalds/linux). The controller reads the
      selected filter's output once per control sample (here every T = 28 ms, the paper's 35 Hz
      rate): the output is *sampled*, not averaged, so whatever passes the filter aliases.
    * *Resolution (source).* Decoupled and filtered data are scaled so that +/-16384 counts equal
      the full scale in use (same header), so one count is ``full_scale / 16384``; the reading is
      quantised to counts.
    * *Full scale (argument).* The header also says the user sets the full scale, trading dynamic
      range against resolution. The task presses 9.5-13 N and our force limit is 60 N; a full
      scale of 100 N (about twice the limit, the step below the smallest standard JR3 ranges
      of the time) gives a count of 6.1 mN. Mapped.
    * *Gauge noise (argument).* No published noise figure for the sensors of the period was
      found in the sources reachable here. We take 1 count rms per axis on the raw 8 kHz stream
      (a 14-bit data path whose analogue noise reaches its last bit) and map 0.5-16 counts.
    * *Filter stage (argument).* The paper's plant (eqs. 1-2) holds no sensor dynamics, so the
      filter it read must have been fast against T: filter3 (31.25 Hz, time constant 5.1 ms =
      0.18 T) is the slowest stage that qualifies; filter4 (7.8 Hz, 20 ms) would add a lag of
      0.7 T that a designer identifying A(z) from an LVDT (footnote 1) would have had to model.
      Its cutoff is above the 17.9 Hz Nyquist frequency of the 35.7 Hz reading, so what passes
      it aliases into the reading (with the default, nearly white: successive readings
      correlate by exp(-T/5.1 ms) = 0.004).

    Each stage is modelled as a first-order discrete low-pass at the 8 kHz rate with its
    cutoff; within one control sample the true force is held at its end-of-sample value (its
    change within a sample passes the 5 ms filter nearly unchanged). Signal and noise are
    propagated exactly over the 224 internal samples of one T (the gauge noise as a
    Gauss-Markov process: stationary covariance from the discrete Lyapunov equation).

With the defaults the filtered gauge noise is 0.6 mN rms per axis in each reading, below the
6.1 mN count it is rounded to (so a steady force reads as a nearly constant count, within half
a count of the truth): three hundred times below the 0.2 N of the white default. A period
sensor read this way is nearly noise-free against the paper's 3.5 N band.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from controllers.errors import CosimError

try:  # the step in C (optional at build time; bit-identical where numpy's matmul is reproduced)
    from bullet_scene._native.jr3 import jr3_plan as _jr3_plan
    from bullet_scene._native.jr3 import jr3_run as _jr3_run
    from bullet_scene._native.jr3 import small_matmul as _small_matmul
except ImportError:  # pragma: no cover - no C compiler at install time
    _jr3_plan = _jr3_run = _small_matmul = None

__all__ = [
    "FORCE_NOISE_MODELS",
    "JR3_COUNTS",
    "JR3_SAMPLE_RATE",
    "ForceNoise",
    "Jr3Sensor",
    "WhiteNoise",
    "force_noise_factory",
    "jr3_cutoffs",
    "make_force_noise",
    "reading_noise_std",
]

#: the JR3 sensor's gauge sample rate, Hz (jr3_pci.h: "a typical sensor with a sample rate of 8 kHz")
JR3_SAMPLE_RATE = 8000.0
#: counts that equal the full scale in the decoupled and filtered data (jr3_pci.h)
JR3_COUNTS = 16384
#: model names accepted by :func:`make_force_noise`
FORCE_NOISE_MODELS = ("white", "jr3")


def jr3_cutoffs(sample_rate: float = JR3_SAMPLE_RATE, stages: int = 6) -> list[float]:
    """Cutoffs of the JR3 DSP's cascaded low-pass filters 1..``stages``, Hz.

    filter1 at 1/16 of the sample rate, each next one a quarter of the previous (jr3_pci.h).
    """
    return [sample_rate / 16.0 / 4.0 ** j for j in range(stages)]


class ForceNoise:
    """A force-sensor model: ``reset`` at rest, then one ``step`` per control sample."""

    name = "none"

    def reset(self, force: np.ndarray) -> np.ndarray:
        """Start at rest under ``force`` (x, y), N; return the first reading."""
        raise NotImplementedError

    def step(self, force: np.ndarray) -> np.ndarray:
        """Advance one control sample, the true force (x, y) at its end given, N; return the reading."""
        raise NotImplementedError

    def describe(self) -> dict:
        """The model's parameters, for the sidecar."""
        return {"model": self.name}


@dataclass
class WhiteNoise(ForceNoise):
    """Isotropic white Gaussian noise of ``std`` N per axis on each reading."""

    std: float
    rng: np.random.Generator
    name = "white"

    def _read(self, force: np.ndarray) -> np.ndarray:
        f = np.asarray(force, float)[:2]
        return f + self.std * self.rng.standard_normal(2) if self.std > 0 else f.copy()

    def reset(self, force: np.ndarray) -> np.ndarray:
        return self._read(force)

    def step(self, force: np.ndarray) -> np.ndarray:
        return self._read(force)

    def describe(self) -> dict:
        return {"model": self.name, "std_N": self.std}


class Jr3Sensor(ForceNoise):
    """The JR3-style sensor of the module docstring.

    Parameters
    ----------
    T : float
        Control sample period at which the filtered output is read, s.
    rng : numpy.random.Generator
        Noise source (seeded by the caller).
    full_scale : float
        Full scale of the force axes, N (one count = full_scale / 16384).
    noise_counts : float
        Gauge noise, std per axis on the raw 8 kHz stream, counts.
    stage : int
        Filter whose output is read: 0 (unfiltered) .. 6 (0.49 Hz).
    sample_rate : float
        The sensor's gauge sample rate, Hz.
    quantise : bool
        Round the reading to counts.
    """

    name = "jr3"

    def __init__(self, T: float, rng: np.random.Generator, full_scale: float = 100.0,
                 noise_counts: float = 1.0, stage: int = 3, sample_rate: float = JR3_SAMPLE_RATE,
                 quantise: bool = True) -> None:
        if not (isinstance(stage, int) and 0 <= stage <= 6):
            raise CosimError(f"the JR3 filter stage must be an integer 0..6, got {stage!r}")
        for label, v in (("full scale", full_scale), ("sample rate", sample_rate), ("T", T)):
            if not (math.isfinite(v) and v > 0):
                raise CosimError(f"the sensor's {label} must be finite and > 0, got {v!r}")
        if not (math.isfinite(noise_counts) and noise_counts >= 0):
            raise CosimError(f"the sensor's gauge noise must be finite and >= 0 counts, got {noise_counts!r}")
        self.T, self.rng, self.stage = T, rng, stage
        self.full_scale, self.noise_counts, self.sample_rate = full_scale, noise_counts, sample_rate
        self.quantise = quantise
        self.count = full_scale / JR3_COUNTS
        self.n_internal = max(1, round(T * sample_rate))
        sigma = noise_counts * self.count
        self._plan: Any = None  # the compiled step's operands (_make_plan), for _plan_x
        self._plan_x: np.ndarray | None = None
        if stage == 0:  # unfiltered: the last raw sample
            self._Ad = np.zeros((0, 0))
            self._std0 = sigma
            return
        poles = [math.exp(-2.0 * math.pi * fc / sample_rate) for fc in jr3_cutoffs(sample_rate, stage)]
        A, B = _cascade(poles)
        n = self.n_internal
        self._Ad = np.linalg.matrix_power(A, n)
        # unit DC gain per stage: the held input u reaches the state as (I - A^n) x_ss(u)
        self._xss = np.linalg.solve(np.eye(stage) - A, B)  # steady state per unit input
        P = scipy.linalg.solve_discrete_lyapunov(A, sigma ** 2 * np.outer(B, B))
        self._P = P
        Q = P - self._Ad @ P @ self._Ad.T
        self._Lq = _chol_psd(Q)
        self._Lp = _chol_psd(P)
        self._x = np.zeros((2, stage))
        # what step() uses every sample, formed once (the same arrays and views it formed)
        self._AdT, self._LqT = self._Ad.T, self._Lq.T
        self._drive = (self._xss - self._Ad @ self._xss)[None, :]
        # the compiled step's operands, and the form of numpy's matmuls it reproduces (None:
        # the numpy step runs)
        self._Ad_c, self._Lq_c = np.ascontiguousarray(self._Ad), np.ascontiguousarray(self._Lq)
        self._drive_c = np.ascontiguousarray(self._drive[0])
        self._mode = _matmul_mode(self._AdT, self._LqT)
        self._w = np.empty((2, stage))  # the compiled step's noise draw

    @property
    def reading_std(self) -> float:
        """Std per axis of the filtered gauge noise in one reading, before quantisation, N."""
        return self._std0 if self.stage == 0 else math.sqrt(self._P[-1, -1])

    def _out(self) -> np.ndarray:
        y = self._x[:, -1].copy()
        return np.round(y / self.count) * self.count if self.quantise else y

    def reset(self, force: np.ndarray) -> np.ndarray:
        f = np.asarray(force, float)[:2]
        if self.stage == 0:
            return self._raw(f)
        self._x = f[:, None] * self._xss[None, :] + self.rng.standard_normal((2, self.stage)) @ self._Lp.T
        return self._out()

    def step(self, force: Sequence[float]) -> np.ndarray:
        x = self._x
        if self.stage and self._mode is not None and (
                x is self._plan_x or (x.flags.c_contiguous and self._make_plan())):
            # the same step in C, after the same draw from the same Generator (into the
            # plan's buffer: the same numbers as a new array of them)
            self.rng.standard_normal(out=self._w)
            y = np.empty(2)
            _jr3_run(self._plan, float(force[0]), float(force[1]), y)
            return y
        f = np.asarray(force, float)[:2]
        if self.stage == 0:
            return self._raw(f)
        # x <- A^n x + (I - A^n) x_ss u + w over the samples of one T, input held
        self._x = (self._x @ self._AdT + f[:, None] * self._drive
                   + self.rng.standard_normal((2, self.stage)) @ self._LqT)
        return self._out()

    def _make_plan(self) -> bool:
        """The compiled step's plan for the current state array (its operands' buffers held:
        :func:`bullet_scene._native.jr3.jr3_plan`); True. A new state array (``reset``, the
        numpy step) makes a new plan; ``_mode`` set to None asks for the numpy step."""
        self._plan = _jr3_plan(self._x, self._Ad_c, self._drive_c, self._Lq_c, self._w,
                               self.count, self.quantise, self._mode)
        self._plan_x = self._x
        return True

    def _raw(self, f: np.ndarray) -> np.ndarray:
        y = f + self._std0 * self.rng.standard_normal(2)
        return np.round(y / self.count) * self.count if self.quantise else y

    def describe(self) -> dict:
        return {"model": self.name, "full_scale_N": self.full_scale, "count_N": self.count,
                "noise_counts": self.noise_counts, "filter_stage": self.stage,
                "cutoff_Hz": jr3_cutoffs(self.sample_rate, max(self.stage, 1))[-1] if self.stage else None,
                "sample_rate_Hz": self.sample_rate, "reading_noise_std_N": self.reading_std,
                "source": "JR3 DSP memory map, drivers/staging/comedi/drivers/jr3_pci.h (Linux)"}


def _matmul_mode(*matrices: np.ndarray) -> int | None:
    """The form in which numpy's ``x @ M`` (OpenBLAS, fused multiply-adds on a CPU with FMA)
    sums each element for every one of ``matrices`` (the step's (s, s) operands, in their own
    layouts) and an x of 2 rows: the ``mode`` of :func:`bullet_scene._native.jr3.jr3_step` that
    reproduces both bit for bit (the sign of zero included), or None (the C module not built,
    or no form matches: the numpy step runs). A probe of x of a fixed seed (random, zero rows,
    signed zeros), once per sensor."""
    if _small_matmul is None:
        return None
    s = matrices[0].shape[0]
    rng = np.random.default_rng(19)
    xs = [rng.normal(size=(2, s)) * 10.0 ** rng.integers(-4, 3) for _ in range(24)]
    xs += [np.zeros((2, s)), -np.zeros((2, s)), np.where(rng.random((2, s)) < 0.5, -0.0, 1.5)]
    out = np.empty((2, s))
    for mode in (0, 1, 2):
        if all(_small_matmul(x, np.ascontiguousarray(m.T), mode, out) is None
               and out.tobytes() == (x @ m).tobytes() for m in matrices for x in xs):
            return mode
    return None


def _cascade(poles: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """State space of first-order low-passes y_j(i+1) = a_j y_j(i) + (1 - a_j) y_{j-1}(i+1)...

    Implemented as each stage driven by the previous stage's *current* state:
    x_j(i+1) = a_j x_j(i) + (1 - a_j) x_{j-1}(i), x_0 = u, so the cascade is a chain of unit-DC-gain
    lags (one internal sample of transport per stage, 125 µs, negligible against T).
    """
    m = len(poles)
    A = np.zeros((m, m))
    B = np.zeros(m)
    for j, a in enumerate(poles):
        A[j, j] = a
        if j == 0:
            B[0] = 1.0 - a
        else:
            A[j, j - 1] = 1.0 - a
    return A, B


def _chol_psd(M: np.ndarray) -> np.ndarray:
    """A factor L with L L^T = M for a symmetric positive semi-definite M (eigen-decomposition)."""
    w, V = np.linalg.eigh(0.5 * (M + M.T))
    return V * np.sqrt(np.clip(w, 0.0, None))[None, :]


def make_force_noise(model: str, *, T: float, rng: np.random.Generator, std: float = 0.0,
                     full_scale: float = 100.0, noise_counts: float = 1.0,
                     stage: int = 3) -> ForceNoise:
    """The force-noise model called ``model`` (see the module docstring)."""
    if model == "white":
        return WhiteNoise(std, rng)
    if model == "jr3":
        return Jr3Sensor(T, rng, full_scale=full_scale, noise_counts=noise_counts, stage=stage)
    raise CosimError(f"unknown force-noise model {model!r}: use one of {', '.join(FORCE_NOISE_MODELS)}")


def force_noise_factory(model: str, *, T: float, full_scale: float = 100.0,
                        noise_counts: float = 1.0, stage: int = 3):
    """A factory ``rng -> ForceNoise`` for ``model``, or None for ``white`` (the worlds' own
    white-noise path, kept as it was so that its runs stay byte-identical)."""
    if model == "white":
        return None
    make_force_noise(model, T=T, rng=np.random.default_rng(0), full_scale=full_scale,
                     noise_counts=noise_counts, stage=stage)  # validate now, not in a worker

    def factory(rng: np.random.Generator) -> ForceNoise:
        return make_force_noise(model, T=T, rng=rng, full_scale=full_scale,
                                noise_counts=noise_counts, stage=stage)

    return factory


def reading_noise_std(model: str, *, T: float, std: float = 0.0, full_scale: float = 100.0,
                      noise_counts: float = 1.0, stage: int = 3) -> float:
    """The noise std per axis of one reading, N: ``std`` for ``white``; for ``jr3`` the filtered
    gauge noise and the rounding to counts (count / sqrt(12)) together."""
    if model == "white":
        return float(std)
    s = Jr3Sensor(T, np.random.default_rng(0), full_scale=full_scale, noise_counts=noise_counts,
                  stage=stage)
    return math.hypot(s.reading_std, s.count / math.sqrt(12.0))
