"""Previewed force errors (eq. 3) from the preview sensor's edge points, for a roller tool.

The preview sensor measures the edge at ``Np`` points ahead along the current tangent. A
roller of radius r does not touch the edge below its centre: it touches the closest edge
point, which near a convex corner stays at the corner while the centre swings round it. The
force error that the edge ahead *would cause* at sample k+i is therefore computed from the
roller's envelope: the future centre ``c_i = tcp + i·spacing·t`` (the tool continuing along the
current tangent), its gap ``g_i`` to the measured edge (a polyline through the current contact
line and the measured edge points), and ``p(k+i) = Kt (g_0 - g_i)`` — zero on an aligned
straight edge, positive where the edge ahead comes towards the tool (eq. 3 with our sign
convention, see controllers.preview).
"""

from __future__ import annotations

import numpy as np

__all__ = ["distance_to_polyline", "previewed_force_errors"]


def distance_to_polyline(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of each of ``points`` (N, 2) to the polyline through ``poly`` (M, 2), m."""
    a, b = poly[:-1], poly[1:]
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    L2 = np.where(L2 > 0, L2, 1.0)
    ap = points[:, None, :] - a[None, :, :]
    s = np.clip(np.einsum("nmj,mj->nm", ap, ab) / L2, 0.0, 1.0)
    d = ap - s[..., None] * ab[None]
    return np.sqrt(np.einsum("nmj,nmj->nm", d, d)).min(axis=1)


def previewed_force_errors(tcp: np.ndarray, t_hat: np.ndarray, n_hat: np.ndarray, spacing: float,
                           edge_points: np.ndarray, contact_point: np.ndarray, radius: float,
                           Kt: float) -> np.ndarray:
    """``p(k+1) … p(k+Np)`` in N from the measured edge (see the module docstring).

    Parameters
    ----------
    tcp, t_hat, n_hat : ndarray (2,)
        Roller centre now (m), unit tangent (travel direction) and unit normal (towards the tool).
    spacing : float
        Distance the tool travels per sample, m.
    edge_points : ndarray (Np, 2)
        Measured edge points ahead (m); rows of NaN where a ray missed (they are skipped).
    contact_point : ndarray (2,)
        The current contact point on the edge (m); the edge there is taken along ``t_hat``.
    radius : float
        Roller radius, m.
    Kt : float
        Contact stiffness, N/m.
    """
    Np = edge_points.shape[0]
    if Np == 0:
        return np.zeros(0)
    good = edge_points[np.all(np.isfinite(edge_points), axis=1)]
    back = contact_point - 2.0 * radius * t_hat
    pts = [back[None], contact_point[None], good]
    last, prev = (good[-1], good[-2]) if len(good) >= 2 else (contact_point + t_hat, contact_point)
    seg = last - prev
    nrm = np.linalg.norm(seg)
    direction = seg / nrm if nrm > 0 else t_hat
    pts.append((last + 2.0 * radius * direction)[None])
    poly = np.concatenate(pts)
    # keep the polyline ordered along the tangent (rays ahead of the contact point only)
    along = (poly - contact_point) @ t_hat
    poly = poly[np.argsort(along, kind="stable")]
    i = np.arange(Np + 1)[:, None]
    centres = tcp[None, :] + i * spacing * t_hat[None, :]
    gap = distance_to_polyline(centres, poly) - radius
    return Kt * (gap[0] - gap[1:])
