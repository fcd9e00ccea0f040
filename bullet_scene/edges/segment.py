"""The straight segment of an edge: geometry, closest point (one point / many), ray crossing.

A segment runs from ``a`` to ``b`` in the travel direction ``u``; the material lies on its left,
so its outward normal (edge → free side) is ``(u_y, -u_x)``. Its closest-point queries clip the
foot parameter ``t`` (distance from ``a`` along ``u``) to ``[lo, hi]``: ``[0, length]`` for an
inner segment, an open end (``-inf`` / ``+inf``) for the first or last segment of an edge,
which the workpiece extends to infinity.

The one-point form :meth:`SegmentFloats.closest` (plain floats: the per-sample path) and the
many-point form :meth:`SegmentArrays.closest` (numpy over points and segments) are the same
arithmetic; ``tests/test_edges.py`` pins them equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from bullet_scene.edges.planar import rot90

__all__ = ["Segment", "SegmentArrays", "SegmentFloats"]

# where the closest point lies: before the start, inside, after the end
_START, _INSIDE, _END = -1, 0, 1


@dataclass(frozen=True)
class Segment:
    """A straight piece of an edge from ``a`` to ``b`` (m, shape ``(2,)`` each)."""

    a: np.ndarray
    b: np.ndarray

    @property
    def length(self) -> float:
        """Length, m."""
        return float(np.hypot(*(self.b - self.a)))

    @property
    def direction(self) -> np.ndarray:
        """Unit travel direction ``u``."""
        return (self.b - self.a) / self.length

    def start_tangent(self) -> np.ndarray:
        """Unit tangent at the start (``u``)."""
        return self.direction

    def end_tangent(self) -> np.ndarray:
        """Unit tangent at the end (``u``)."""
        return self.direction

    def points_normals(self, ds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points at distances ``ds`` (m) from ``a`` along the segment, and their normals."""
        u = self.direction
        p = self.a + ds[:, None] * u
        return p, np.broadcast_to(-rot90(u), p.shape)

    def transformed(self, rot: np.ndarray, off: np.ndarray) -> Segment:
        """The segment rotated by ``rot`` (2x2) and then translated by ``off`` (m)."""
        return Segment(rot @ self.a + off, rot @ self.b + off)

    def floats(self, lo: float, hi: float) -> SegmentFloats:
        """The plain-float form for one-point queries, foot parameter clipped to ``[lo, hi]``."""
        u = self.direction
        return SegmentFloats(float(self.a[0]), float(self.a[1]), float(u[0]), float(u[1]), lo, hi)


class SegmentFloats(NamedTuple):
    """One segment as plain floats: start ``(ax, ay)``, unit direction ``(ux, uy)``, foot range.

    Attributes
    ----------
    ax, ay : float
        Start point, m.
    ux, uy : float
        Unit travel direction.
    lo, hi : float
        Range of the foot parameter ``t`` (m from the start): ``0`` / ``length``, or
        ``-inf`` / ``inf`` at an open (infinitely extended) end.
    """

    ax: float
    ay: float
    ux: float
    uy: float
    lo: float
    hi: float

    def closest(self, x: float, y: float) -> tuple[int, float, float, float, tuple[float, float]]:
        """Closest point of the segment to ``(x, y)``.

        Returns
        -------
        tuple
            ``(where, cx, cy, ds, normal)``: ``where`` is -1 / 0 / 1 for a foot before the
            start, inside, after the end; ``(cx, cy)`` the closest point (m); ``ds`` its
            distance from the start along the segment (m); ``normal`` the segment's outward
            normal (valid inside; at an end the edge's junction normal applies).
        """
        ax, ay, ux, uy, lo, hi = self
        t = (x - ax) * ux + (y - ay) * uy
        tc = min(max(t, lo), hi)
        where = _START if t < lo else _END if t > hi else _INSIDE
        return where, ax + tc * ux, ay + tc * uy, tc, (uy, -ux)

    def interior(self, x: float, y: float) -> tuple[float, float, float] | None:
        """Contact feature: the open interior ``lo <= t < hi``.

        Returns
        -------
        tuple or None
            ``(delta, nx, ny)``: signed distance of ``(x, y)`` from the segment's line (m,
            positive on the free side) and the outward normal; ``None`` when the foot of
            ``(x, y)`` lies outside the interior.
        """
        ax, ay, ux, uy, lo, hi = self
        wx, wy = x - ax, y - ay
        t = wx * ux + wy * uy
        if not (lo <= t < hi):
            return None
        nx, ny = uy, -ux
        return wx * nx + wy * ny, nx, ny


class SegmentArrays:
    """``K`` segments as arrays, for queries of many points at once.

    Parameters
    ----------
    segments : sequence of Segment
        The segments (``K >= 0``).
    lo, hi : numpy.ndarray
        Foot-parameter range of each segment, shape ``(K,)`` (see :class:`SegmentFloats`).
    """

    def __init__(self, segments, lo: np.ndarray, hi: np.ndarray) -> None:
        self.a = np.array([s.a for s in segments]).reshape(-1, 2)
        self.u = np.array([s.direction for s in segments]).reshape(-1, 2)
        self.length = np.array([s.length for s in segments])
        self.normal = -rot90(self.u)
        self.lo, self.hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)

    def __len__(self) -> int:
        return self.a.shape[0]

    def closest(self, p: np.ndarray, sel: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Closest point on every segment (or on the segments ``sel`` indexes, in that order: the
        same numbers, element by element) for every point ``p`` (shape ``(N, 2)``).

        Returns
        -------
        where : numpy.ndarray
            ``(N, K)`` int: -1 / 0 / 1 for a foot before the start, inside, after the end.
        closest : numpy.ndarray
            ``(N, K, 2)`` closest points, m.
        ds : numpy.ndarray
            ``(N, K)`` distance of the closest point from each segment's start, m.
        normal : numpy.ndarray
            ``(N, K, 2)`` the segments' outward normals (valid inside).
        """
        a, u, lo, hi, normal = ((self.a, self.u, self.lo, self.hi, self.normal) if sel is None else
                                (self.a[sel], self.u[sel], self.lo[sel], self.hi[sel],
                                 self.normal[sel]))
        w = p[:, None, :] - a[None]
        t = np.einsum("nkj,kj->nk", w, u)
        tc = np.clip(t, lo, hi)
        cc = a[None] + tc[..., None] * u[None]
        where = np.where(t < lo, _START, np.where(t > hi, _END, _INSIDE))
        return where, cc, tc, np.broadcast_to(normal[None], cc.shape)

    def ray(self, o: np.ndarray, d: np.ndarray, max_length: float, start_ext: float = 0.0,
            end_ext: float = 0.0) -> np.ndarray:
        """Distance along each ray to its first crossing of any segment.

        Parameters
        ----------
        o, d : numpy.ndarray
            Ray origins and unit directions, shape ``(N, 2)``.
        max_length : float
            Ray length, m.
        start_ext, end_ext : float
            Extension of the first segment before its start and of the last one beyond its
            end, m (the finite stand-in for an open end).

        Returns
        -------
        numpy.ndarray
            ``(N,)`` distances, ``inf`` where a ray crosses no segment within ``max_length``.
        """
        a = self.a.copy()
        b = a + self.length[:, None] * self.u
        if len(a):
            a[0] -= start_ext * self.u[0]
            b[-1] += end_ext * self.u[-1]
        e = b - a  # (K, 2)
        # o + lam d = a + mu e  ->  solve [d, -e] [lam, mu]^T = a - o
        den = d[:, None, 0] * (-e[None, :, 1]) - d[:, None, 1] * (-e[None, :, 0])
        r = a[None] - o[:, None]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # masked by ok below
            lam = (r[..., 0] * (-e[None, :, 1]) - r[..., 1] * (-e[None, :, 0])) / den
            mu = (d[:, None, 0] * r[..., 1] - d[:, None, 1] * r[..., 0]) / den
        ok = (np.abs(den) > 1e-15) & (mu >= 0) & (mu <= 1) & (lam >= 0) & (lam <= max_length)
        return np.where(ok, lam, math.inf).min(axis=1, initial=math.inf)
