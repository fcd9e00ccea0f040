"""The paper's preset: its arm model (eq. 17), printed matrices and gains (eqs. 17-22).

Eq. (17) prints the zeros of A(z) as "z - 10.3445 ± j7.0804". Taken literally (zeros at
+10.3445 ± j7.0804) the DC gain A(1) is 0.769 and G(z) does not give the printed Gamma;
with zeros at -10.3445 ± j7.0804 A(1) = 1.00005 (an arm that reaches its set-point) and
G(z) gives the printed Phi and Gamma to the four digits eq. (17) carries. We use the latter.
"""

from __future__ import annotations

import numpy as np

from controllers.kalman import PAPER_NOISE
from controllers.linear import LeadLag
from controllers.plant import ArmModel, StateSpace, arm_from_zpk

__all__ = [
    "PAPER_ARM",
    "PAPER_D",
    "PAPER_KT",
    "PAPER_NOISE",
    "PAPER_NP",
    "PAPER_RHO",
    "PAPER_T",
    "PRINTED",
    "paper_state_space",
]

#: sampling period, s (section 3.1)
PAPER_T = 0.028
#: penalty ratio rho_c = Q/R (section 4)
PAPER_RHO = 17370.0
#: preview length (section 4)
PAPER_NP = 5
#: total contact stiffness, N/m (13.85 N/mm, section 4)
PAPER_KT = 13850.0

_ZERO = complex(-10.3445, 7.0804)
_POLE = complex(-0.1540, 0.3504)

#: A(z) of eq. (17), zeros at -10.3445 ± j7.0804 (see the module docstring)
PAPER_ARM: ArmModel = arm_from_zpk(
    [_ZERO, _ZERO.conjugate()], [0.5890, _POLE, _POLE.conjugate()], 0.003343, PAPER_T
)

#: D(z) = 28.50 (z - 0.5890)/(z + 0.5650), eq. (21)
PAPER_D = LeadLag(gain=28.50, zero=0.5890, pole=-0.5650)

#: every number the paper prints for the design, as printed
PRINTED: dict[str, np.ndarray] = {
    "Phi_col0": np.array([1.2810, -0.2461, 0.0514, -0.0863]),
    "Gamma": np.array([0.00004680, 0.00101501, 0.00832209, 0.00735388]),
    "H": np.array([1.0, 0.0, 0.0, 0.0]),
    "K": np.array([92.66023, 86.52987, 78.31066, 63.03770]),
    "Kpr": np.array([-0.16944, -3.68749, -30.38701, -30.91311, 4.98491]),
    "L": np.array([0.26747, -0.04424, -0.00182, -0.01881]),
    "linear_closed_loop_poles": np.array(
        [0.5884 + 0.1742j, 0.5884 - 0.1742j, -0.5256 + 0.2462j, -0.5256 - 0.2462j]
    ),
}


def paper_state_space() -> StateSpace:
    """The paper's printed (rounded) Phi, Gamma, H of eq. (17): the basis of its design."""
    n = 4
    Phi = np.zeros((n, n))
    Phi[:, 0] = PRINTED["Phi_col0"]
    Phi[:-1, 1:] = np.eye(n - 1)
    return StateSpace(Phi, PRINTED["Gamma"].copy(), PRINTED["H"].copy(), 0.0, PAPER_T)

