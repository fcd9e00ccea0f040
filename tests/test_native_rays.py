"""The preview sensor's fan and hit processing in C (bullet_scene._native.rays) are pinned equal,
bit for bit, to the Python path they replace (issue 16: a fast path must not change a table),
with the same rayTestBatch calls, and their error handling. A stand-in pybullet answers the
rays from a known edge (hits, misses, a foreign body), so no physics runs."""

import math

import numpy as np
import pytest
from bullet_scene._native.rays import preview_rays

from bullet_scene.sensors import WORKPIECE_RAY_GROUP, PreviewSensor

BODY = 3


class FakeRays:
    """rayTestBatch against the edge y = 0.3 x (x < 0.02) or 0.006 (beyond), at most 0.2 m
    off; every 7th ray hits body 9 (foreign), every 11th nothing. Logs its calls."""

    def __init__(self) -> None:
        self.calls: list = []
        self.k = 0

    def rayTestBatch(self, starts, ends, **kw):
        self.calls.append((starts, ends, kw))
        out = []
        for s, e in zip(starts, ends, strict=True):
            self.k += 1
            dx, dy = e[0] - s[0], e[1] - s[1]
            frac = min(max((0.3 * s[0] - s[1]) / (dy - 0.3 * dx + 1e-300), 0.0), 1.0)
            body = -1 if self.k % 11 == 0 else (9 if self.k % 7 == 0 else BODY)
            out.append((body, -1, frac if body >= 0 else 1.0, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)))
        return tuple(out)


def _pair(noise_std: float):
    fakes = [FakeRays(), FakeRays()]
    sensors = [PreviewSensor(0, BODY, 0.07, half_length=0.15, noise_std=noise_std,
                             rng=np.random.default_rng(2), pybullet=f) for f in fakes]
    assert sensors[0].native  # built
    sensors[1].native = False
    return sensors, fakes


@pytest.mark.parametrize("noise_std", [0.0, 1e-4])
def test_the_compiled_measure_equals_the_python_measure(noise_std):
    """300 frames (positions, normals, spacings 0 to 2 mm, Np 0 to 12): the same hit points,
    offsets and edge under the tool byte for byte (NaN rows for misses), the same foreign-hit
    count, the same rayTestBatch arguments, the same noise draws."""
    (a, b), (fa, fb) = _pair(noise_std)
    rng = np.random.default_rng(7)
    for k in range(300):
        ang = rng.uniform(-math.pi, math.pi)
        n = (math.cos(ang), math.sin(ang))
        t = (-n[1], n[0])
        p = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.02, 0.02), 0.07])
        spacing = float(rng.choice([0.0, rng.uniform(0.0, 2e-3)]))
        Np = int(rng.integers(0, 13))
        ra, rb = a.measure(p, n, t, spacing, Np), b.measure(p, n, t, spacing, Np)
        assert ra.hits.tobytes() == rb.hits.tobytes(), k
        assert ra.offsets.tobytes() == rb.offsets.tobytes(), k
        assert ra.hits.shape == (Np + 1, 2) and ra.offsets.shape == (Np,)
        assert math.isnan(ra.edge_now) == math.isnan(rb.edge_now)
        assert math.isnan(ra.edge_now) or ra.edge_now == rb.edge_now
    assert fa.calls == fb.calls
    assert a.foreign_hits == b.foreign_hits > 0
    assert a.rng.random() == b.rng.random()


def _call(ray_test, noise=None, hits=None, offsets=None, Np=3):
    hits = np.empty((Np + 1, 2)) if hits is None else hits
    offsets = np.empty(Np) if offsets is None else offsets
    return preview_rays(ray_test, 0.0, 0.01, 0.0, 1.0, 1.0, 0.0, 1e-3, Np, 0.15, 0.07,
                        WORKPIECE_RAY_GROUP, 0, BODY, noise, hits, offsets)


def test_preview_rays_error_handling():
    fake = FakeRays()
    e0, foreign = _call(fake.rayTestBatch)
    assert fake.calls[0][2] == {"numThreads": 1, "collisionFilterMask": WORKPIECE_RAY_GROUP,
                                "physicsClientId": 0}
    assert isinstance(e0, float) and foreign == 0
    with pytest.raises(ValueError, match="hits must be"):
        _call(fake.rayTestBatch, hits=np.empty((3, 2)))
    with pytest.raises(ValueError, match="offsets must be"):
        _call(fake.rayTestBatch, offsets=np.empty(3, dtype=np.float32))
    with pytest.raises(ValueError, match="noise must hold"):
        _call(fake.rayTestBatch, noise=[0.0, 0.0])
    with pytest.raises(TypeError):
        _call(fake.rayTestBatch, noise=[0.0, "x", 0.0, 0.0])
    with pytest.raises(ValueError, match="3 results for 4 rays"):
        _call(lambda s, e, **kw: fake.rayTestBatch(s, e, **kw)[:3])
    with pytest.raises(ValueError, match="fewer than 3 fields"):
        _call(lambda s, e, **kw: [(BODY, -1)] * 4)

    def broken(s, e, **kw):
        raise RuntimeError("ray test failed")

    with pytest.raises(RuntimeError, match="ray test failed"):
        _call(broken)
    with pytest.raises(ValueError, match="n_points"):
        preview_rays(fake.rayTestBatch, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, -1, 0.15, 0.07,
                     WORKPIECE_RAY_GROUP, 0, BODY, None, np.empty((0, 2)), np.empty(0))
