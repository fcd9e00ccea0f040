"""The design report of ``cosim design``: computed numbers beside the paper's printed ones."""

from __future__ import annotations

import cmath
import math
from typing import Any

import numpy as np

from controllers.linear import design_lead_lag
from controllers.paper import PRINTED
from controllers.plant import plant_state_space
from controllers.presets import DesignPair

__all__ = ["design_summary", "format_report"]


def _poles(z: np.ndarray) -> list[list[float]]:
    z = sorted(np.asarray(z, complex), key=lambda c: (-abs(c), -c.imag))
    return [[float(c.real), float(c.imag)] for c in z]


def _damping(z: complex, T: float) -> tuple[float, float]:
    """Damping ratio and natural frequency (rad/s) of a discrete pole."""
    s = cmath.log(z) / T
    wn = abs(s)
    return (-s.real / wn if wn else 1.0), wn


def design_summary(pair: DesignPair) -> dict[str, Any]:
    """Everything ``cosim design --json`` prints (lists of numbers, rows for matrices)."""
    p, lin, arm = pair.preview, pair.linear, pair.arm
    Phic = np.asarray(p.Phi) - np.outer(p.Gamma, p.K)
    fb_poles = np.linalg.eigvals(Phic)
    dom = max(fb_poles, key=abs)
    zeta, wn = _damping(complex(dom), p.T)
    ss_arm = plant_state_space(arm)
    out: dict[str, Any] = {
        "plant": "paper" if pair.is_paper else "user",
        "T": p.T,
        "Phi": [list(r) for r in p.Phi],
        "Gamma": list(p.Gamma),
        "H": list(p.H),
        "rho": p.rho,
        "Np": p.Np,
        "tail": p.tail,
        "K": list(p.K),
        "Kpr": list(p.Kpr),
        "L": list(p.L),
        "noise_process_var": p.process_var,
        "noise_measurement_var": p.measurement_var,
        "preview_closed_loop_poles": _poles(p.closed_loop_poles()),
        "feedback_poles": _poles(fb_poles),
        "feedback_dominant_damping": zeta,
        "feedback_dominant_wn_rad_s": wn,
        "feedback_damping": [_damping(complex(z), p.T)[0] for z in fb_poles],
        "existence_max_product": pair.gains.existence_max_product,
        "existence_condition_holds": pair.gains.existence_condition_holds,
        "linear_D_num": list(lin.D_num),
        "linear_D_den": list(lin.D_den),
        "linear_closed_loop_poles": _poles(lin.closed_loop_poles()),
        "arm_num": list(arm.num),
        "arm_den": list(arm.den),
        "arm_zeros": _poles(arm.zeros),
        "arm_poles": _poles(arm.poles),
        "arm_dc_gain": arm.dc_gain,
        "Phi_from_arm": [list(r) for r in ss_arm.Phi],
        "Gamma_from_arm": list(ss_arm.Gamma),
        "f_d": p.f_d,
        "Kt": p.Kt,
        "preview_design_digest": p.digest,
        "linear_design_digest": lin.digest,
    }
    if pair.is_paper:
        rule = design_lead_lag(arm)
        out["linear_D_by_rule"] = {"gain": rule.gain, "zero": rule.zero, "pole": rule.pole}
    return out


def _rel(a: float, b: float) -> str:
    if b == 0:
        return "—" if a == 0 else f"abs {a:+.2e}"
    return f"{(a - b) / abs(b):+.1e}"


def _rows(name: str, computed: Any, printed: Any, fmt: str = "{:.8g}") -> list[str]:
    c = np.atleast_1d(np.asarray(computed))
    pr = np.atleast_1d(np.asarray(printed)) if printed is not None else None
    rows = []
    for i, v in enumerate(c):
        label = f"{name}[{i + 1}]" if c.size > 1 else name
        if np.iscomplexobj(c) or (pr is not None and np.iscomplexobj(pr)):
            vs = f"{v.real:.5f}{v.imag:+.5f}j"
            if pr is not None and i < pr.size:
                ps = f"{pr[i].real:.4f}{pr[i].imag:+.4f}j"
                rel = abs(v - pr[i]) / (abs(pr[i]) or 1.0)
                rows.append(f"  {label:<14} {vs:>22} {ps:>22} {rel:>10.1e}")
            else:
                rows.append(f"  {label:<14} {vs:>22}")
            continue
        vs = fmt.format(float(v))
        if pr is not None and i < pr.size:
            rows.append(f"  {label:<14} {vs:>22} {fmt.format(float(pr[i])):>22} "
                        f"{_rel(float(v), float(pr[i])):>10}")
        else:
            rows.append(f"  {label:<14} {vs:>22}")
    return rows


def format_report(pair: DesignPair) -> str:
    """Readable report; for the paper preset each number stands beside the printed one."""
    s = design_summary(pair)
    paper = pair.is_paper
    P = PRINTED if paper else {}
    lines = [
        f"Design report ({'paper preset, eqs. 17-22' if paper else 'user plant'}): "
        f"T = {s['T'] * 1e3:g} ms, rho = Q/R = {s['rho']:g}, Np = {s['Np']}, "
        f"f_d = {s['f_d']:g} N, Kt = {s['Kt'] / 1e3:g} N/mm",
        "",
        f"  {'quantity':<14} {'computed':>22} {'paper (printed)':>22} {'rel. diff':>10}",
    ]
    lines.append(f"  A(z) DC gain   {s['arm_dc_gain']:>22.6f}   (1 for an arm reaching its set-point)")
    lines += _rows("Phi[:,1] (A)", np.asarray(s["Phi_from_arm"])[:, 0], P.get("Phi_col0"), "{:.6g}")
    lines += _rows("Gamma (A)", s["Gamma_from_arm"], P.get("Gamma"), "{:.6g}")
    lines += _rows("K", s["K"], P.get("K"), "{:.7g}")
    kpr_p = -P["Kpr"] if paper else None
    lines += _rows("Kpr", s["Kpr"], kpr_p if paper and s["Np"] == 5 else None, "{:.7g}")
    lines += _rows("L", s["L"], P.get("L"), "{:.5g}")
    lin = [complex(*z) for z in s["linear_closed_loop_poles"]]
    if paper:
        lin = [z for z in lin if abs(z - 0.589) > 1e-6]
        lin = sorted(lin, key=lambda z: (-z.real, -z.imag))
    lines += _rows("lin. CL pole", np.array(lin), P.get("linear_closed_loop_poles"))
    lines.append("")
    if paper:
        lines.append("  Kpr is compared with the paper's values with their sign flipped: eq. (12) is printed")
        lines.append("  with -H'QH~, which belongs to a preview signal of the opposite sign; see README.")
        lines.append("  Kpr[4], Kpr[5] as printed do not follow from eqs. (4)-(12) (see README).")
        lines.append("  The linear loop also keeps the pole z = 0.5890 that D(z)'s zero cancels.")
        r = s["linear_D_by_rule"]
        lines.append(f"  D(z) by the pole-placement rule for this arm: {r['gain']:.4g} (z - {r['zero']:.4f})"
                     f"/(z {-r['pole']:+.4f}); the preset keeps eq. (21).")
    for z in s["feedback_poles"]:
        if z[1] < 0:
            continue
        zeta, wn = _damping(complex(*z), s["T"])
        lines.append(f"  feedback pole {z[0]:+.4f}{z[1]:+.4f}j (and conjugate): |z| = {math.hypot(*z):.4f}, "
                     f"zeta = {zeta:.3f}, wn = {wn:.1f} rad/s")
    lines.append(
        f"  existence theorem: max |lambda mu| = {s['existence_max_product']:.3g} -> "
        f"{'holds' if s['existence_condition_holds'] else 'FAILS'}"
    )
    return "\n".join(lines)
