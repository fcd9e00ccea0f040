"""A workpiece: an exact edge composed of segments and arcs, and its geometric queries.

Conventions
-----------
An edge is a chain of *pieces* — straight segments (:class:`~bullet_scene.edges.Segment`) and
circular arcs (:class:`~bullet_scene.edges.Arc`) — traversed in the direction the tool travels.
The material lies on the **left** of the travel direction and the free side (where the roller
is) on the **right**, so that the paper's tangent ``t = [-f_y, f_x] / |f|`` (Fig. 2), built from
the contact force ``f`` that points from the edge to the tool, is the travel direction. With this
convention a *left* turn of the edge is a **convex** corner (the material's corner points at the
tool) and a *right* turn is **concave**.

Every piece is joined to the next one at a common end point (a *junction*). For geometric
queries the first and the last piece (always straight) are extended to infinity, so that the
signed distance, normal and arc length are defined everywhere; the pybullet body extends them by
:attr:`Workpiece.extension` only.

Exact queries (SI units, metres):

- :meth:`Workpiece.query` — signed distance (positive on the free side), closest edge point,
  outward normal (unit, pointing from the edge into the free side), tangent (unit, travel
  direction, ``t = rot90(n)``) and arc length ``s`` of the closest point (``s = 0`` at the
  edge's first point, negative on the lead-in extension); one point in plain floats, many with
  numpy, each piece answering for itself (:mod:`bullet_scene.edges`).
- :meth:`Workpiece.point_at`, :meth:`Workpiece.normal_at` — the edge as a function of ``s``.
- :meth:`Workpiece.ray_intersect` — exact first crossing of rays with the (finitely extended)
  edge, the ground truth of the preview sensor's ray cast.
- :meth:`Workpiece.features_near` — the contact features (open piece interiors, convex corners)
  near a point, for :mod:`bullet_scene.contact`.

The built-in contours are made in :mod:`bullet_scene.contours`, CSV contours are read in
:mod:`bullet_scene.contour_csv`, the pybullet body is built in :mod:`bullet_scene.workpiece_body`.
:meth:`Workpiece.transformed` places a workpiece in the world (rotation about z, then
translation); the scene uses the placed copy, so all queries are then in world coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from bullet_scene.edges import (
    Arc,
    ArcArrays,
    ArcFloats,
    Corner,
    Piece,
    Segment,
    SegmentArrays,
    SegmentFloats,
    rot90,
    signed_angle,
)
from bullet_scene.workpiece_body import build_body
from controllers.errors import CosimError

try:  # the one-point query in C (optional at build time; the same numbers bit for bit)
    from bullet_scene._native.edges import query_one as _query_one_c
except ImportError:  # pragma: no cover - no C compiler at install time
    _query_one_c = None

__all__ = ["MAX_TURN", "NEAR_GUARD", "EdgeQuery", "Feature", "Workpiece"]

#: turns sharper than this (rad) make the signed distance ambiguous and are refused
MAX_TURN = math.radians(170.0)

#: up to this many pieces a one-point question (the query, the contact's features) loops over
#: the pieces in plain floats; beyond it numpy's vectorised form is cheaper (a 5,000-piece CSV
#: contour: ~11 ms a re-selection in plain floats, ~0.6 ms vectorised)
_PLAIN_PIECES = 32

#: relative width of the band about a contact reach where :meth:`Workpiece.features_near`
#: leaves its plain-float distances for numpy's (the two differ by ~1e-16 of the coordinates)
NEAR_GUARD = 1e-9

#: a contact feature: a piece's open interior or a convex corner; each has
#: ``interior(x, y) -> (delta, nx, ny) | None``
Feature = SegmentFloats | ArcFloats | Corner


class EdgeQuery(NamedTuple):
    """Result of :meth:`Workpiece.query` for ``N`` points (arrays with leading axis ``N``).

    A named tuple, not a frozen dataclass: the one-point query runs every sample, where the
    dataclass's guarded ``__init__`` cost more than the query's arithmetic.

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


@dataclass
class Workpiece:
    """A workpiece: an exact edge made of segments and arcs.

    Parameters
    ----------
    name : str
        Short name (``straight``, ``step``, ``step-concave``, ``curved``, or the file stem).
    pieces : sequence of Segment or Arc
        The edge's pieces in travel order; first and last must be straight segments; consecutive
        pieces share an end point. Built by :mod:`bullet_scene.contours` and
        :mod:`bullet_scene.contour_csv`.
    extension : float
        How far the pybullet body (and :meth:`ray_intersect`) extends the first and last segment
        beyond the edge's ends, m.
    landmarks : dict
        Named arc lengths along the edge (e.g. ``"step"``, ``"arc_start"``), m.
    source : str
        Where the edge came from (for error messages and run metadata).
    """

    name: str
    pieces: Sequence[Piece]
    extension: float = 0.20
    landmarks: dict[str, float] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        self.pieces = tuple(self.pieces)
        if not self.pieces:
            raise CosimError(f"workpiece {self.name}: the edge has no pieces")
        if not (isinstance(self.pieces[0], Segment) and isinstance(self.pieces[-1], Segment)):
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
        self._build_junctions()
        seg_idx = [i for i, p in enumerate(pieces) if isinstance(p, Segment)]
        arc_idx = [i for i, p in enumerate(pieces) if isinstance(p, Arc)]
        self._seg_idx = np.array(seg_idx, dtype=int)
        self._arc_idx = np.array(arc_idx, dtype=int)
        # foot ranges: the first and the last piece (segments) are open-ended
        lo = [-math.inf if i == 0 else 0.0 for i in range(n)]
        hi = [math.inf if i == n - 1 else p.length for i, p in enumerate(pieces)]
        self._segs = SegmentArrays([pieces[i] for i in seg_idx], np.array([lo[i] for i in seg_idx]),
                                   np.array([hi[i] for i in seg_idx]))
        self._arcs = ArcArrays([pieces[i] for i in arc_idx])
        self._build_prune(pieces, lo, hi)
        # pseudo-normal used when the closest point is a piece's start / end (a junction)
        start_n = np.zeros((n, 2))
        end_n = np.zeros((n, 2))
        for i, p in enumerate(pieces):
            start_n[i] = self._vertex_pseudo[i - 1] if i > 0 else -rot90(p.start_tangent())
            end_n[i] = self._vertex_pseudo[i] if i < n - 1 else -rot90(p.end_tangent())
        self._start_n, self._end_n = start_n, end_n
        # plain-float pieces: the one-point path of query() and the contact's features
        floats = [p.floats(lo[i], hi[i]) if isinstance(p, Segment) else p.floats()
                  for i, p in enumerate(pieces)]
        self._rows = [(f, float(self._s0[i]), tuple(map(float, start_n[i])), tuple(map(float, end_n[i])))
                      for i, f in enumerate(floats)]
        self._piece_features: tuple[Feature, ...] = tuple(floats)
        # the same rows for the compiled one-point query: kind (0 segment, 1 arc), the
        # plain-float parameters (padded to 10), s0, the start and the end normal
        self._table = np.array([(0.0 if isinstance(f, SegmentFloats) else 1.0, *f,
                                 *(0.0,) * (10 - len(f)), s0, *sn, *en)
                                for f, s0, sn, en in self._rows])
        #: answer one-point queries in C (:mod:`bullet_scene._native.edges`) where it was built
        self.native = _query_one_c is not None
        self._corners = tuple(
            Corner(*(float(c) for c in (*self._vertices[j], *self._vertex_n_before[j],
                                        *self._vertex_n_after[j])))
            for j, turn in enumerate(self._turns) if turn > 1e-12
        )

    def _build_prune(self, pieces: Sequence[Any], lo: list[float], hi: list[float]) -> None:
        """Bounding boxes for one-point queries on a long polyline (see :meth:`_candidates`):
        only for edges of segments alone beyond :data:`_PLAIN_PIECES` pieces (None otherwise)."""
        self._prune: tuple[np.ndarray, ...] | None = None
        if len(pieces) <= _PLAIN_PIECES or len(self._arc_idx):
            return
        a = self._segs.a
        b = a + self._segs.length[:, None] * self._segs.u
        box_lo, box_hi = np.minimum(a, b), np.maximum(a, b)
        open_end = ~(np.isfinite(np.array(lo)) & np.isfinite(np.array(hi)))  # the first, the last
        box_lo[open_end], box_hi[open_end] = -math.inf, math.inf
        # x and y apart, each contiguous (the per-query arithmetic runs on whole columns)
        self._prune = tuple(np.ascontiguousarray(v) for v in (
            box_lo[:, 0], box_hi[:, 0], box_lo[:, 1], box_hi[:, 1], a[:, 0], a[:, 1]))

    def _candidates(self, x: float, y: float) -> np.ndarray:
        """The pieces (ascending) that can hold the point of the edge nearest ``(x, y)``: those
        whose bounding box is not farther than some piece's start point (a distance every
        nearest piece is within), with a margin far above the rounding of either bound. Every
        piece at the least distance is among them, in its order, so ``argmin`` over them picks
        the piece ``argmin`` over all picks."""
        lx, hx, ly, hy, ax, ay = self._prune  # type: ignore[misc]
        dx = np.maximum(np.maximum(lx - x, x - hx), 0.0)
        dy = np.maximum(np.maximum(ly - y, y - hy), 0.0)
        ex, ey = ax - x, ay - y
        upper = math.sqrt(float(np.min(ex * ex + ey * ey)))  # squares: the margin covers rounding
        bound = upper * (1.0 + 1e-9) + 1e-12
        return np.flatnonzero(dx * dx + dy * dy <= bound * bound)

    def _build_junctions(self) -> None:
        """Vertex, turn angle, normals of the piece before / after, pseudo-normal per junction."""
        pieces = self.pieces
        n = len(pieces)
        turns = np.zeros(max(n - 1, 0))
        n_before = np.zeros((max(n - 1, 0), 2))
        n_after = np.zeros((max(n - 1, 0), 2))
        for j in range(n - 1):
            ta, tb = pieces[j].end_tangent(), pieces[j + 1].start_tangent()
            turns[j] = signed_angle(ta, tb)
            if abs(turns[j]) > MAX_TURN:
                raise CosimError(
                    f"workpiece {self.name}: turn of {math.degrees(turns[j]):.1f}° at junction "
                    f"{j} is sharper than {math.degrees(MAX_TURN):.0f}°"
                )
            n_before[j] = -rot90(ta)
            n_after[j] = -rot90(tb)
        pseudo = n_before + n_after
        if len(pseudo):
            pseudo /= np.linalg.norm(pseudo, axis=1, keepdims=True)
        self._turns = turns
        self._vertex_n_before = n_before
        self._vertex_n_after = n_after
        self._vertex_pseudo = pseudo
        self._vertices = np.array([p.b for p in pieces[:-1]]).reshape(-1, 2)

    # ------------------------------------------------------------------ properties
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

    @property
    def corners(self) -> tuple[Corner, ...]:
        """The convex corners (junctions with a left turn) as contact features."""
        return self._corners

    # ------------------------------------------------------------------ closest points
    def _pieces_closest(self, p: np.ndarray, sel: np.ndarray | None = None):
        """Closest point on every piece for every point ``p`` (shape ``(N, 2)``).

        Returns arrays of shape ``(N, n_pieces)`` (distance, s) and ``(N, n_pieces, 2)``
        (closest point, normal used for the sign; a junction's pseudo-normal at a piece's end).
        ``sel``: only the pieces it indexes (ascending), an edge of segments alone; the same
        numbers as their columns of the whole answer, element by element.
        """
        if sel is not None:
            where, c, ds, nn = self._segs.closest(p, sel)
            dist = np.linalg.norm(p[:, None, :] - c, axis=-1)
            end_n = np.where((where > 0)[..., None], self._end_n[sel][None], nn)
            nrm = np.where((where < 0)[..., None], self._start_n[sel][None], end_n)
            return dist, self._s0[sel][None] + ds, c, nrm
        n_pts = p.shape[0]
        n = len(self.pieces)
        dist = np.empty((n_pts, n))
        s = np.empty((n_pts, n))
        c = np.empty((n_pts, n, 2))
        nrm = np.empty((n_pts, n, 2))
        for group, k in ((self._segs, self._seg_idx), (self._arcs, self._arc_idx)):
            if not len(k):
                continue
            where, cc, ds, nn = group.closest(p)
            c[:, k] = cc
            dist[:, k] = np.linalg.norm(p[:, None, :] - cc, axis=-1)
            s[:, k] = self._s0[k][None] + ds
            end_n = np.where((where > 0)[..., None], self._end_n[k][None], nn)
            nrm[:, k] = np.where((where < 0)[..., None], self._start_n[k][None], end_n)
        return dist, s, c, nrm

    def piece_distances(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance of each point to each piece (ends extended), ``(N, n_pieces)``, m."""
        return self._pieces_closest(np.atleast_2d(np.asarray(points, dtype=float)))[0]

    def features_near(self, x: float, y: float, reach: float) -> list[Feature]:
        """The contact features within ``reach`` (m) of the point ``(x, y)``.

        The features are the open interiors of the pieces (:class:`~bullet_scene.edges.
        SegmentFloats`, :class:`~bullet_scene.edges.ArcFloats`) nearer than ``reach``, in edge
        order, then the convex corners (:class:`~bullet_scene.edges.Corner`) nearer than
        ``reach``. Each answers ``interior(x, y) -> (delta, nx, ny) | None``: the signed
        distance and outward normal of a point whose foot lies in its open region.
        """
        near_piece = self._near_pieces(x, y, reach) if len(self._rows) <= _PLAIN_PIECES else None
        if near_piece is None:  # a piece at the reach within the guard: numpy's distance decides
            near_piece = self.piece_distances(np.array([[x, y]]))[0] < reach
        out: list[Feature] = [f for f, near in zip(self._piece_features, near_piece, strict=True)
                              if near]
        out.extend(c for c in self._corners if math.hypot(x - c.vx, y - c.vy) < reach)
        return out

    def _near_pieces(self, x: float, y: float, reach: float) -> list[bool] | None:
        """Which pieces lie within ``reach`` of ``(x, y)`` by their plain-float closest points
        (the one-point :meth:`query`'s), or None when a distance is within
        :data:`NEAR_GUARD` of ``reach`` (then only :meth:`piece_distances` can tell which side
        its numpy arithmetic falls on).

        Both distances are the same continuous function computed two ways, rounding apart by
        a few ulps of the coordinates (numpy's vectorised ``arctan2``, ``cos`` and ``sin``
        against libm's, ``sqrt(dx**2 + dy**2)`` against ``hypot``): outside the guard they
        agree on ``< reach``, so the features selected are the numpy path's, bit for bit.
        """
        guard = NEAR_GUARD * (1.0 + abs(x) + abs(y) + reach)
        out = []
        for piece, _s0, _sn, _en in self._rows:
            _where, cx, cy, _ds, _nn = piece.closest(x, y)
            d = math.hypot(x - cx, y - cy)
            if abs(d - reach) <= guard:
                return None
            out.append(d < reach)
        return out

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
        if single and len(self._rows) <= _PLAIN_PIECES:
            return self._query_one(float(p[0]), float(p[1]))
        p = np.atleast_2d(p)
        sel = self._candidates(float(p[0, 0]), float(p[0, 1])) if single and self._prune else None
        dist, s, c, nrm = self._pieces_closest(p, sel)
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
        out = EdgeQuery(sd, cb, normal, rot90(normal), s[rows, best])
        if single:
            return EdgeQuery(*(float(v[0]) if v.ndim == 1 else v[0] for v in out))
        return out

    def _query_one(self, x: float, y: float) -> EdgeQuery:
        """:meth:`query` for one point in plain floats (same rules as the vectorised path), in
        C where it was built (:attr:`native`: the same numbers bit for bit)."""
        if self.native:
            sd, cx, cy, nx, ny, sc = _query_one_c(self._table, x, y, math.hypot)
            return EdgeQuery(sd, np.array([cx, cy]), np.array([nx, ny]), np.array([-ny, nx]), sc)
        best = None
        for piece, s0, sn, en in self._rows:
            where, cx, cy, ds, nn = piece.closest(x, y)
            if where:
                nn = sn if where < 0 else en
            d = math.hypot(x - cx, y - cy)
            if best is None or d < best[0]:
                best = (d, cx, cy, nn, s0 + ds)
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

    # ------------------------------------------------------------------ the edge along s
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
        return rot90(self._at(s)[1])

    def _at(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        sa = np.asarray(s, dtype=float)
        flat = np.atleast_1d(sa)
        k = self._locate(flat)
        pts = np.empty((flat.size, 2))
        nrm = np.empty((flat.size, 2))
        for i in np.unique(k):
            m = k == i
            pts[m], nrm[m] = self.pieces[i].points_normals(flat[m] - self._s0[i])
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
                both = isinstance(self.pieces[j], Segment) and isinstance(self.pieces[j + 1], Segment)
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
            p, nrm = self.pieces[i].points_normals(s - self._s0[i])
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
        best = np.minimum(best, self._segs.ray(o, d, max_length, self.extension, self.extension))
        if len(self._arc_idx):
            best = np.minimum(best, self._arcs.ray(o, d, max_length))
        return np.where(np.isfinite(best), best, np.nan)

    # ------------------------------------------------------------------ placement
    def transformed(self, origin: Sequence[float], yaw: float) -> Workpiece:
        """A copy rotated by ``yaw`` (rad, about z) and then translated by ``origin`` (m)."""
        cz, sz = math.cos(yaw), math.sin(yaw)
        rot = np.array([[cz, -sz], [sz, cz]])
        off = np.asarray(origin, dtype=float)
        pieces = [p.transformed(rot, off) if isinstance(p, Segment) else p.transformed(rot, off, yaw)
                  for p in self.pieces]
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
            if isinstance(p, Segment):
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

    #: :func:`bullet_scene.workpiece_body.build_body` as a method: ``wp.build_body(client, z, ...)``
    build_body = build_body
