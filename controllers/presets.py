"""Ready-made design pairs (preview + linear) for the paper's arm or a user's arm."""

from __future__ import annotations

from dataclasses import dataclass

from controllers.design import (
    DEFAULT_FD,
    DEFAULT_KT,
    LinearDesign,
    PreviewDesign,
    make_linear_design,
    make_preview_design,
)
from controllers.kalman import NoiseModel
from controllers.paper import (
    PAPER_ARM,
    PAPER_D,
    PAPER_NOISE,
    PAPER_NP,
    PAPER_RHO,
    paper_state_space,
)
from controllers.plant import ArmModel
from controllers.preview import PreviewGains

__all__ = ["DesignPair", "design_pair", "paper_designs"]


@dataclass(frozen=True)
class DesignPair:
    """The two controllers designed for one arm, and the preview design's Riccati solutions."""

    arm: ArmModel
    preview: PreviewDesign
    linear: LinearDesign
    gains: PreviewGains
    is_paper: bool


def design_pair(
    arm: ArmModel | None = None, *, rho: float | None = None, Np: int | None = None,
    noise: NoiseModel | None = None, f_d: float = DEFAULT_FD, Kt: float = DEFAULT_KT,
    tail: str = "zero",
) -> DesignPair:
    """Design both controllers.

    With ``arm=None`` this is the paper preset: A(z) of eq. (17), the paper's printed Phi and
    Gamma as the design basis (as the paper designed), rho = 17370, Np = 5, the noise model
    that reproduces eq. (19), and D(z) of eq. (21). Any argument given overrides the preset.
    For a user ``arm``, G(z) is built from it and D(z) is designed by
    :func:`controllers.linear.design_lead_lag`.
    """
    is_paper = arm is None
    rho = PAPER_RHO if rho is None else rho
    Np = PAPER_NP if Np is None else Np
    noise = PAPER_NOISE if noise is None else noise
    if is_paper:
        preview, gains = make_preview_design(
            PAPER_ARM, rho, Np, noise, f_d=f_d, Kt=Kt, tail=tail, name="paper",
            ss=paper_state_space(),
        )
        linear = make_linear_design(PAPER_ARM, PAPER_D, f_d=f_d, Kt=Kt, name="paper")
        return DesignPair(PAPER_ARM, preview, linear, gains, True)
    preview, gains = make_preview_design(arm, rho, Np, noise, f_d=f_d, Kt=Kt, tail=tail, name="user")
    linear = make_linear_design(arm, f_d=f_d, Kt=Kt, name="user")
    return DesignPair(arm, preview, linear, gains, False)


def paper_designs() -> DesignPair:
    """The paper preset, unchanged."""
    return design_pair()
