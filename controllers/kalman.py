"""Steady-state Kalman estimator gain L (eqs. 14-16) for a stated noise model.

Estimator form
--------------
Eqs. (14)-(15) are the *current* estimator: the measurement e(k) of sample k corrects the
prediction x̄(k) into x̂(k) before u(k) is computed from x̂(k) (eq. 16), and the prediction
for the next sample propagates x̂(k). Its steady-state gain is ``L = P H' (H P H' + V)^-1``,
with P the a-priori (predicted) error covariance from the filter Riccati equation. We
implement this form because it is the one the paper writes and it uses the newest force
sample (one sample less lag than the predictor form ``x̄(k+1) = Phi x̄ + Gamma u + Phi L (...)``,
whose gain would be ``Phi L``).

Noise model
-----------
Process noise w(k) enters at the plant input, ``x(k+1) = Phi x + Gamma (u + w)``, with
variance ``W = q Gamma Gamma'``; white measurement noise on the force error with variance
``V = r``. Only the ratio q/r (units s^-2, since u is in N/s and e in N) shapes L. The paper's
printed L (eq. 19) is this steady-state gain for q/r = 200 (reproduced to every printed digit),
which is the paper preset's default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import CosimError
from controllers.riccati import solve_dare

__all__ = ["PAPER_NOISE", "NoiseModel", "kalman_gain"]


@dataclass(frozen=True)
class NoiseModel:
    """Noise model of the estimator.

    Parameters
    ----------
    process_var : float
        q, variance of the input-referred process noise, (N/s)^2.
    measurement_var : float
        r, variance of the force-measurement noise, N^2.
    """

    process_var: float = 200.0
    measurement_var: float = 1.0

    def __post_init__(self) -> None:
        for name in ("process_var", "measurement_var"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise CosimError(f"noise model {name} must be finite and > 0, got {v!r}")
        object.__setattr__(self, "process_var", float(self.process_var))
        object.__setattr__(self, "measurement_var", float(self.measurement_var))

    @property
    def ratio(self) -> float:
        """q / r in s^-2."""
        return self.process_var / self.measurement_var


#: the noise model that reproduces the paper's L (eq. 19)
PAPER_NOISE = NoiseModel(process_var=200.0, measurement_var=1.0)


def kalman_gain(
    Phi: np.ndarray, Gamma: np.ndarray, H: np.ndarray, noise: NoiseModel
) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state current-estimator gain L and a-priori covariance P (eqs. 14, 15).

    Solves the filter Riccati equation
    ``P = Phi P Phi' - Phi P H' (H P H' + V)^-1 H P Phi' + W`` with scipy's
    ``solve_discrete_are`` (the dual of the control problem) and returns
    ``L = P H' / (H P H' + V)``.
    """
    n = Phi.shape[0]
    W = noise.process_var * np.outer(Gamma, Gamma)
    V = noise.measurement_var
    P = solve_dare(Phi.T, H.reshape(n, 1), W, np.array([[V]]), "the estimator Riccati equation")
    L = P @ H / (H @ P @ H + V)
    return L, P
