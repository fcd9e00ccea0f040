"""The per-sample paths after the controller answers (issue 16): each fast form is pinned, bit
for bit, to the form it replaced (a fast path must not change a table)."""

import itertools
import math

import numpy as np
import pytest

from bullet_scene.scene import Scene
from bullet_scene.workpieces import make_workpiece

#: the built-in edges and a placed polyline of many short segments (a user CSV's kind)
EDGES = ["straight", "step", "step-concave", "curved", "curved-concave"]


def _polyline():
    from bullet_scene.edges import Segment
    from bullet_scene.workpiece import Workpiece

    x = np.linspace(0.0, 0.2, 30)
    pts = np.stack([x, 0.008 * np.sin(x / 0.04)], -1)
    return Workpiece("poly", [Segment(a, b) for a, b in itertools.pairwise(pts)])


def _placed(name):
    wp = _polyline() if name == "poly" else make_workpiece(name)
    return wp.transformed((0.45, 0.08), 0.3)


def _numpy_features_near(wp, x, y, reach):
    """:meth:`Workpiece.features_near` as it was: every piece's distance by numpy."""
    near = wp.piece_distances(np.array([[x, y]]))[0] < reach
    out = [f for f, n in zip(wp._piece_features, near, strict=True) if n]
    out.extend(c for c in wp._corners if math.hypot(x - c.vx, y - c.vy) < reach)
    return out


@pytest.mark.parametrize("name", [*EDGES, "poly"])
def test_features_near_equals_the_numpy_selection(name):
    """At 2,000 points round the edge (up to 3 cm off, either side, past its ends) and the
    contact's reach, the plain-float selection is the numpy one; and at points placed exactly
    at the reach of a piece (the guard's case) too."""
    wp = _placed(name)
    rng = np.random.default_rng(5)
    reach = 0.005 + 2.0 * 0.005  # the contact's radius + 2 margins
    for _ in range(2000):
        s = rng.uniform(-0.02, wp.length + 0.02)
        p = wp.point_at(s) + rng.uniform(-0.03, 0.03) * wp.normal_at(s)
        x, y = float(p[0]), float(p[1])
        assert wp.features_near(x, y, reach) == _numpy_features_near(wp, x, y, reach)
    guarded = 0
    for s in rng.uniform(0.0, wp.length, 50):
        p = wp.point_at(s) + reach * wp.normal_at(s)  # at the reach of the piece under it
        x, y = float(p[0]), float(p[1])
        guarded += wp._near_pieces(x, y, reach) is None
        assert wp.features_near(x, y, reach) == _numpy_features_near(wp, x, y, reach)
    assert guarded > 0  # the fallback was taken


@pytest.mark.parametrize(("contour", "settings"), [
    ("step", {"roller_friction": 0.0019}), ("curved", {"damping": 30.0}), ("straight", {})])
def test_tcp_state_and_true_force_at_equal_the_separate_reads(contour, settings):
    """Pressed into the edge and moving along it: one link-state read gives the position and
    velocity of two reads, and the true force from it equals the force from them."""
    with Scene(contour, arm="physical", **settings) as scene:
        wp = scene.workpiece
        s0 = 0.08
        start = scene.start_position(s=s0, gap=0.001)
        scene.reset(start)
        for k in range(30):
            s = s0 + 0.0006 * k
            scene.set_setpoint(wp.point_at(s) + (scene.roller_radius - 0.002) * wp.normal_at(s))
            scene.advance_sample()
            p, v = scene.tcp_state()
            assert list(p) == scene.tcp_position().tolist()
            uses_v = scene.contact_model.uses_velocity
            assert list(v) == (scene.tcp_velocity().tolist() if uses_v else [0.0] * 3)
            pa = scene.tcp_position()
            va = scene.tcp_velocity() if uses_v else np.zeros(3)
            want = scene.contact_model.force(pa[:2], va[:2])
            got = scene.true_force_at(p, v)
            assert repr(got.tolist()) == repr(want.tolist())
            assert repr(scene.true_force().tolist()) == repr(want.tolist())
            state = scene.contact_state()  # the contact records from the same one read
            assert repr(state.force.tolist()) == repr(
                scene.contact_model.evaluate(pa[:2], va[:2]).force.tolist())
        assert np.hypot(*want) > 1.0  # in contact


def test_a_contour_of_many_pieces_keeps_the_vectorised_selection(monkeypatch):
    """Beyond a few dozen pieces the plain-float loop costs more than numpy's vectorised form
    (a 5,000-piece contour: ~11 ms against ~0.6 ms a re-selection): it is not taken there."""
    from bullet_scene.edges import Segment
    from bullet_scene.workpiece import Workpiece

    x = np.linspace(0.0, 0.3, 200)
    pts = np.stack([x, 0.003 * np.sin(x / 0.04)], -1)
    wp = Workpiece("many", [Segment(a, b) for a, b in itertools.pairwise(pts)])

    def refuse(*_a):
        raise AssertionError("the plain-float loop ran over 199 pieces")

    monkeypatch.setattr(wp, "_near_pieces", refuse)
    monkeypatch.setattr(wp, "_query_one", refuse)
    for px in (0.05, 0.15, 0.25):
        got = wp.features_near(px, 0.006, 0.012)
        assert got == _numpy_features_near(wp, px, 0.006, 0.012) and got
        wp.query(np.array([px, 0.006]))


def _csv_like(n, rng):
    """A placed polyline of n segments with the wiggles of a digitised contour."""
    from bullet_scene.edges import Segment
    from bullet_scene.workpiece import Workpiece

    x = np.linspace(0.0, 0.3, n + 1)
    y = 0.004 * np.sin(x / 0.03) + 0.002 * np.sin(x / 0.011) + rng.normal(0.0, 2e-5, n + 1)
    pts = np.stack([x, y], -1)
    return Workpiece("csv", [Segment(a, b) for a, b in itertools.pairwise(pts)]).transformed(
        (0.4, 0.05), 0.7)


@pytest.mark.parametrize("n", [33, 200, 2000])
def test_the_pruned_one_point_query_equals_the_whole_one(n, monkeypatch):
    """A long polyline's one-point query looks at the pieces its bounding boxes leave (a
    5,000-point contour: ~0.6 ms a query over every piece): the answer is the whole query's,
    byte for byte, at points near the edge, far from it, beyond its ends and on it."""
    rng = np.random.default_rng(n)
    wp = _csv_like(n, rng)
    assert wp._prune is not None
    pieces = np.array([[0.4, 0.05]]) + rng.uniform(-0.05, 0.35, (300, 2))
    on_edge = wp.point_at(rng.uniform(0.0, wp.length, 100))
    for pt in [*pieces, *on_edge, *(on_edge + rng.normal(0.0, 0.01, on_edge.shape))]:
        pruned = wp.query(pt)
        with monkeypatch.context() as m:
            m.setattr(wp, "_prune", None)  # every piece, as before
            whole = wp.query(pt)
        for k, v in whole._asdict().items():
            assert np.asarray(getattr(pruned, k)).tobytes() == np.asarray(v).tobytes(), (k, pt)
    assert len(wp._candidates(0.55, 0.12)) < n / 4  # and it does prune


def test_edges_with_arcs_or_few_pieces_are_not_pruned():
    assert make_workpiece("curved")._prune is None  # arcs: numpy's transcendental loops
    assert make_workpiece("step")._prune is None  # few pieces: the plain-float loop
