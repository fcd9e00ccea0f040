"""The preview sensor's fan and the preview estimator's update in one C call
(bullet_scene._native.preview.sense_preview, PreviewEstimator.update_fan) are pinned equal, bit
for bit, to the two calls they replace (PreviewSensor.measure, then PreviewEstimator.update),
compiled and pure Python, with the same rayTestBatch calls and noise draws (issue 16: a fast
path must not change a table); the robot side uses it only where the world's preview is its
own."""

import math

import numpy as np
import pytest
from _blas_forms import needs_form
from bullet_scene._native.preview import sense_preview
from test_native_rays import BODY, FakeRays

import cosim.preview_estimator as pe
from bullet_scene.sensors import PreviewSensor
from cosim.config import RunConfig
from cosim.preview_estimator import PreviewEstimator

#: every test here runs the fused path, which the estimator takes only with its compiled sort
pytestmark = needs_form(pe._ALONG, "the preview estimator's keys along the tangent")

R, KT = 0.01, 13850.0


def _trio(noise_std: float, preview_noise: float):
    """(sensor, estimator) three times: fused, compiled two-step, pure Python two-step."""
    fakes = [FakeRays() for _ in range(3)]
    sensors = [PreviewSensor(0, BODY, 0.07, half_length=0.15, noise_std=noise_std,
                             rng=np.random.default_rng(2), pybullet=f) for f in fakes]
    ests = [PreviewEstimator(R, KT, max_trail=60, noise=preview_noise, native=native)
            for native in (True, True, False)]
    sensors[2].native = False
    assert ests[0].fan_ready and sensors[0].fan() is not None
    assert not ests[2].fan_ready and sensors[2].fan() is None
    return sensors, ests, fakes


@pytest.mark.parametrize(("noise_std", "preview_noise"), [(0.0, 0.0), (1e-4, 1e-4)])
def test_the_fused_update_equals_measure_then_update(noise_std, preview_noise):
    """400 samples of a tool moving along and across the fake edge (the trail filling past
    its 60 points, rays missing and hitting a foreign body, the normal turning, spacing 0 at
    times, Np 1 to 8): the same previewed errors byte for byte, the same trail, the same
    rayTestBatch calls, the same foreign-hit count and noise draws."""
    (sa, sb, sc), (ea, eb, ec), fakes = _trio(noise_std, preview_noise)
    rng = np.random.default_rng(11)
    x = -0.01
    for k in range(400):
        spacing = 0.0 if k % 37 < 3 else float(rng.uniform(0.0, 4e-4))
        x += spacing
        ang = math.pi / 2 - math.atan(0.3) + rng.normal(0.0, 0.05)
        nx, ny = math.cos(ang), math.sin(ang)
        px, py = x, 0.3 * x + R + rng.normal(0.0, 2e-4)
        Np = int(rng.integers(1, 9))
        fx, fy = px - 0.009 * nx, py - 0.009 * ny
        got = [ea.update_fan(sa, px, py, nx, ny, spacing, Np, fx, fy)]
        tcp, t_hat = np.array([px, py]), np.array([-ny, nx])
        for s, e in ((sb, eb), (sc, ec)):
            hits = s.measure(tcp, np.array([nx, ny]), t_hat, spacing, Np).hits
            got.append(e.update(tcp, t_hat, spacing, hits, np.array([fx, fy])).tolist())
        if k == 200:  # the sensor's compiled fan switched off: update_fan measures, updates
            sa.native = sb.native = False
        assert all(isinstance(v, float) for v in got[0]) and len(got[0]) == Np
        assert np.array(got[0]).tobytes() == np.array(got[1]).tobytes(), k
        assert np.array(got[0]).tobytes() == np.array(got[2]).tobytes(), k
        trails = [e._buf[e._lo:e._hi].tobytes() for e in (ea, eb, ec)]
        assert trails[0] == trails[1] == trails[2], k
    assert ea._hi - ea._lo == 60  # the trail filled and moved back to the buffer's front
    assert fakes[0].calls == fakes[1].calls == fakes[2].calls
    assert sa.foreign_hits == sb.foreign_hits == sc.foreign_hits > 0
    assert sa.rng.random() == sb.rng.random() == sc.rng.random()


def test_the_fused_update_hands_an_undecided_edge_to_the_numpy_path(monkeypatch):
    """More edge points than the compiled sort was probed for: the C call returns the edge
    and the numpy path computes the errors, as update does."""
    (sa, sb, _), (ea, eb, _), _ = _trio(0.0, 0.0)
    monkeypatch.setattr(pe, "_ALONG_MAX_ROWS", 1)
    ea._fan_state = None
    for k in range(20):
        px, py = 1e-4 * k, 0.3e-4 * k + R
        n = (math.cos(1.28), math.sin(1.28))
        got = ea.update_fan(sa, px, py, *n, 1e-4, 4, px, py - R)
        want = eb.update(np.array([px, py]), np.array([-n[1], n[0]]), 1e-4,
                         sb.measure(np.array([px, py]), n, (-n[1], n[0]), 1e-4, 4).hits,
                         np.array([px, py - R])).tolist()
        assert np.array(got).tobytes() == np.array(want).tobytes(), k


def test_sense_preview_error_handling():
    (sa, _, _), (ea, _, _), _fakes = _trio(0.0, 0.0)
    ea.update_fan(sa, 0.0, R, 0.0, 1.0, 1e-4, 3, 0.0, 0.0)
    state, fan = ea._fan_state, sa.fan()
    REACH_EXT = pe._reach(R, 3, 1e-4), pe._extension(R, 3, 1e-4)  # the estimator's, Np = 3
    with pytest.raises(ValueError, match="unit vectors"):
        ea.update_fan(sa, 0.0, R, 0.0, 1.1, 1e-4, 3, 0.0, 0.0)
    with pytest.raises(ValueError, match="spacing >= 0"):
        ea.update_fan(sa, 0.0, R, 0.0, 1.0, -1e-4, 3, 0.0, 0.0)
    with pytest.raises(ValueError, match="inconsistent"):
        sense_preview(fan, state, 5, 2, 0.0, R, 0.0, 1.0, 1e-4, 3, 0.0, 0.0, *REACH_EXT)  # hi < lo
    with pytest.raises(ValueError, match="inconsistent"):  # the edge array too small
        sense_preview(fan, (*state[:2], np.empty((4, 2)), *state[3:]), 0, 0, 0.0, R, 0.0,
                      1.0, 1e-4, 3, 0.0, 0.0, *REACH_EXT)
    with pytest.raises(ValueError, match="buf must be"):
        sense_preview(fan, (np.empty((3, 2)), *state[1:]), 0, 0, 0.0, R, 0.0, 1.0, 1e-4, 3,
                      0.0, 0.0, *REACH_EXT)
    with pytest.raises(ValueError, match="Np >= 1"):
        sense_preview(fan, state, 0, 0, 0.0, R, 0.0, 1.0, 1e-4, 0, 0.0, 0.0, *REACH_EXT)
    with pytest.raises(ValueError, match="noise must be"):  # a noise source of the wrong size
        sense_preview((*fan[:6], lambda m, s, n: np.zeros(n - 1), 1.0), state, 0, 0, 0.0, R,
                      0.0, 1.0, 1e-4, 3, 0.0, 0.0, *REACH_EXT)

    def broken(s, e, **kw):
        raise RuntimeError("ray test failed")

    with pytest.raises(RuntimeError, match="ray test failed"):
        sense_preview((broken, *fan[1:]), state, 0, 0, 0.0, R, 0.0, 1.0, 1e-4, 3, 0.0, 0.0, *REACH_EXT)


def test_the_robot_side_fuses_only_the_worlds_own_preview():
    from controllers.paper import PAPER_ARM
    from cosim.bench.timers import Timed, Timers
    from cosim.bullet_world import BulletWorld
    from cosim.robot_side import RobotSide

    config = RunConfig(contour="straight", duration=0.05)
    world = BulletWorld(config, PAPER_ARM)
    try:
        assert isinstance(RobotSide(config, world)._fan, PreviewSensor)
        timed = Timed(world, Timers(), {"preview": "preview_sensing"})
        assert RobotSide(config, timed)._fan is None  # a timed preview is called, not fused
        world.scene.preview_sensor.native = False
        assert RobotSide(config, world)._fan is None
    finally:
        world.close()
