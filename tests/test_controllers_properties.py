"""Property tests of the design library on random stabilisable plants (hypothesis)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from controllers.kalman import NoiseModel, kalman_gain
from controllers.plant import arm_from_zpk, plant_state_space
from controllers.preview import design_preview_gains


@st.composite
def arms(draw):
    """A random stable arm A(z) of order 1-4 with unit DC gain and a causal, strictly proper G."""
    order = draw(st.integers(1, 4))
    poles: list[complex] = []
    while len(poles) < order:
        r = draw(st.floats(0.0, 0.95).filter(lambda v: v == 0.0 or v > 1e-6))
        if order - len(poles) >= 2 and draw(st.booleans()):
            th = draw(st.floats(0.1, 3.0))
            poles += [r * np.exp(1j * th), r * np.exp(-1j * th)]
        else:
            poles.append(draw(st.sampled_from([1, -1])) * r)
    nz = draw(st.integers(0, order - 1))
    zeros = [draw(st.floats(-3.0, 0.9)) for _ in range(nz)]
    T = draw(st.floats(0.001, 0.1))
    num = np.real(np.poly(zeros)) if zeros else np.ones(1)
    den = np.real(np.poly(poles))
    gain = np.polyval(den, 1.0) / np.polyval(num, 1.0)
    return arm_from_zpk(zeros, poles, gain, T)


def _dare_residual(Phi, G, H, rho, S):
    R = 1.0
    rhs = Phi.T @ S @ Phi - np.outer(Phi.T @ S @ G, G @ S @ Phi) / (G @ S @ G + R) + rho * np.outer(H, H)
    return np.linalg.norm(S - rhs) / max(np.linalg.norm(S), 1.0)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(arm=arms(), log_rho=st.floats(-1.0, 7.0), Np=st.integers(0, 30))
def test_closed_loop_stable_and_riccati_residual_small(arm, log_rho, Np):
    ss = plant_state_space(arm)
    rho = 10.0**log_rho
    g = design_preview_gains(ss.Phi, ss.Gamma, ss.H, rho, Np)
    assert np.max(np.abs(np.linalg.eigvals(ss.Phi - np.outer(ss.Gamma, g.K)))) < 1.0
    assert _dare_residual(ss.Phi, ss.Gamma, ss.H, rho, g.S11) < 1e-9
    assert g.existence_condition_holds
    # the S12 equation (12) is satisfied
    Phic = ss.Phi - np.outer(ss.Gamma, g.K)
    Phit = np.eye(Np + 1, k=1)
    Ht = np.eye(1, Np + 1).ravel()
    res = g.S12 - (Phic.T @ g.S12 @ Phit + rho * np.outer(ss.H, Ht))
    assert np.linalg.norm(res) <= 1e-9 * max(np.linalg.norm(g.S12), 1.0)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(arm=arms(), log_rho=st.floats(0.0, 6.0), N=st.integers(0, 15), extra=st.integers(1, 15))
def test_preview_gains_prefix_consistent(arm, log_rho, N, extra):
    """With the shift model Kpr_j = (G'S G + R)^-1 G' (Phi_c')^(j-1) H' Q depends on j only,
    so the gains for Np = N are the first N gains for any longer preview."""
    ss = plant_state_space(arm)
    rho = 10.0**log_rho
    short = design_preview_gains(ss.Phi, ss.Gamma, ss.H, rho, N).Kpr
    long = design_preview_gains(ss.Phi, ss.Gamma, ss.H, rho, N + extra).Kpr
    scale = max(np.max(np.abs(long)), 1e-300)
    assert_allclose(long[:N], short, rtol=1e-10, atol=1e-12 * scale)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(arm=arms(), log_ratio=st.floats(-3.0, 5.0))
def test_kalman_estimator_stable(arm, log_ratio):
    ss = plant_state_space(arm)
    L, _ = kalman_gain(ss.Phi, ss.Gamma, ss.H, NoiseModel(10.0**log_ratio, 1.0))
    # current-estimator error dynamics Phi (I - L H)
    err = ss.Phi @ (np.eye(ss.n) - np.outer(L, ss.H))
    assert np.max(np.abs(np.linalg.eigvals(err))) < 1.0
