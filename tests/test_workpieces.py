"""Exact edge geometry of the workpieces, the CSV contour reader and the pybullet body."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
from numpy.testing import assert_allclose

from bullet_scene.sensors import WORKPIECE_RAY_GROUP
from bullet_scene.workpieces import (
    BUILTIN_CONTOURS,
    contour_from_csv,
    curved_edge,
    make_workpiece,
    step_edge,
    straight_edge,
)
from controllers.errors import CosimError

PLACE = ((0.46, 0.10), -math.pi / 2)


def builtin(name: str, placed: bool = True):
    wp = make_workpiece(name)
    return wp.transformed(*PLACE) if placed else wp


def _away_from_corners(wp, s: np.ndarray, margin: float) -> np.ndarray:
    """Mask of arc lengths farther than ``margin`` from every junction with a turn."""
    keep = np.ones_like(s, dtype=bool)
    s_j = np.cumsum([p.length for p in wp.pieces])[:-1]
    for sj, turn in zip(s_j, wp.turn_angles, strict=True):
        if abs(turn) > 1e-9:
            keep &= np.abs(s - sj) > margin
    return keep


@pytest.mark.parametrize("name", list(BUILTIN_CONTOURS))
@pytest.mark.parametrize("offset", [0.0095, 0.002, -0.003])
def test_signed_distance_along_normals(name: str, offset: float) -> None:
    wp = builtin(name)
    s = np.linspace(-0.05, wp.length + 0.05, 1501)
    s = s[_away_from_corners(wp, s, 0.02)]
    pts = wp.point_at(s) + offset * wp.normal_at(s)
    q = wp.query(pts)
    assert_allclose(q.distance, offset, atol=1e-12)
    assert_allclose(q.arc_length, s, atol=1e-12)
    assert_allclose(q.closest, wp.point_at(s), atol=1e-12)
    assert_allclose(q.normal, wp.normal_at(s), atol=1e-9)
    assert_allclose(q.tangent, wp.tangent_at(s), atol=1e-9)


@pytest.mark.parametrize("name", list(BUILTIN_CONTOURS))
def test_query_is_self_consistent(name: str) -> None:
    wp = builtin(name)
    rng = np.random.default_rng(1)
    pts = wp.point_at(rng.uniform(0, wp.length, 400)) + rng.normal(0, 0.01, (400, 2))
    q = wp.query(pts)
    assert_allclose(q.closest + q.distance[:, None] * q.normal, pts, atol=1e-12)
    assert_allclose(np.linalg.norm(q.normal, axis=1), 1.0, atol=1e-12)
    assert_allclose(np.einsum("ij,ij->i", q.normal, q.tangent), 0.0, atol=1e-12)
    assert_allclose(wp.point_at(q.arc_length), q.closest, atol=1e-12)
    # brute force: distance to dense points of the edge (spacing 20 µm)
    line = wp.offset_path(0.0, spacing=2e-5, s_range=(-0.1, wp.length + 0.1))
    d = np.array([np.min(np.linalg.norm(line - p, axis=1)) for p in pts])
    assert np.all(np.abs(q.distance) <= d + 1e-12)
    assert np.all(np.abs(q.distance) >= d - 1.1e-5)


def test_convex_and_concave_corners() -> None:
    convex = step_edge()
    concave = step_edge(concave=True)
    assert convex.turn_angles[0] == pytest.approx(math.radians(30))
    assert concave.turn_angles[0] == pytest.approx(-math.radians(30))
    v = np.array([0.15, 0.0])
    # convex: a point out along the bisector of the free-side normals sees the corner
    bis = np.array([math.sin(math.radians(15)), -math.cos(math.radians(15))])
    q = convex.query(v + 0.01 * bis)
    assert q.distance == pytest.approx(0.01)
    assert_allclose(q.closest, v, atol=1e-15)
    assert_allclose(q.normal, bis, atol=1e-12)
    # concave: the material side of both faces is negative, the free side positive
    assert concave.signed_distance(v + 0.01 * np.array([0.0, 1.0])) < 0
    assert concave.signed_distance(v + 0.01 * np.array([0.0, -1.0])) > 0


def test_curved_edge_geometry() -> None:
    wp = curved_edge()
    assert wp.landmarks["arc_end"] - wp.landmarks["arc_start"] == pytest.approx(0.02 * math.pi)
    centre = np.array([0.12, 0.04])
    s = np.linspace(wp.landmarks["arc_start"], wp.landmarks["arc_end"], 50)
    assert_allclose(np.linalg.norm(wp.point_at(s) - centre, axis=1), 0.04, atol=1e-15)
    # the roller centre path of a convex arc is the circle of radius 40 mm + offset
    q = wp.query(centre + 0.049 * np.array([[math.cos(a), math.sin(a)] for a in (-1.2, -0.5)]))
    assert_allclose(q.distance, 0.009, atol=1e-15)
    assert_allclose(wp.end, [0.12 + 0.04 + 0.0, 0.04 + 0.10], atol=1e-15)


def test_transformed_preserves_geometry() -> None:
    wp = step_edge()
    moved = wp.transformed((0.3, -0.2), 0.7)
    rng = np.random.default_rng(2)
    pts = rng.normal(0.1, 0.05, (100, 2))
    c, s = math.cos(0.7), math.sin(0.7)
    moved_pts = pts @ np.array([[c, -s], [s, c]]).T + [0.3, -0.2]
    assert_allclose(moved.signed_distance(moved_pts), wp.signed_distance(pts), atol=1e-13)
    assert_allclose(moved.arc_length(moved_pts), wp.arc_length(pts), atol=1e-13)


def test_ray_intersect_exact() -> None:
    wp = straight_edge()
    lam = wp.ray_intersect([[0.1, -0.05], [0.1, 0.05], [0.9, -0.05]], [[0, 1], [0, -1], [0, 1]],
                           0.2)
    assert_allclose(lam[:2], [0.05, 0.05], atol=1e-15)
    assert np.isnan(lam[2])  # beyond the body's extension
    arc = curved_edge()
    centre = np.array([0.12, 0.04])
    d = np.array([[math.cos(-0.6), math.sin(-0.6)]])
    lam = arc.ray_intersect(centre + 0.1 * d, -d, 0.2)
    assert lam[0] == pytest.approx(0.06, abs=1e-14)


def test_offset_path_at_convex_corner_is_round() -> None:
    wp = step_edge()
    path = wp.offset_path(0.009, spacing=1e-4)
    assert_allclose(wp.signed_distance(path), 0.009, atol=1e-13)
    assert np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) < 1.5e-4


def test_unknown_contour_name() -> None:
    with pytest.raises(CosimError, match="unknown contour 'zigzag'"):
        make_workpiece("zigzag")


# ------------------------------------------------------------------ CSV contours
def _write(tmp_path: Path, text: str, name: str = "c.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_contour_in_mm(tmp_path: Path) -> None:
    path = _write(tmp_path, "# a comment\nx_mm,y_mm\n0,0\n100,0\n\n100,0\n150,50\n")
    wp = contour_from_csv(path, normalise=False)
    assert wp.length == pytest.approx(0.1 + 0.05 * math.sqrt(2))
    assert_allclose(wp.junctions, [[0.1, 0.0]])
    assert wp.turn_angles[0] == pytest.approx(math.pi / 4)  # left turn: convex
    assert wp.signed_distance(np.array([0.05, -0.01])) == pytest.approx(0.01)
    assert wp.name == "c"
    # normalised: starts at the origin heading +x
    path2 = _write(tmp_path, "x,y\n10,10\n10,110\n", "d.csv")
    wp2 = contour_from_csv(path2)
    assert_allclose(wp2.start, [0, 0], atol=1e-15)
    assert_allclose(wp2.end, [0.1, 0], atol=1e-15)


def test_csv_contour_without_header_and_smoothed(tmp_path: Path) -> None:
    t = np.linspace(0, 1, 41)
    pts = np.column_stack([200 * t, 20 * np.sin(2 * np.pi * t)])
    path = _write(tmp_path, "\n".join(f"{x:.6f},{y:.6f}" for x, y in pts) + "\n")
    raw = contour_from_csv(path)
    smooth = contour_from_csv(path, smoothing_mm=0.05, resample_mm=0.5)
    assert len(raw.pieces) == 40
    assert len(smooth.pieces) > 400
    assert smooth.length == pytest.approx(raw.length, rel=2e-3)
    # the smoothed edge passes within ~0.2 mm of the points
    assert np.max(np.abs(smooth.signed_distance(raw.polyline(extended=False)))) < 2e-4


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("x_mm,y_mm\n0,0\n", r"needs at least 2 distinct points, found 1"),
        ("x_mm,y_mm\n0,0\n0,0\n", r"needs at least 2 distinct points, found 1"),
        ("", r"needs at least 2 distinct points, found 0"),
        ("x_mm,y_mm\n0,0\n1,nan\n", r"line 3: non-finite value"),
        ("0,0\n1,inf\n", r"line 2: non-finite value"),
        ("x_mm,y_mm\n0,0\n1,abc\n", r"line 3: not a number"),
        ("x_mm,y_mm,z_mm\n0,0,0\n", r"line 1: expected the header 'x_mm,y_mm'"),
        ("x_mm,y_mm\n0,0\n1,2,3\n", r"line 3: expected 2 columns \(x_mm, y_mm\), got 3"),
        ("x_mm,y_mm\n0,0\n5\n", r"line 3: expected 2 columns \(x_mm, y_mm\), got 1"),
        (
            "x_mm,y_mm\n0,0\n100,0\n100,50\n50,50\n50,-20\n",
            r"crosses itself: the segment from line 2 to line 3 meets the segment "
            r"from line 5 to line 6",
        ),
        ("x_mm,y_mm\n0,0\n100,0\n0,1\n", r"line 3: the contour turns by"),
    ],
)
def test_bad_csv_contours(tmp_path: Path, text: str, match: str) -> None:
    path = _write(tmp_path, text, "bad.csv")
    with pytest.raises(CosimError, match=match) as info:
        contour_from_csv(path)
    assert str(path) in str(info.value)


def test_unreadable_csv(tmp_path: Path) -> None:
    missing = tmp_path / "missing.csv"
    with pytest.raises(CosimError, match=r"missing.csv: cannot read it"):
        contour_from_csv(missing)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(CosimError, match=r"binary.csv: cannot read it"):
        contour_from_csv(binary)
    with pytest.raises(CosimError, match=r"cannot read it"):
        contour_from_csv(tmp_path)  # a directory


def test_smoothing_needs_points(tmp_path: Path) -> None:
    path = _write(tmp_path, "0,0\n10,0\n20,1\n")
    with pytest.raises(CosimError, match="smoothing needs at least 4 points"):
        contour_from_csv(path, smoothing_mm=0.1)


# ------------------------------------------------------------------ pybullet body
@pytest.mark.parametrize("name", list(BUILTIN_CONTOURS))
def test_body_rays_match_exact_edge(name: str) -> None:
    wp = builtin(name)
    z = 0.2
    cid = pb.connect(pb.DIRECT)
    try:
        body = wp.build_body(cid, z)
        pb.setCollisionFilterGroupMask(body, -1, WORKPIECE_RAY_GROUP, 1, physicsClientId=cid)
        s = np.linspace(-0.1, wp.length + 0.1, 300)
        q = wp.point_at(s)
        n = wp.normal_at(s)
        start = q + 0.02 * n
        end = q - 0.02 * n
        res = pb.rayTestBatch(
            np.column_stack([start, np.full(len(s), z)]).tolist(),
            np.column_stack([end, np.full(len(s), z)]).tolist(),
            collisionFilterMask=WORKPIECE_RAY_GROUP,
            physicsClientId=cid,
        )
        assert all(r[0] == body for r in res)
        hit = np.array([r[3][:2] for r in res])
        assert_allclose(hit, q, atol=1e-6)
        assert_allclose(wp.ray_intersect(start, -n, 0.04), 0.02, atol=1e-12)
    finally:
        pb.disconnect(physicsClientId=cid)


@pytest.mark.parametrize("name", list(BUILTIN_CONTOURS))
def test_one_point_fast_path_equals_vectorised(name: str) -> None:
    wp = builtin(name)
    rng = np.random.default_rng(4)
    pts = wp.point_at(rng.uniform(-0.05, wp.length + 0.05, 300)) + rng.normal(0, 0.02, (300, 2))
    pts = np.vstack([pts, wp.junctions, wp.junctions + 1e-3])
    many = wp.query(pts)
    for k, p in enumerate(pts):
        one = wp.query(p)
        assert isinstance(one.distance, float) and isinstance(one.arc_length, float)
        assert one.distance == pytest.approx(many.distance[k], abs=1e-14)
        assert one.arc_length == pytest.approx(many.arc_length[k], abs=1e-14)
        assert_allclose(one.closest, many.closest[k], atol=1e-14)
        assert_allclose(one.normal, many.normal[k], atol=1e-12)
        assert_allclose(one.tangent, many.tangent[k], atol=1e-12)


@pytest.mark.parametrize("name", list(BUILTIN_CONTOURS))
def test_offset_path_has_no_repeated_points(name: str) -> None:
    # a repeated point at a junction halts a tool driven along the path for one sample
    wp = builtin(name)
    path = wp.offset_path(0.0092, spacing=1.4e-4)
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert steps.min() > 1e-6
    assert steps.max() < 1.5 * 1.4e-4


@pytest.mark.parametrize("name", [*BUILTIN_CONTOURS, "step-rounded"])
def test_the_compiled_one_point_query_equals_the_plain_float_one(name: str) -> None:
    """bullet_scene._native.edges.query_one against _query_one's plain floats, byte for byte
    (the sign of zero included), at points all round the edge: on it, at its junctions and arc
    ends, in the arcs' centres, on the lead-in and lead-out, and at NaN."""
    wp = make_workpiece("step", corner_radius=0.005) if name == "step-rounded" else builtin(name)
    assert wp.native
    rng = np.random.default_rng(9)
    pts = wp.point_at(rng.uniform(-0.05, wp.length + 0.05, 400)) + rng.normal(0, 0.02, (400, 2))
    arcs = [p.center for p in wp.pieces if hasattr(p, "center")]
    pts = np.vstack([pts, wp.point_at(np.linspace(-0.01, wp.length + 0.01, 50)), wp.junctions,
                     wp.junctions + 1e-3, *(np.atleast_2d(c) for c in arcs), [[math.nan, 0.0]]])
    for k, (x, y) in enumerate(pts.tolist()):
        got = wp._query_one(x, y)
        wp.native = False
        want = wp._query_one(x, y)
        wp.native = True
        assert _exact(got) == _exact(want), k


def _exact(q) -> list:
    """An edge query's fields as bytes and exact reprs (the sign of zero and NaN included)."""
    return [v.tobytes() if isinstance(v, np.ndarray) else repr(v) for v in q]


def test_the_compiled_one_point_query_rejects_a_bad_table() -> None:
    from bullet_scene._native.edges import query_one

    wp = builtin("step")
    table = wp._table
    q = wp._query_one(0.1, 0.0)
    assert query_one(table, 0.1, 0.0, math.hypot) == (q.distance, *q.closest, *q.normal,
                                                      q.arc_length)
    with pytest.raises(ValueError, match="table must be"):
        query_one(table[:, :15].copy(), 0.1, 0.0, math.hypot)
    with pytest.raises(ValueError, match="at least one piece"):
        query_one(table[:0], 0.1, 0.0, math.hypot)
    bad = table.copy()
    bad[1, 0] = 2.0
    with pytest.raises(ValueError, match="kind must be"):
        query_one(bad, 0.1, 0.0, math.hypot)
    with pytest.raises(TypeError, match="hypot"):
        query_one(table, 0.1, 0.0, None)
