"""Workpieces with an exact edge in the horizontal plane, and their pybullet bodies.

Conventions
-----------
An edge is a chain of *pieces* — straight segments and circular arcs — traversed in the
direction the tool travels. The material lies on the **left** of the travel direction and the
free side (where the roller is) on the **right**, so that the paper's tangent
``t = [-f_y, f_x] / |f|`` (Fig. 2), built from the contact force ``f`` that points from the edge to
the tool, is the travel direction. With this convention a *left* turn of the edge is a
**convex** corner (the material's corner points at the tool) and a *right* turn is **concave**.

Every piece is joined to the next one at a common end point (a *junction*). For geometric
queries the first and the last piece (always straight) are extended to infinity, so that the
signed distance, normal and arc length are defined everywhere; the pybullet body extends them by
:attr:`Workpiece.extension` only.

Exact queries (all vectorised over points, SI units, metres):

- :meth:`Workpiece.query` — signed distance (positive on the free side), closest edge point,
  outward normal (unit, pointing from the edge into the free side), tangent (unit, travel
  direction, ``t = rot90(n)``) and arc length ``s`` of the closest point (``s = 0`` at the
  edge's first point, negative on the lead-in extension).
- :meth:`Workpiece.point_at`, :meth:`Workpiece.normal_at` — the edge as a function of ``s``.
- :meth:`Workpiece.ray_intersect` — exact first crossing of rays with the (finitely extended)
  edge, the ground truth of the preview sensor's ray cast.

Workpieces of the paper (its Fig. 5; the figure's dimensions are not given, these are ours),
built in a local frame (edge starting at the origin heading along ``+x``, material at ``+y``):

- :func:`straight_edge` — one straight segment, 0.30 m.
- :func:`step_edge` — 0.15 m lead-in, a 30° change of contour angle at ``s = 0.15``, 0.15 m
  lead-out; convex (left turn) by default, concave (right turn) as a variant.
- :func:`curved_edge` — 0.12 m straight lead-in, an arc of 40 mm radius (radius of the edge
  itself, not of the roller-centre path) turning 90°, 0.10 m straight lead-out; convex by default
  (material inside the circle, the roller centre then moves on a circle of 40 mm + roller radius),
  concave as a variant.
- :func:`contour_from_csv` — a user polyline of ``(x, y)`` points in mm (see its docstring for the
  file format); optionally smoothed by a smoothing spline.

:meth:`Workpiece.transformed` places a workpiece in the world (rotation about z, then
translation); the scene uses the placed copy, so all queries are then in world coordinates.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from controllers.errors import CosimError

__all__ = [
    "BUILTIN_CONTOURS",
    "EdgeQuery",
    "Workpiece",
    "contour_from_csv",
    "curved_edge",
    "make_workpiece",
    "step_edge",
    "straight_edge",
]

_TWO_PI = 2.0 * math.pi
#: turns sharper than this (rad) make the signed distance ambiguous and are refused
MAX_TURN = math.radians(170.0)


def _rot90(v: np.ndarray) -> np.ndarray:
    """Rotate 2-vectors (last axis) by +90°: ``(x, y) -> (-y, x)``."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _wrap_2pi(a: np.ndarray) -> np.ndarray:
    """Wrap angles to ``[0, 2π)``."""
    return np.mod(a, _TWO_PI)


@dataclass(frozen=True)
class EdgeQuery:
    """Result of :meth:`Workpiece.query` for ``N`` points (arrays with leading axis ``N``).

    Attributes
    ----------
    distance : numpy.ndarray
        Signed distance to the edge, m; positive on the free side (where the tool is).
    closest : numpy.ndarray
        Closest edge point, shape ``(N, 2)``, m.
    normal : numpy.ndarray
        Outward unit normal at the closest point (edge → free side), shape ``(N, 2)``.
        For a point whose closest edge point is a corner, it is the direction from the corner to
        the point (the normal of the rounded edge a roller centre sees).
    tangent : numpy.ndarray
        Unit tangent in the travel direction, ``rot90(normal)``, shape ``(N, 2)``.
    arc_length : numpy.ndarray
        Arc length ``s`` of the closest point along the edge, m.
    """

    distance: np.ndarray
    closest: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    arc_length: np.ndarray


@dataclass(frozen=True)
class _Segment:
    a: np.ndarray  # start point (2,)
    b: np.ndarray  # end point (2,)

    @property
    def length(self) -> float:
        return float(np.hypot(*(self.b - self.a)))

    @property
    def direction(self) -> np.ndarray:
        return (self.b - self.a) / self.length

    def start_tangent(self) -> np.ndarray:
        return self.direction

    def end_tangent(self) -> np.ndarray:
        return self.direction


@dataclass(frozen=True)
class _Arc:
    center: np.ndarray  # (2,)
    radius: float
    phi0: float  # polar angle of the start point about the centre
    dphi: float  # signed swept angle: > 0 counter-clockwise (left turn, convex)

    @property
    def sigma(self) -> float:
        """+1 for a convex (left-turning) arc, -1 for a concave one."""
        return 1.0 if self.dphi > 0 else -1.0

    @property
    def length(self) -> float:
        return self.radius * abs(self.dphi)

    def point(self, phi: float) -> np.ndarray:
        return self.center + self.radius * np.array([math.cos(phi), math.sin(phi)])

    @property
    def a(self) -> np.ndarray:
        return self.point(self.phi0)

    @property
    def b(self) -> np.ndarray:
        return self.point(self.phi0 + self.dphi)

    def tangent(self, phi: float) -> np.ndarray:
        return self.sigma * np.array([-math.sin(phi), math.cos(phi)])

    def start_tangent(self) -> np.ndarray:
        return self.tangent(self.phi0)

    def end_tangent(self) -> np.ndarray:
        return self.tangent(self.phi0 + self.dphi)


_Piece = _Segment | _Arc


def _signed_angle(u: np.ndarray, v: np.ndarray) -> float:
    """Signed angle from unit vector ``u`` to ``v`` (counter-clockwise positive), rad."""
    return math.atan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1])


@dataclass
class Workpiece:
    """A workpiece: an exact edge made of segments and arcs, and its pybullet body.

    Parameters
    ----------
    name : str
        Short name (``straight``, ``step``, ``step-concave``, ``curved``, or the file stem).
    pieces : sequence
        The edge's pieces in travel order; first and last must be straight segments; consecutive
        pieces share an end point. Built by the factory functions of this module.
    extension : float
        How far the pybullet body (and :meth:`ray_intersect`) extends the first and last segment
        beyond the edge's ends, m.
    landmarks : dict
        Named arc lengths along the edge (e.g. ``"step"``, ``"arc_start"``), m.
    source : str
        Where the edge came from (for error messages and run metadata).
    """

    name: str
    pieces: Sequence[_Piece]
    extension: float = 0.20
    landmarks: dict[str, float] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        self.pieces = tuple(self.pieces)
        if not self.pieces:
            raise CosimError(f"workpiece {self.name}: the edge has no pieces")
        if not (isinstance(self.pieces[0], _Segment) and isinstance(self.pieces[-1], _Segment)):
            raise CosimError(f"workpiece {self.name}: the edge must start and end straight")
        for i, (p, q) in enumerate(zip(self.pieces[:-1], self.pieces[1:], strict=True)):
            if np.hypot(*(p.b - q.a)) > 1e-9:
                raise CosimError(f"workpiece {self.name}: pieces {i} and {i + 1} do not join")
        self._build_tables()

    # ------------------------------------------------------------------ tables
    def _build_tables(self) -> None:
        pieces = self.pieces
        n = len(pieces)
        lengths = np.array([p.length for p in pieces])
        if np.any(lengths <= 0):
            raise CosimError(f"workpiece {self.name}: zero-length piece in the edge")
        self._s0 = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
        self.length = float(lengths.sum())
        # junctions: vertex, turn angle, normals of the piece before/after, pseudo-normal
        turns = np.zeros(max(n - 1, 0))
        n_before = np.zeros((max(n - 1, 0), 2))
        n_after = np.zeros((max(n - 1, 0), 2))
        for j in range(n - 1):
            ta, tb = pieces[j].end_tangent(), pieces[j + 1].start_tangent()
            turns[j] = _signed_angle(ta, tb)
            if abs(turns[j]) > MAX_TURN:
                raise CosimError(
                    f"workpiece {self.name}: turn of {math.degrees(turns[j]):.1f}° at junction "
                    f"{j} is sharper than {math.degrees(MAX_TURN):.0f}°"
                )
            n_before[j] = -_rot90(ta)
            n_after[j] = -_rot90(tb)
        pseudo = n_before + n_after
        if len(pseudo):
            pseudo /= np.linalg.norm(pseudo, axis=1, keepdims=True)
        self._turns = turns
        self._vertex_n_before = n_before
        self._vertex_n_after = n_after
        self._vertex_pseudo = pseudo
        self._vertices = np.array([p.b for p in pieces[:-1]]).reshape(-1, 2)

        seg_idx = [i for i, p in enumerate(pieces) if isinstance(p, _Segment)]
        arc_idx = [i for i, p in enumerate(pieces) if isinstance(p, _Arc)]
        self._seg_idx = np.array(seg_idx, dtype=int)
        self._arc_idx = np.array(arc_idx, dtype=int)
        segs = [pieces[i] for i in seg_idx]
        self._seg_a = np.array([s.a for s in segs]).reshape(-1, 2)
        self._seg_u = np.array([s.direction for s in segs]).reshape(-1, 2)
        self._seg_len = np.array([s.length for s in segs])
        self._seg_n = -_rot90(self._seg_u)
        lo = np.zeros(len(segs))
        hi = self._seg_len.copy()
        lo[0] = -np.inf if seg_idx[0] == 0 else 0.0
        if seg_idx[-1] == n - 1:
            hi[-1] = np.inf
        self._seg_lo, self._seg_hi = lo, hi
        arcs = [pieces[i] for i in arc_idx]
        self._arc_c = np.array([a.center for a in arcs]).reshape(-1, 2)
        self._arc_r = np.array([a.radius for a in arcs])
        self._arc_phi0 = np.array([a.phi0 for a in arcs])
        self._arc_dphi = np.array([a.dphi for a in arcs])
        self._arc_sigma = np.sign(self._arc_dphi)
        # pseudo-normal used when the closest point is a piece's start / end (a junction)
        start_n = np.zeros((n, 2))
        end_n = np.zeros((n, 2))
        for i, p in enumerate(pieces):
            start_n[i] = self._vertex_pseudo[i - 1] if i > 0 else -_rot90(p.start_tangent())
            end_n[i] = self._vertex_pseudo[i] if i < n - 1 else -_rot90(p.end_tangent())
        self._start_n, self._end_n = start_n, end_n
        # plain-float tables for the one-point fast path of query()
        rows: list[tuple] = []
        for i, p in enumerate(pieces):
            sn, en = tuple(map(float, start_n[i])), tuple(map(float, end_n[i]))
            if isinstance(p, _Segment):
                u = p.direction
                lo = -math.inf if i == 0 else 0.0
                hi = math.inf if i == n - 1 else p.length
                rows.append(
                    (
                        0,
                        float(p.a[0]),
                        float(p.a[1]),
                        float(u[0]),
                        float(u[1]),
                        lo,
                        hi,
                        float(self._s0[i]),
                        sn,
                        en,
                    )
                )
            else:
                pa, pb = p.a, p.b
                rows.append(
                    (
                        1,
                        float(p.center[0]),
                        float(p.center[1]),
                        p.radius,
                        p.phi0,
                        p.sigma,
                        abs(p.dphi),
                        float(self._s0[i]),
                        sn,
                        en,
                        (float(pa[0]), float(pa[1])),
                        (float(pb[0]), float(pb[1])),
                    )
                )
        self._rows = rows

    # ------------------------------------------------------------------ queries
    @property
    def start(self) -> np.ndarray:
        """First point of the edge (``s = 0``), m."""
        return np.array(self.pieces[0].a, dtype=float)

    @property
    def end(self) -> np.ndarray:
        """Last point of the edge (``s = length``), m."""
        return np.array(self.pieces[-1].b, dtype=float)

    @property
    def junctions(self) -> np.ndarray:
        """Junction points between consecutive pieces, shape ``(n_pieces - 1, 2)``, m."""
        return self._vertices.copy()

    @property
    def turn_angles(self) -> np.ndarray:
        """Signed turn at each junction, rad (> 0 convex / left, < 0 concave / right)."""
        return self._turns.copy()

    def _pieces_closest(self, p: np.ndarray):
        """Closest point on every piece for every point.

        Returns arrays of shape ``(N, n_pieces)`` (distance, s) and ``(N, n_pieces, 2)``
        (closest point, normal used for the sign).
        """
        n_pts = p.shape[0]
        n = len(self.pieces)
        dist = np.empty((n_pts, n))
        s = np.empty((n_pts, n))
        c = np.empty((n_pts, n, 2))
        nrm = np.empty((n_pts, n, 2))
        if len(self._seg_idx):
            w = p[:, None, :] - self._seg_a[None]
            t = np.einsum("nkj,kj->nk", w, self._seg_u)
            tc = np.clip(t, self._seg_lo, self._seg_hi)
            cc = self._seg_a[None] + tc[..., None] * self._seg_u[None]
            k = self._seg_idx
            c[:, k] = cc
            dist[:, k] = np.linalg.norm(p[:, None, :] - cc, axis=-1)
            s[:, k] = self._s0[k][None] + tc
            nn = np.broadcast_to(self._seg_n[None], cc.shape).copy()
            at_start = t < self._seg_lo
            at_end = t > self._seg_hi
            nn[at_start] = np.broadcast_to(self._start_n[k][None], cc.shape)[at_start]
            nn[at_end] = np.broadcast_to(self._end_n[k][None], cc.shape)[at_end]
            nrm[:, k] = nn
        if len(self._arc_idx):
            k = self._arc_idx
            w = p[:, None, :] - self._arc_c[None]
            phi = np.arctan2(w[..., 1], w[..., 0])
            delta = _wrap_2pi(self._arc_sigma * (phi - self._arc_phi0))
            sweep = np.abs(self._arc_dphi)
            inside = delta <= sweep
            # outside the swept range: nearer end point
            phi_a = self._arc_phi0
            phi_b = self._arc_phi0 + self._arc_dphi
            pa = self._arc_c + self._arc_r[:, None] * np.stack([np.cos(phi_a), np.sin(phi_a)], -1)
            pb = self._arc_c + self._arc_r[:, None] * np.stack([np.cos(phi_b), np.sin(phi_b)], -1)
            da = np.linalg.norm(p[:, None, :] - pa[None], axis=-1)
            db = np.linalg.norm(p[:, None, :] - pb[None], axis=-1)
            use_b = da > db
            phi_c = np.where(inside, phi, np.where(use_b, phi_b, phi_a))
            cc = self._arc_c[None] + self._arc_r[None, :, None] * np.stack([np.cos(phi_c), np.sin(phi_c)], -1)
            c[:, k] = cc
            dist[:, k] = np.linalg.norm(p[:, None, :] - cc, axis=-1)
            d_c = np.where(inside, delta, np.where(use_b, sweep, 0.0))
            s[:, k] = self._s0[k][None] + self._arc_r[None] * d_c
            radial = (cc - self._arc_c[None]) / self._arc_r[None, :, None]
            nn = self._arc_sigma[None, :, None] * radial
            end_n = np.where(use_b[..., None], self._end_n[k][None], self._start_n[k][None])
            nrm[:, k] = np.where(inside[..., None], nn, end_n)
        return dist, s, c, nrm

    def query(self, points: np.ndarray) -> EdgeQuery:
        """Exact signed distance, closest point, normal, tangent and arc length.

        Parameters
        ----------
        points : array_like
            Points in the plane, shape ``(N, 2)`` or ``(2,)``, m.

        Returns
        -------
        EdgeQuery
            Arrays with leading axis ``N`` (or scalars / 2-vectors for a single point).
        """
        p = np.asarray(points, dtype=float)
        single = p.ndim == 1
        if single and len(self._rows) <= 32:
            return self._query_one(float(p[0]), float(p[1]))
        p = np.atleast_2d(p)
        dist, s, c, nrm = self._pieces_closest(p)
        best = np.argmin(dist, axis=1)
        rows = np.arange(p.shape[0])
        cb = c[rows, best]
        nb = nrm[rows, best]
        d = dist[rows, best]
        sign = np.where(np.einsum("nj,nj->n", p - cb, nb) >= 0.0, 1.0, -1.0)
        sd = sign * d
        with np.errstate(invalid="ignore", divide="ignore"):
            geo_n = (p - cb) / sd[:, None]
        normal = np.where((np.abs(sd) > 1e-12)[:, None], geo_n, nb)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        out = EdgeQuery(sd, cb, normal, _rot90(normal), s[rows, best])
        if single:
            return EdgeQuery(*(float(v[0]) if v.ndim == 1 else v[0] for v in vars(out).values()))
        return out

    def _query_one(self, x: float, y: float) -> EdgeQuery:
        """:meth:`query` for one point in plain floats (same rules as the vectorised path)."""
        best = None
        for row in self._rows:
            if row[0] == 0:
                _, ax, ay, ux, uy, lo, hi, s0, sn, en = row
                t = (x - ax) * ux + (y - ay) * uy
                tc = min(max(t, lo), hi)
                cx, cy = ax + tc * ux, ay + tc * uy
                nn = sn if t < lo else en if t > hi else (uy, -ux)
                sc = s0 + tc
            else:
                _, ox, oy, rad, phi0, sigma, sweep, s0, sn, en, pa, pb = row
                phi = math.atan2(y - oy, x - ox)
                delta = (sigma * (phi - phi0)) % _TWO_PI
                if delta <= sweep:
                    cx, cy = ox + rad * math.cos(phi), oy + rad * math.sin(phi)
                    nn = (sigma * (cx - ox) / rad, sigma * (cy - oy) / rad)
                    sc = s0 + rad * delta
                elif math.hypot(x - pa[0], y - pa[1]) > math.hypot(x - pb[0], y - pb[1]):
                    cx, cy, nn, sc = pb[0], pb[1], en, s0 + rad * sweep
                else:
                    cx, cy, nn, sc = pa[0], pa[1], sn, s0
            d = math.hypot(x - cx, y - cy)
            if best is None or d < best[0]:
                best = (d, cx, cy, nn, sc)
        d, cx, cy, nn, sc = best
        sd = d if (x - cx) * nn[0] + (y - cy) * nn[1] >= 0.0 else -d
        if abs(sd) > 1e-12:
            nx, ny = (x - cx) / sd, (y - cy) / sd
        else:
            nx, ny = nn
        norm = math.hypot(nx, ny)
        nx, ny = nx / norm, ny / norm
        return EdgeQuery(sd, np.array([cx, cy]), np.array([nx, ny]), np.array([-ny, nx]), sc)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance to the edge (positive on the free side), m. See :meth:`query`."""
        return self.query(points).distance

    def closest_point(self, points: np.ndarray) -> np.ndarray:
        """Closest edge point, m. See :meth:`query`."""
        return self.query(points).closest

    def normal(self, points: np.ndarray) -> np.ndarray:
        """Outward unit normal at the closest edge point. See :meth:`query`."""
        return self.query(points).normal

    def tangent(self, points: np.ndarray) -> np.ndarray:
        """Unit tangent (travel direction) at the closest edge point. See :meth:`query`."""
        return self.query(points).tangent

    def arc_length(self, points: np.ndarray) -> np.ndarray:
        """Arc length of the closest edge point, m. See :meth:`query`."""
        return self.query(points).arc_length

    def _locate(self, s: np.ndarray) -> np.ndarray:
        """Index of the piece holding arc length ``s`` (ends extended)."""
        k = np.searchsorted(self._s0, s, side="right") - 1
        return np.clip(k, 0, len(self.pieces) - 1)

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        """Edge point at arc length ``s`` (first/last segment extended beyond the ends), m."""
        return self._at(s)[0]

    def normal_at(self, s: np.ndarray | float) -> np.ndarray:
        """Outward unit normal at arc length ``s``.

        At a junction (``s`` exactly at a corner) it is the normal of the following piece.
        """
        return self._at(s)[1]

    def tangent_at(self, s: np.ndarray | float) -> np.ndarray:
        """Unit tangent (travel direction) at arc length ``s``."""
        return _rot90(self._at(s)[1])

    def _at(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        sa = np.asarray(s, dtype=float)
        flat = np.atleast_1d(sa)
        k = self._locate(flat)
        pts = np.empty((flat.size, 2))
        nrm = np.empty((flat.size, 2))
        for i in np.unique(k):
            m = k == i
            piece = self.pieces[i]
            ds = flat[m] - self._s0[i]
            if isinstance(piece, _Segment):
                u = piece.direction
                pts[m] = piece.a + ds[:, None] * u
                nrm[m] = -_rot90(u)
            else:
                phi = piece.phi0 + piece.sigma * ds / piece.radius
                radial = np.stack([np.cos(phi), np.sin(phi)], -1)
                pts[m] = piece.center + piece.radius * radial
                nrm[m] = piece.sigma * radial
        if sa.ndim == 0:
            return pts[0], nrm[0]
        return pts.reshape(*sa.shape, 2), nrm.reshape(*sa.shape, 2)

    def offset_path(
        self, offset: float, spacing: float = 1e-4, s_range=None, trim_concave: bool = True
    ) -> np.ndarray:
        """Points of the exact parallel curve at ``offset`` on the free side, m.

        Along segments and arcs it is ``point_at(s) + offset * normal_at(s)``; at a convex
        corner the curve follows the circle of radius ``offset`` about the corner. At a concave
        corner between two straight segments the two faces' parallels cross; with
        ``trim_concave`` (default) each is cut at their intersection (the point where a roller
        centre is ``offset`` from both faces), otherwise both are returned whole (the path then
        jumps back at the corner). Concave corners next to an arc are never trimmed.

        Parameters
        ----------
        offset : float
            Distance from the edge, m (for a roller: radius minus penetration).
        spacing : float
            Approximate spacing of the points, m.
        s_range : tuple of float, optional
            Arc-length range ``(s_start, s_end)``; default the whole edge.

        Returns
        -------
        numpy.ndarray
            Points, shape ``(M, 2)``, in travel order, no two consecutive ones equal.
        """
        s_lo, s_hi = (0.0, self.length) if s_range is None else s_range
        out: list[np.ndarray] = []
        bounds = np.concatenate([self._s0, [self.length]])
        n = len(self.pieces)
        trim = np.zeros(max(n - 1, 0))  # parallel length cut on each side of a junction
        if trim_concave:
            for j in range(n - 1):
                both = isinstance(self.pieces[j], _Segment) and isinstance(self.pieces[j + 1], _Segment)
                if both and self._turns[j] < -1e-12:
                    trim[j] = offset * math.tan(-self._turns[j] / 2.0)
        for i in range(n):
            a = max(s_lo, bounds[i] + trim[i - 1] if i > 0 else -np.inf)
            b = min(s_hi, bounds[i + 1] - trim[i] if i < n - 1 else np.inf)
            if b <= a:
                continue
            m = max(2, math.ceil((b - a) / spacing) + 1)
            s = np.linspace(a, b, m)
            # evaluate on this piece (a point exactly at its end belongs to it, not the next)
            piece = self.pieces[i]
            if isinstance(piece, _Segment):
                u = piece.direction
                p = piece.a + (s - self._s0[i])[:, None] * u
                nrm = np.broadcast_to(-_rot90(u), p.shape)
            else:
                phi = piece.phi0 + piece.sigma * (s - self._s0[i]) / piece.radius
                radial = np.stack([np.cos(phi), np.sin(phi)], -1)
                p = piece.center + piece.radius * radial
                nrm = piece.sigma * radial
            pts = p + offset * nrm
            last = next((o[-1] for o in reversed(out) if len(o)), None)
            if last is not None and np.hypot(*(pts[0] - last)) < 1e-12:
                # the piece starts where the last one ended (a smooth junction, or a trimmed
                # concave corner): one point, not two, so that a tool driven along the path
                # does not halt there for a sample
                pts = pts[1:]
            out.append(pts)
            if i < len(self.pieces) - 1 and s_lo < bounds[i + 1] < s_hi and self._turns[i] > 0:
                na = self._vertex_n_before[i]
                a0 = math.atan2(na[1], na[0])
                turn = self._turns[i]
                mm = max(2, math.ceil(offset * turn / spacing) + 1)
                ang = a0 + np.linspace(0.0, turn, mm)[1:-1]
                out.append(self._vertices[i] + offset * np.stack([np.cos(ang), np.sin(ang)], -1))
        return np.concatenate(out, axis=0)

    # ------------------------------------------------------------------ rays
    def _extended_segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Start points and end points of the segments, first/last extended by ``extension``."""
        a = self._seg_a.copy()
        b = a + self._seg_len[:, None] * self._seg_u
        if self._seg_idx[0] == 0:
            a[0] -= self.extension * self._seg_u[0]
        if self._seg_idx[-1] == len(self.pieces) - 1:
            b[-1] += self.extension * self._seg_u[-1]
        return a, b

    def ray_intersect(self, origins: np.ndarray, directions: np.ndarray, max_length: float):
        """Exact first crossing of rays with the edge (first/last segment extended finitely).

        Parameters
        ----------
        origins, directions : array_like
            Ray start points and unit directions, shape ``(N, 2)``.
        max_length : float
            Ray length, m.

        Returns
        -------
        lam : numpy.ndarray
            Distance from the origin to the first crossing, ``nan`` where the ray misses, m.
        """
        o = np.atleast_2d(np.asarray(origins, dtype=float))
        d = np.atleast_2d(np.asarray(directions, dtype=float))
        best = np.full(o.shape[0], np.inf)
        a, b = self._extended_segments()
        e = b - a  # (K, 2)
        # o + lam d = a + mu e  ->  solve [d, -e] [lam, mu]^T = a - o
        den = d[:, None, 0] * (-e[None, :, 1]) - d[:, None, 1] * (-e[None, :, 0])
        r = a[None] - o[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (r[..., 0] * (-e[None, :, 1]) - r[..., 1] * (-e[None, :, 0])) / den
            mu = (d[:, None, 0] * r[..., 1] - d[:, None, 1] * r[..., 0]) / den
        ok = (np.abs(den) > 1e-15) & (mu >= 0) & (mu <= 1) & (lam >= 0) & (lam <= max_length)
        best = np.minimum(best, np.where(ok, lam, np.inf).min(axis=1, initial=np.inf))
        if len(self._arc_idx):
            w = o[:, None, :] - self._arc_c[None]
            bq = np.einsum("nj,nkj->nk", d, w)
            cq = np.einsum("nkj,nkj->nk", w, w) - self._arc_r[None] ** 2
            disc = bq**2 - cq
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            for root in (-bq - sq, -bq + sq):
                hit = o[:, None, :] + root[..., None] * d[:, None, :]
                rel = hit - self._arc_c[None]
                phi = np.arctan2(rel[..., 1], rel[..., 0])
                delta = _wrap_2pi(self._arc_sigma * (phi - self._arc_phi0))
                ok = (disc >= 0) & (root >= 0) & (root <= max_length) & (delta <= np.abs(self._arc_dphi))
                best = np.minimum(best, np.where(ok, root, np.inf).min(axis=1, initial=np.inf))
        return np.where(np.isfinite(best), best, np.nan)

    # ------------------------------------------------------------------ placement
    def transformed(self, origin: Sequence[float], yaw: float) -> Workpiece:
        """A copy rotated by ``yaw`` (rad, about z) and then translated by ``origin`` (m)."""
        cz, sz = math.cos(yaw), math.sin(yaw)
        rot = np.array([[cz, -sz], [sz, cz]])
        off = np.asarray(origin, dtype=float)

        def tf(v: np.ndarray) -> np.ndarray:
            return rot @ v + off

        pieces: list[_Piece] = []
        for p in self.pieces:
            if isinstance(p, _Segment):
                pieces.append(_Segment(tf(p.a), tf(p.b)))
            else:
                pieces.append(_Arc(tf(p.center), p.radius, p.phi0 + yaw, p.dphi))
        return Workpiece(self.name, pieces, self.extension, dict(self.landmarks), self.source)

    # ------------------------------------------------------------------ geometry export
    def polyline(self, max_chord_error: float = 2e-8, extended: bool = True) -> np.ndarray:
        """Edge as a polyline (arcs discretised), in travel order, m.

        Parameters
        ----------
        max_chord_error : float
            Largest distance between an arc and its chords, m (the default keeps the ray-cast
            preview within a fraction of a micrometre of the exact edge).
        extended : bool
            Include the body's extensions of the first and last segment.
        """
        pts: list[np.ndarray] = []
        for p in self.pieces:
            if isinstance(p, _Segment):
                pts.append(p.a[None])
            else:
                step = 2.0 * math.acos(max(0.0, 1.0 - max_chord_error / p.radius))
                m = max(2, math.ceil(abs(p.dphi) / step) + 1)
                phi = p.phi0 + np.linspace(0.0, p.dphi, m)[:-1]
                pts.append(p.center + p.radius * np.stack([np.cos(phi), np.sin(phi)], -1))
        pts.append(self.pieces[-1].b[None])
        line = np.concatenate(pts, axis=0)
        if extended:
            u0 = self.pieces[0].direction
            u1 = self.pieces[-1].direction
            line = np.concatenate([line[:1] - self.extension * u0, line, line[-1:] + self.extension * u1])
        return line

    def build_body(
        self,
        client: int,
        z: float,
        height: float = 0.008,
        thickness: float = 0.03,
        rgba: Sequence[float] = (0.55, 0.58, 0.66, 1.0),
        visual_bottom: float | None = None,
    ) -> int:
        """Create the workpiece in a pybullet client; returns its body id.

        The body is static (mass 0). Its collision shape is only the edge face — a vertical
        triangle-mesh curtain along :meth:`polyline` from ``z - height/2`` to ``z + height/2`` —
        used by the preview sensor's ray cast; the contact force does not use pybullet's
        collision detection (see :mod:`bullet_scene.contact`). The visual shape is a plate of
        that height reaching ``thickness`` into the material.

        Parameters
        ----------
        client : int
            pybullet physics client id.
        z : float
            Height of the edge's mid-plane (the tcp height), m.
        height : float
            Plate height (thickness along z), m; keep it below the roller's width.
        thickness : float
            Visual depth of the plate into the material, m.
        rgba : sequence of float
            Visual colour.
        visual_bottom : float, optional
            Height of the visual block's bottom face, m (e.g. 0 to stand on the floor);
            default the plate's bottom ``z - height/2``.
        """
        import pybullet as pb

        line = self.polyline()
        m = line.shape[0]
        z0, z1 = z - height / 2.0, z + height / 2.0
        # curtain (collision): vertices 2i (bottom), 2i+1 (top)
        verts = np.empty((2 * m, 3))
        verts[0::2, :2] = line
        verts[1::2, :2] = line
        verts[0::2, 2] = z0
        verts[1::2, 2] = z1
        i = np.arange(m - 1)
        tri = np.stack([2 * i, 2 * i + 2, 2 * i + 1, 2 * i + 1, 2 * i + 2, 2 * i + 3], axis=1).reshape(-1)
        col = pb.createCollisionShape(
            pb.GEOM_MESH,
            vertices=verts.tolist(),
            indices=tri.tolist(),
            flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
            physicsClientId=client,
        )
        # visual plate: front (edge) and back polylines, miter offset into the material
        t = np.diff(line, axis=0)
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        left = _rot90(t)  # material side of each segment
        vn = np.concatenate([left[:1], left[:-1] + left[1:], left[-1:]])
        vn /= np.linalg.norm(vn, axis=1, keepdims=True)
        cos_half = np.einsum("ij,ij->i", vn, np.concatenate([left[:1], left]))
        back = line + thickness * vn / np.maximum(cos_half, 0.3)[:, None]
        ring = [line, back]
        vv = []
        zb = z0 if visual_bottom is None else float(visual_bottom)
        for poly in ring:
            for zz in (zb, z1):
                vv.append(np.column_stack([poly, np.full(m, zz)]))
        vis_verts = np.concatenate(vv)  # blocks: front-bottom, front-top, back-bottom, back-top
        fb, ft, bb, bt = (k * m for k in range(4))
        k = np.arange(m - 1)
        faces = []
        for r0, r1 in ((fb, ft), (ft, bt), (bt, bb), (bb, fb)):  # front, top, back, bottom
            q0, q1, q2, q3 = r0 + k, r0 + k + 1, r1 + k + 1, r1 + k
            faces.append(np.stack([q0, q1, q2, q0, q2, q3], axis=1))
            faces.append(np.stack([q0, q2, q1, q0, q3, q2], axis=1))  # both windings
        vis_idx = np.concatenate(faces).reshape(-1).tolist()
        vis = pb.createVisualShape(
            pb.GEOM_MESH,
            vertices=vis_verts.tolist(),
            indices=vis_idx,
            rgbaColor=list(rgba),
            physicsClientId=client,
        )
        return pb.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            physicsClientId=client,
        )


# ---------------------------------------------------------------------- factories
def _heading(theta: float) -> np.ndarray:
    return np.array([math.cos(theta), math.sin(theta)])


def straight_edge(length: float = 0.30) -> Workpiece:
    """A straight edge of ``length`` m along ``+x`` from the origin (material at ``+y``)."""
    return Workpiece(
        "straight",
        [_Segment(np.zeros(2), np.array([length, 0.0]))],
        landmarks={"start": 0.0, "end": length},
        source="builtin",
    )


def step_edge(
    angle_deg: float = 30.0, lead_in: float = 0.15, lead_out: float = 0.15, concave: bool = False
) -> Workpiece:
    """A step change of contour angle (paper Fig. 5 / Fig. 7).

    Parameters
    ----------
    angle_deg : float
        Change of contour angle at the corner, degrees (the paper's 30°).
    lead_in, lead_out : float
        Straight lengths before and after the corner, m.
    concave : bool
        ``False``: convex corner (the edge turns away from the tool, toward the material);
        ``True``: concave corner (the edge turns toward the tool; the roller touches both faces
        while it passes the corner).
    """
    turn = math.radians(angle_deg) * (-1.0 if concave else 1.0)
    v = np.array([lead_in, 0.0])
    end = v + lead_out * _heading(turn)
    return Workpiece(
        "step-concave" if concave else "step",
        [_Segment(np.zeros(2), v), _Segment(v, end)],
        landmarks={"start": 0.0, "step": lead_in, "end": lead_in + lead_out},
        source="builtin",
    )


def curved_edge(
    radius: float = 0.040,
    angle_deg: float = 90.0,
    lead_in: float = 0.12,
    lead_out: float = 0.10,
    concave: bool = False,
) -> Workpiece:
    """Straight lead-in, a circular arc of ``radius`` (the paper's 40 mm), straight lead-out.

    Parameters
    ----------
    radius : float
        Radius of curvature of the edge, m.
    angle_deg : float
        Angle the edge turns through along the arc, degrees.
    lead_in, lead_out : float
        Straight lengths before and after the arc, m.
    concave : bool
        ``False``: convex arc (material inside the circle); ``True``: concave arc.
    """
    sweep = math.radians(angle_deg)
    p0 = np.array([lead_in, 0.0])
    if concave:
        center = p0 + np.array([0.0, -radius])
        arc = _Arc(center, radius, math.pi / 2.0, -sweep)
        heading = -sweep
    else:
        center = p0 + np.array([0.0, radius])
        arc = _Arc(center, radius, -math.pi / 2.0, sweep)
        heading = sweep
    p1 = arc.b
    p2 = p1 + lead_out * _heading(heading)
    arc_len = radius * sweep
    return Workpiece(
        "curved-concave" if concave else "curved",
        [_Segment(np.zeros(2), p0), arc, _Segment(p1, p2)],
        landmarks={
            "start": 0.0,
            "arc_start": lead_in,
            "arc_end": lead_in + arc_len,
            "end": lead_in + arc_len + lead_out,
        },
        source="builtin",
    )


BUILTIN_CONTOURS: dict[str, object] = {
    "straight": straight_edge,
    "step": step_edge,
    "step-concave": lambda: step_edge(concave=True),
    "curved": curved_edge,
    "curved-concave": lambda: curved_edge(concave=True),
}


# ---------------------------------------------------------------------- CSV contours
def _read_csv_points(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Parse a contour CSV; returns points in mm ``(N, 2)`` and their 1-based line numbers."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise CosimError(f"contour file {path}: cannot read it ({exc})") from exc
    rows: list[tuple[float, float]] = []
    lines: list[int] = []
    header_seen = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        fields = [f.strip() for f in next(csv.reader([stripped]))]
        if not rows and not header_seen:
            try:
                [float(f) for f in fields]
            except ValueError:
                names = [f.lower() for f in fields]
                if names not in (["x_mm", "y_mm"], ["x", "y"]):
                    raise CosimError(
                        f"contour file {path}, line {lineno}: expected the header 'x_mm,y_mm' "
                        f"(or two numbers), got {stripped!r}"
                    ) from None
                header_seen = True
                continue
        if len(fields) != 2:
            raise CosimError(
                f"contour file {path}, line {lineno}: expected 2 columns (x_mm, y_mm), "
                f"got {len(fields)}: {stripped!r}"
            )
        try:
            x, y = float(fields[0]), float(fields[1])
        except ValueError:
            raise CosimError(f"contour file {path}, line {lineno}: not a number: {stripped!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise CosimError(f"contour file {path}, line {lineno}: non-finite value: {stripped!r}")
        rows.append((x, y))
        lines.append(lineno)
    return np.array(rows, dtype=float).reshape(-1, 2), np.array(lines, dtype=int)


def _segments_intersect(p: np.ndarray, tol: float = 1e-12) -> tuple[int, int] | None:
    """First pair ``(i, j)`` of non-adjacent segments ``p[i]p[i+1]``, ``p[j]p[j+1]`` that touch."""
    a, b = p[:-1], p[1:]
    n = len(a)
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    order = np.argsort(lo[:, 0])
    lo_s, hi_s = lo[order], hi[order]
    # sweep along x: candidates j (sorted) with lo_x[j] <= hi_x[i]
    ends = np.searchsorted(lo_s[:, 0], hi_s[:, 0], side="right")
    found: list[tuple[int, int]] = []
    for ii in range(n):
        js = np.arange(ii + 1, ends[ii])
        if js.size == 0:
            continue
        ov = (lo_s[js, 1] <= hi_s[ii, 1] + tol) & (hi_s[js, 1] >= lo_s[ii, 1] - tol)
        js = js[ov]
        if js.size == 0:
            continue
        i = order[ii]
        j = order[js]
        keep = np.abs(j - i) > 1
        j = j[keep]
        if j.size == 0:
            continue
        d1 = b[i] - a[i]
        d2 = b[j] - a[j]

        def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
            return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

        o1 = cross(d1, a[j] - a[i])
        o2 = cross(d1, b[j] - a[i])
        o3 = cross(d2, a[i] - a[j])
        o4 = cross(d2, b[i] - a[j])
        hit = (o1 * o2 <= 0) & (o3 * o4 <= 0)
        # collinear disjoint segments satisfy the test trivially: check projections overlap
        col = (np.abs(o1) <= tol) & (np.abs(o2) <= tol)
        if np.any(col):
            t0 = np.einsum("kj,j->k", a[j] - a[i], d1) / np.dot(d1, d1)
            t1 = np.einsum("kj,j->k", b[j] - a[i], d1) / np.dot(d1, d1)
            overlap = (np.maximum(t0, t1) >= 0) & (np.minimum(t0, t1) <= 1)
            hit = np.where(col, overlap, hit)
        for jj in j[hit]:
            found.append((min(i, int(jj)), max(i, int(jj))))
    return min(found) if found else None


def _smooth(points_m: np.ndarray, smoothing: float, step: float) -> np.ndarray:
    """Smoothing spline through the points, resampled every ``step`` m of arc length."""
    from scipy.interpolate import splev, splprep

    n = points_m.shape[0]
    if n < 4:
        raise CosimError(f"smoothing needs at least 4 points, got {n}")
    seg = np.linalg.norm(np.diff(points_m, axis=0), axis=1)
    u = np.concatenate([[0.0], np.cumsum(seg)])
    tck, _ = splprep(points_m.T, u=u, s=n * smoothing**2, k=3)
    fine = np.linspace(0.0, u[-1], max(50, int(20 * u[-1] / step)))
    xy = np.array(splev(fine, tck)).T
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    m = max(2, math.ceil(arc[-1] / step) + 1)
    target = np.linspace(0.0, arc[-1], m)
    return np.column_stack([np.interp(target, arc, xy[:, 0]), np.interp(target, arc, xy[:, 1])])


def contour_from_csv(
    path: str | Path,
    smoothing_mm: float | None = None,
    resample_mm: float = 0.5,
    normalise: bool = True,
) -> Workpiece:
    """A workpiece whose edge is a polyline read from a CSV file of points in millimetres.

    File format: UTF-8 text, one point per line as two comma-separated numbers ``x, y`` in mm,
    optionally preceded by the header line ``x_mm,y_mm`` (or ``x,y``); blank lines and lines
    starting with ``#`` are ignored. The points are the edge in travel order, with the material
    on the **left** of the travel direction (the tool runs along the right-hand side). At least
    two distinct points; consecutive duplicates are dropped; the polyline must not cross or touch
    itself, nor turn back sharper than 170° at a point.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.
    smoothing_mm : float, optional
        If given, fit a cubic smoothing spline that deviates from the points by about this much
        (rms, mm) and resample it; the resampled polyline is then the exact edge. ``None``: the
        polyline itself is the edge (its corners are sharp).
    resample_mm : float
        Point spacing of the smoothed edge, mm.
    normalise : bool
        Move and turn the contour so that its first point is at the origin and its first
        segment (of the points as given, before smoothing) heads along ``+x``: the local frame
        of the built-in workpieces, which the scene then places in the robot's workspace.
        ``False`` keeps the file's coordinates.

    Raises
    ------
    controllers.errors.CosimError
        Unreadable file, wrong columns, non-numeric or non-finite values, too few points,
        self-intersection, a too-sharp turn; the message names the file and the line.
    """
    path = Path(path)
    pts_mm, lines = _read_csv_points(path)
    if pts_mm.shape[0] >= 2:
        keep = np.concatenate([[True], np.any(np.diff(pts_mm, axis=0) != 0.0, axis=1)])
        pts_mm, lines = pts_mm[keep], lines[keep]
    if pts_mm.shape[0] < 2:
        raise CosimError(f"contour file {path}: needs at least 2 distinct points, found {pts_mm.shape[0]}")
    pts = pts_mm * 1e-3
    hit = _segments_intersect(pts)
    if hit is not None:
        i, j = hit
        raise CosimError(
            f"contour file {path}: the contour crosses itself: the segment from line "
            f"{lines[i]} to line {lines[i + 1]} meets the segment from line {lines[j]} to line "
            f"{lines[j + 1]}"
        )
    d = np.diff(pts, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    for k in range(len(d) - 1):
        turn = _signed_angle(d[k], d[k + 1])
        if abs(turn) > MAX_TURN:
            raise CosimError(
                f"contour file {path}, line {lines[k + 1]}: the contour turns by "
                f"{math.degrees(turn):.1f}°, sharper than {math.degrees(MAX_TURN):.0f}°"
            )
    if normalise:
        d0 = pts[1] - pts[0]
        yaw = -math.atan2(d0[1], d0[0])
        c, s = math.cos(yaw), math.sin(yaw)
        pts = (pts - pts[0]) @ np.array([[c, -s], [s, c]]).T
    if smoothing_mm is not None:
        if not (smoothing_mm > 0 and resample_mm > 0):
            raise CosimError("contour smoothing and resampling distances must be positive")
        pts = _smooth(pts, smoothing_mm * 1e-3, resample_mm * 1e-3)
        hit = _segments_intersect(pts)
        if hit is not None:
            raise CosimError(f"contour file {path}: the smoothed contour crosses itself")
    segs = [_Segment(pts[k], pts[k + 1]) for k in range(len(pts) - 1)]
    try:
        wp = Workpiece(path.stem, segs, source=str(path))
    except CosimError as exc:
        raise CosimError(f"contour file {path}: {exc}") from None
    wp.landmarks.update({"start": 0.0, "end": wp.length})
    return wp


def make_workpiece(contour: str | Path, smoothing_mm: float | None = None) -> Workpiece:
    """A built-in workpiece by name (:data:`BUILTIN_CONTOURS`) or a CSV contour file."""
    key = str(contour)
    if key in BUILTIN_CONTOURS:
        return BUILTIN_CONTOURS[key]()  # type: ignore[operator]
    if key.lower().endswith(".csv") or Path(key).exists():
        return contour_from_csv(key, smoothing_mm=smoothing_mm)
    raise CosimError(f"unknown contour {key!r}: use one of {', '.join(BUILTIN_CONTOURS)} or a .csv file")
