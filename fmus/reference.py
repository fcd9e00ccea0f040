"""Independent pure-Python (numpy) reference of the two controller FMUs, sample by sample.

Written from the equations, not from the C code, so that the FMU can be checked against it (and
so that a benchmark can compare a Python controller with the FMU). One call of ``step`` mirrors
one FMU sample: set the inputs of sample k, read ``v_n`` (direct feedthrough), ``doStep`` (commit).

Preview controller (paper eqs. 13-16, current estimator)::

    e(k)       = f_n(k) - f_d
    x_hat(k)   = x_bar(k) + L (e(k) - H x_bar(k))        (14)
    u(k)       = -K x_hat(k) - Kpr p_bar(k)              (16)
    x_bar(k+1) = Phi x_hat(k) + Gamma u(k)               (15)
    v_n(k)     = u(k) / Kt

Linear controller (eq. 21): ``a_0 u(k) = sum_i b_i eps(k-i) - sum_{i>=1} a_i u(k-i)`` with
``eps = f_d - f_n`` and D(z) = sum b_i z^(N-i) / sum a_i z^(N-i), realised here as a
difference equation over past inputs and outputs (the C code uses transposed direct form II).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.design import LinearDesign, PreviewDesign
from controllers.errors import CosimError

__all__ = ["LinearReference", "PreviewReference", "Sample", "reference_for"]


@dataclass(frozen=True)
class Sample:
    """The outputs of one sample: e (N), u (N/s), v_n (m/s), x_hat (N; preview only)."""

    e: float
    u: float
    v_n: float
    x_hat: np.ndarray | None = None


class PreviewReference:
    """The preview controller with current estimator, eqs. (13)-(16).

    Parameters
    ----------
    design : PreviewDesign
    """

    def __init__(self, design: PreviewDesign) -> None:
        m = design.matrices()
        self.design = design
        self.Phi, self.Gamma, self.H = m["Phi"], m["Gamma"], m["H"]
        self.K, self.Kpr, self.L = m["K"], m["Kpr"], m["L"]
        self.f_d, self.Kt = float(design.f_d), float(design.Kt)
        self.x_bar = np.zeros(design.n)

    def reset(self) -> None:
        """Zero the predicted state x_bar."""
        self.x_bar = np.zeros(self.design.n)

    def outputs(self, f_n: float, preview: Sequence[float] | np.ndarray) -> Sample:
        """Outputs of the current sample for inputs ``f_n`` (N), ``preview`` = p(k+1..k+Np) (N)."""
        p = np.asarray(preview, float)
        if p.shape != (self.design.Np,):
            raise CosimError(f"preview must have Np = {self.design.Np} values, got {p.shape}")
        e = float(f_n) - self.f_d
        x_hat = self.x_bar + self.L * (e - float(self.H @ self.x_bar))      # eq. (14)
        u = -float(self.K @ x_hat) - float(self.Kpr @ p)                     # eq. (16)
        return Sample(e=e, u=u, v_n=u / self.Kt, x_hat=x_hat)

    def step(self, f_n: float, preview: Sequence[float] | np.ndarray) -> float:
        """One sample: compute v_n(k) = u(k)/Kt, then commit x_bar(k+1) (eq. 15). Returns v_n."""
        s = self.outputs(f_n, preview)
        self.x_bar = self.Phi @ s.x_hat + self.Gamma * s.u                   # eq. (15)
        return s.v_n


class LinearReference:
    """The linear controller ``u = D(z)(f_d - f_n)``, ``v_n = u/Kt`` (eq. 21).

    Parameters
    ----------
    design : LinearDesign
    """

    def __init__(self, design: LinearDesign) -> None:
        self.design = design
        den = np.asarray(design.D_den, float)
        num = np.asarray(design.D_num, float)
        self.a = den
        self.b = np.concatenate([np.zeros(len(den) - len(num)), num])
        self.f_d, self.Kt = float(design.f_d), float(design.Kt)
        self.reset()

    def reset(self) -> None:
        """Clear the past inputs and outputs."""
        N = len(self.a) - 1
        self.eps_past: deque[float] = deque([0.0] * N, maxlen=N or None)
        self.u_past: deque[float] = deque([0.0] * N, maxlen=N or None)

    def outputs(self, f_n: float, preview: Sequence[float] | None = None) -> Sample:
        """Outputs of the current sample (``preview`` is ignored)."""
        eps = self.f_d - float(f_n)
        acc = self.b[0] * eps
        for i, (ep, up) in enumerate(zip(self.eps_past, self.u_past, strict=True), start=1):
            acc += self.b[i] * ep - self.a[i] * up
        u = acc / self.a[0]
        return Sample(e=-eps, u=u, v_n=u / self.Kt)

    def step(self, f_n: float, preview: Sequence[float] | None = None) -> float:
        """One sample: v_n(k), then shift the histories. Returns v_n."""
        s = self.outputs(f_n)
        if len(self.a) > 1:
            self.eps_past.appendleft(-s.e)
            self.u_past.appendleft(s.u)
        return s.v_n


def reference_for(design: PreviewDesign | LinearDesign) -> PreviewReference | LinearReference:
    """The reference implementation matching ``design``."""
    if isinstance(design, PreviewDesign):
        return PreviewReference(design)
    if isinstance(design, LinearDesign):
        return LinearReference(design)
    raise CosimError(f"not a controller design: {type(design).__name__}")
