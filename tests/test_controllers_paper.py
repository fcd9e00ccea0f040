"""The paper's design numbers (eqs. 17-22) reproduced by controllers/."""

import numpy as np
import scipy.linalg
from numpy.testing import assert_allclose

from controllers.design import make_preview_design
from controllers.kalman import PAPER_NOISE, NoiseModel, kalman_gain
from controllers.linear import closed_loop_poles, design_lead_lag
from controllers.paper import PAPER_ARM, PAPER_D, PAPER_RHO, PRINTED, paper_state_space
from controllers.plant import arm_from_zpk, plant_state_space
from controllers.presets import paper_designs
from controllers.preview import design_preview_gains, finite_horizon_gains


def test_zero_sign_of_eq17_decided_by_dc_gain_and_gamma():
    literal = arm_from_zpk([10.3445 + 7.0804j, 10.3445 - 7.0804j],
                           [0.589, -0.154 + 0.3504j, -0.154 - 0.3504j], 0.003343, 0.028)
    assert abs(literal.dc_gain - 0.7687) < 1e-3  # the zeros as printed: not an arm that settles
    assert abs(PAPER_ARM.dc_gain - 1.0) < 1e-4
    g_literal = plant_state_space(literal).Gamma
    assert not np.allclose(g_literal, PRINTED["Gamma"], rtol=1e-3)


def test_phi_gamma_eq17_to_the_digits_eq17_carries():
    ss = plant_state_space(PAPER_ARM)
    assert_allclose(ss.Phi[:, 0], PRINTED["Phi_col0"], atol=0.5e-4)
    assert_allclose(ss.Phi[:-1, 1:], np.eye(3))
    assert_allclose(ss.H, [1, 0, 0, 0])
    # eq. (17) carries 4-5 significant digits (gain 0.003343): Gamma to 1e-4 relative
    assert_allclose(ss.Gamma, PRINTED["Gamma"], rtol=1e-4)


def test_feedback_gain_eq18_to_the_printed_digits():
    gains = design_preview_gains(*_paper_ss(), PAPER_RHO, 5)
    # printed to 5 decimals; the paper's unrounded Phi differs in the 5th digit: 2 units
    assert_allclose(gains.K, PRINTED["K"], atol=2e-5)
    # pinned value from the A(z)-derived Phi, Gamma
    ss = plant_state_space(PAPER_ARM)
    k_arm = design_preview_gains(ss.Phi, ss.Gamma, ss.H, PAPER_RHO, 5).K
    assert_allclose(k_arm, [92.656915, 86.526868, 78.307576, 63.034497], rtol=1e-7)


def test_preview_gains_eq18_first_three_with_paper_sign_convention():
    gains = design_preview_gains(*_paper_ss(), PAPER_RHO, 5)
    # our p is the force error the edge causes; the paper's eq. 12 sign gives -Kpr
    assert_allclose(-gains.Kpr[:3], PRINTED["Kpr"][:3], rtol=1e-4)
    # entries 4, 5 differ from the print: pin ours (see README)
    assert_allclose(gains.Kpr[3:], [28.520233, -0.6436618], rtol=1e-6)
    assert gains.existence_condition_holds


def test_printed_kpr4_cannot_come_from_any_tail_model():
    # Kpr[4] is independent of what Phi~ assumes beyond the horizon; Kpr[5] is not.
    for tail in ("zero", "hold"):
        g = design_preview_gains(*_paper_ss(), PAPER_RHO, 5, tail=tail)
        assert abs(-g.Kpr[3] - PRINTED["Kpr"][3]) > 2.0


def test_kalman_gain_eq19_from_input_noise_ratio_200():
    L, P = kalman_gain(*_paper_ss(), PAPER_NOISE)
    assert_allclose(L, PRINTED["L"], atol=0.6e-5)
    assert np.all(np.linalg.eigvalsh(P) > -1e-12)
    # only the ratio q/r matters
    L2, _ = kalman_gain(*_paper_ss(), NoiseModel(2.0, 0.01))
    assert_allclose(L2, L, rtol=1e-9)


def test_predictor_form_does_not_give_eq19():
    """The printed L is the current-estimator gain; the predictor gain Phi L differs."""
    Phi = _paper_ss()[0]
    L, _ = kalman_gain(*_paper_ss(), PAPER_NOISE)
    assert not np.allclose(Phi @ L, PRINTED["L"], atol=1e-3)


def test_linear_closed_loop_poles_eq22():
    poles = closed_loop_poles(PAPER_D.num, PAPER_D.den, PAPER_ARM)
    assert np.min(np.abs(poles - 0.589)) < 1e-6  # cancelled by D's zero
    rest = sorted([p for p in poles if abs(p - 0.589) > 1e-6], key=lambda z: (-z.real, -z.imag))
    assert_allclose(rest, PRINTED["linear_closed_loop_poles"], atol=0.6e-4)


def test_eq20_with_an_extra_delay_does_not_give_eq22():
    from controllers.plant import plant_tf

    Gn, Gd = plant_tf(PAPER_ARM)
    char = np.polyadd(np.polymul(np.polymul(PAPER_D.den, Gd), [1, 0]), np.polymul(PAPER_D.num, Gn))
    poles = np.roots(char)
    assert min(abs(poles - (0.5884 + 0.1742j))) > 0.05


def test_lead_lag_rule_places_the_pair():
    D = design_lead_lag(PAPER_ARM)
    assert_allclose([D.gain, D.zero, D.pole], [24.894541, 0.589, -0.268945], rtol=1e-5)
    poles = closed_loop_poles(D.num, D.den, PAPER_ARM)
    s = np.log(poles[np.argmax(np.abs(poles))]) / PAPER_ARM.T
    assert abs(-s.real / abs(s) - 0.707) < 1e-6


def test_finite_horizon_recursion_eq7_converges_to_steady_state_gains():
    Phi, G, H = _paper_ss()
    for Np in (0, 1, 5, 20):
        for tail in ("zero", "hold"):
            steady = design_preview_gains(Phi, G, H, PAPER_RHO, Np, tail=tail)
            K, Kpr, it = finite_horizon_gains(Phi, G, H, PAPER_RHO, Np, tail=tail)
            assert it > 2
            assert_allclose(K, steady.K, rtol=1e-9)
            assert_allclose(Kpr, steady.Kpr, rtol=1e-8, atol=1e-9 * np.max(np.abs(steady.K)))


def test_np_zero_is_the_conventional_optimal_controller():
    Phi, G, H = _paper_ss()
    g = design_preview_gains(Phi, G, H, PAPER_RHO, 0)
    assert g.Kpr.size == 0
    # the conventional LQ output regulator, solved independently of the preview code
    S = scipy.linalg.solve_discrete_are(Phi, G[:, None], PAPER_RHO * np.outer(H, H), [[1.0]])
    assert_allclose(g.K, (G @ S @ Phi) / (G @ S @ G + 1.0), rtol=1e-12)


def test_paper_preset_design_objects_roundtrip():
    pair = paper_designs()
    assert pair.preview.Np == 5 and pair.preview.rho == PAPER_RHO
    assert_allclose(pair.linear.D_num, [28.5, -28.5 * 0.589])
    assert_allclose(pair.linear.D_den, [1.0, 0.565])
    d, _ = make_preview_design(PAPER_ARM, PAPER_RHO, 5, PAPER_NOISE, ss=paper_state_space())
    assert d.K == pair.preview.K


def _paper_ss():
    ss = paper_state_space()
    return ss.Phi, ss.Gamma, ss.H

