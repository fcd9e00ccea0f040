"""Discrete-time SISO transfer functions for the arm's Cartesian dynamics A(z), and eq. (17).

A small value type shared by the simulated position controller (which imposes A(z)) and the
system identification (which measures it). Conversions and responses are scipy.signal calls.
The plant-file mapping is the one ``cosim design --plant FILE`` reads::

    {"T": 0.028, "zeros": [[re, im], ...], "poles": [[re, im], ...], "gain": k}

with ``A(z) = k * prod(z - zeros) / prod(z - poles)`` (``k`` is the leading numerator
coefficient, not the DC gain), or ``{"T": ..., "num": [...], "den": [...]}`` in descending
powers of z.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import signal

from controllers.errors import CosimError

__all__ = ["EQ17", "EQ17_Z1", "DiscreteTF"]


@dataclass(frozen=True)
class DiscreteTF:
    """``A(z) = num(z) / den(z)``, coefficients in descending powers of z, ``den[0] = 1``.

    Parameters
    ----------
    num, den : tuple of float
        Coefficients; normalised on construction so that ``den[0] == 1``.
    T : float
        Sample period, s.
    """

    num: tuple[float, ...]
    den: tuple[float, ...]
    T: float

    def __post_init__(self) -> None:
        num = np.trim_zeros(np.asarray(self.num, dtype=float), "f")
        den = np.trim_zeros(np.asarray(self.den, dtype=float), "f")
        if den.size == 0 or num.size == 0:
            raise CosimError("A(z) needs a non-zero numerator and denominator")
        if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
            raise CosimError("A(z) coefficients must be finite")
        if num.size > den.size:
            raise CosimError("A(z) must be proper (deg num <= deg den)")
        if not (math.isfinite(self.T) and self.T > 0):
            raise CosimError(f"sample period must be > 0 s, got {self.T}")
        object.__setattr__(self, "num", tuple(float(v) for v in num / den[0]))
        object.__setattr__(self, "den", tuple(float(v) for v in den / den[0]))

    # construction ---------------------------------------------------------------------------
    @classmethod
    def from_zpk(
        cls, zeros: Sequence[complex], poles: Sequence[complex], gain: float, T: float
    ) -> DiscreteTF:
        """From zeros, poles and leading gain ``k`` (complex roots in conjugate pairs)."""
        num, den = signal.zpk2tf(np.asarray(zeros, complex), np.asarray(poles, complex), gain)
        return cls(tuple(np.real(np.atleast_1d(num))), tuple(np.real(den)), float(T))

    @classmethod
    def from_mapping(cls, data: Any) -> DiscreteTF:
        """From a plant-file mapping (see the module docstring)."""
        if not isinstance(data, dict) or "T" not in data:
            raise CosimError("plant mapping needs 'T' and zeros/poles/gain or num/den")
        try:
            if "num" in data and "den" in data:
                return cls(tuple(data["num"]), tuple(data["den"]), float(data["T"]))
            zeros = [complex(re, im) for re, im in data["zeros"]]
            poles = [complex(re, im) for re, im in data["poles"]]
            return cls.from_zpk(zeros, poles, float(data["gain"]), float(data["T"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise CosimError(f"malformed plant mapping: {exc}") from exc

    # properties -----------------------------------------------------------------------------
    @property
    def zeros(self) -> np.ndarray:
        """Zeros (complex array)."""
        return np.roots(self.num) if len(self.num) > 1 else np.zeros(0, complex)

    @property
    def poles(self) -> np.ndarray:
        """Poles (complex array)."""
        return np.roots(self.den)

    @property
    def gain(self) -> float:
        """Leading numerator coefficient ``k`` of the zero-pole-gain form."""
        return self.num[0]

    @property
    def dc_gain(self) -> float:
        """``A(1)``."""
        return float(np.polyval(self.num, 1.0) / np.polyval(self.den, 1.0))

    @property
    def dominant_pole(self) -> complex:
        """The pole of largest magnitude (the slowest mode)."""
        p = self.poles
        return complex(p[int(np.argmax(np.abs(p)))])

    @property
    def relative_degree(self) -> int:
        """``deg den - deg num`` (the input-output delay in samples)."""
        return len(self.den) - len(self.num)

    # responses ------------------------------------------------------------------------------
    def simulate(self, u: Any) -> np.ndarray:
        """Response to the input sequence ``u`` (zero initial state), same length."""
        b = np.concatenate([np.zeros(len(self.den) - len(self.num)), self.num])
        return signal.lfilter(b, self.den, np.asarray(u, dtype=float))

    def step(self, n: int) -> np.ndarray:
        """Unit-step response at samples 0..n-1 (step applied at sample 0)."""
        return self.simulate(np.ones(int(n)))

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, C, D)`` of a state-space realisation (``scipy.signal.tf2ss``)."""
        return signal.tf2ss(self.num, self.den)

    def with_dc_gain(self, dc: float = 1.0) -> DiscreteTF:
        """The same poles and zeros, gain scaled so that ``A(1) = dc``."""
        return DiscreteTF(tuple(np.asarray(self.num) * dc / self.dc_gain), self.den, self.T)

    def to_mapping(self) -> dict:
        """Plant-file mapping ``{"T", "zeros", "poles", "gain"}`` (roots as [re, im])."""
        return {
            "T": self.T,
            "zeros": [[float(z.real), float(z.imag)] for z in self.zeros],
            "poles": [[float(p.real), float(p.imag)] for p in self.poles],
            "gain": self.gain,
        }


#: The upper zero of eq. (17). The paper prints "z - 10.3445 +- j7.0804", but only zeros at
#: -10.3445 +- j7.0804 give A(1) = 1 and reproduce the paper's printed Phi and Gamma.
EQ17_Z1 = complex(-10.3445, 7.0804)

#: A(z) of eq. (17): 0.003343 (z - z1)(z - z1*) / ((z - 0.5890)(z^2 + 0.308 z + 0.14648)),
#: T = 28 ms, as printed (A(1) = 1.00006 from the rounding of the printed numbers).
EQ17: DiscreteTF = DiscreteTF(
    tuple(0.003343 * np.real(np.poly([EQ17_Z1, EQ17_Z1.conjugate()]))),
    tuple(np.polymul([1.0, -0.5890], [1.0, 0.308, 0.14648])),
    0.028,
)
