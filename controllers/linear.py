"""The conventional non-preview linear force controller D(z) (eqs. 20-22).

The complete loop is the unity-feedback loop of D(z) and the plant G(z) of eq. (1b):
``u = D(z) (f_d - f_n)``, characteristic polynomial ``den_D den_G + num_D num_G``.
With the paper's D(z) this reproduces the closed-loop poles printed in eq. (22) (plus the
pole at 0.5890 that D's zero cancels). Eq. (20)'s explicit ``z^-1`` is not an extra delay
on top of G(z): with it the loop's poles do not match eq. (22) (see the README).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import CosimError
from controllers.plant import ArmModel, plant_tf

__all__ = ["LeadLag", "closed_loop_poles", "design_lead_lag", "dominant_arm_pole"]


@dataclass(frozen=True)
class LeadLag:
    """D(z) = gain (z - zero) / (z - pole)."""

    gain: float
    zero: float
    pole: float

    @property
    def num(self) -> np.ndarray:
        """Numerator coefficients, descending powers of z."""
        return self.gain * np.array([1.0, -self.zero])

    @property
    def den(self) -> np.ndarray:
        """Denominator coefficients, descending powers of z."""
        return np.array([1.0, -self.pole])


def closed_loop_poles(D_num: np.ndarray, D_den: np.ndarray, arm: ArmModel) -> np.ndarray:
    """Closed-loop poles of the loop D(z) G(z) with unity feedback (eq. 22)."""
    Gn, Gd = plant_tf(arm)
    char = np.polyadd(np.polymul(D_den, Gd), np.polymul(D_num, Gn))
    return np.roots(char)


def dominant_arm_pole(arm: ArmModel) -> float:
    """The slowest real pole of A(z) inside the unit circle (0.5890 for eq. 17)."""
    real = [p.real for p in arm.poles if abs(p.imag) < 1e-9 and abs(p.real) < 1.0]
    if not real:
        raise CosimError("A(z) has no stable real pole for the lead/lag zero to cancel")
    return max(real, key=abs)


def design_lead_lag(arm: ArmModel, zeta: float = 0.707, wn: float | None = None) -> LeadLag:
    """Design D(z) = Kc (z - z0)/(z - zp) by pole placement.

    Rule (the paper's criterion, "the outer force-control loop ... as fast as the inner
    position-control loop"): the zero z0 cancels the dominant real arm pole; Kc and zp place
    a closed-loop pole pair with natural frequency ``wn`` (default: the bandwidth of the
    dominant arm pole, ``-ln(z0)/T``, 18.9 rad/s for eq. 17) and damping ratio ``zeta``
    (default 0.707), i.e. at ``z = exp(T (-zeta wn ± j wn sqrt(1 - zeta^2)))``.

    The condition ``(s - zp) + Kc (s - z0) G(s) = 0`` at the target ``s`` is one complex linear
    equation in the two real unknowns Kc and zp. Where that target would need an unstable
    compensator pole or leave the loop unstable, wn is lowered in steps of 10 % of its
    default (down to a tenth) and the first stable design is returned. For eq. (17) the rule gives
    D(z) = 24.89 (z - 0.5890)/(z + 0.2689); the paper's root-locus design (eq. 21) is
    28.50 (z - 0.5890)/(z + 0.5650), whose dominant pair has zeta = 0.86, wn = 20.2 rad/s.

    Raises
    ------
    CosimError
        If the parameters are out of range, or no stable design is found.
    """
    if not (0.0 < zeta < 1.0):
        raise CosimError(f"damping ratio zeta must be in (0, 1), got {zeta}")
    z0 = dominant_arm_pole(arm)
    T = arm.T
    if wn is None:
        if z0 <= 0.0:
            raise CosimError("the dominant arm pole is not positive real: give wn explicitly")
        wn = -math.log(z0) / T
    if not (math.isfinite(wn) and wn > 0.0):
        raise CosimError(f"natural frequency wn must be finite and > 0 rad/s, got {wn}")
    Gn, Gd = plant_tf(arm)
    # the rule's target may be out of a first-order lead/lag's reach for a fast arm: slow the
    # target down in 10 % steps (to at most a tenth) until D(z) and the loop are stable
    for factor in np.linspace(1.0, 0.1, 10):
        D = _place(Gn, Gd, z0, zeta, wn * factor, T)
        if D is not None and abs(D.pole) < 1.0 and np.max(
            np.abs(closed_loop_poles(D.num, D.den, arm))
        ) < 1.0:
            return D
    raise CosimError(
        f"no first-order lead/lag with zeta = {zeta} and wn <= {wn:.4g} rad/s gives a stable "
        "compensator and loop for this arm; give D(z) explicitly"
    )


def _place(Gn: np.ndarray, Gd: np.ndarray, z0: float, zeta: float, wn: float, T: float) -> LeadLag | None:
    s = cmath.exp(complex(-zeta * wn * T, wn * T * math.sqrt(1.0 - zeta * zeta)))
    w = (s - z0) * np.polyval(Gn, s) / np.polyval(Gd, s)
    if abs(w.imag) < 1e-15:
        return None
    Kc = -s.imag / w.imag
    return LeadLag(gain=float(Kc), zero=float(z0), pole=float(s.real + Kc * w.real))
