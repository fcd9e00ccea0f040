"""One checked call of scipy's discrete algebraic Riccati solver, for control and filtering."""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

from controllers.errors import CosimError

__all__ = ["solve_dare"]


def solve_dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, what: str) -> np.ndarray:
    """Stabilising solution X of ``X = A'XA - A'XB (B'XB + R)^-1 B'XA + Q`` (scipy).

    scipy balances the symplectic pencil first; on a few ill-conditioned pencils (plants with
    a pole at z = 0, say) the balanced reordering fails where the unbalanced one does not, so
    the unbalanced solve is the fallback. The result is accepted only if it satisfies the
    equation to 1e-9 relative.

    Raises
    ------
    CosimError
        Naming ``what`` (e.g. "the control Riccati equation (8)") when no solution is found.
    """
    last: Exception | None = None
    for balanced in (True, False):
        try:
            # the balancing of a degenerate pencil may warn on the way to a failure that the
            # residual check below (or the unbalanced retry) handles
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                X = scipy.linalg.solve_discrete_are(A, B, Q, R, balanced=balanced)
        except (np.linalg.LinAlgError, ValueError) as exc:
            last = exc
            continue
        if np.all(np.isfinite(X)) and _residual(A, B, Q, R, X) < 1e-9:
            return X
    reason = f": {last}" if last else " (the solution found does not satisfy the equation)"
    raise CosimError(f"{what} has no stabilising solution{reason}")


def _residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, X: np.ndarray) -> float:
    XB = X @ B
    rhs = A.T @ X @ A - A.T @ XB @ np.linalg.solve(B.T @ XB + R, XB.T @ A) + Q
    return float(np.linalg.norm(X - rhs) / max(np.linalg.norm(X), np.linalg.norm(Q), 1e-300))
