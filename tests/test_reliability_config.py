"""Issue 10 item 5: the scene's settings as one validated SceneConfig, one owner of T, one
preview argument order."""

import numpy as np
import pytest

from bullet_scene.arm_model import EQ17, DiscreteTF
from bullet_scene.scene_config import SceneConfig
from controllers.errors import CosimError
from controllers.paper import PAPER_ARM
from cosim.config import RunConfig


def test_scene_config_validates_once_and_types_the_arm():
    with pytest.raises(CosimError, match="friction"):
        SceneConfig(friction=-0.1)
    with pytest.raises(CosimError, match="unknown scene setting"):
        SceneConfig().with_(frobnicate=1)
    cfg = SceneConfig(arm_model=EQ17.to_mapping())
    assert isinstance(cfg.arm_model, DiscreteTF)
    assert np.allclose(cfg.arm_model.poles, EQ17.poles)
    assert isinstance(SceneConfig(arm_model=PAPER_ARM).arm_model, DiscreteTF)


def test_bullet_world_hands_the_scene_one_config():
    from cosim.bullet_world import BulletWorld

    run = RunConfig(contour="straight", friction=0.1, noise_model="white", noise=0.3, seed=4)
    world = BulletWorld(run, PAPER_ARM)
    try:
        cfg = world.scene.config
        assert (cfg.friction, cfg.force_noise_std, cfg.seed, cfg.sample_time) == (0.1, 0.3, 4, run.T)
        assert cfg.arm_model.num == PAPER_ARM.num and cfg.arm_model.den == PAPER_ARM.den
        # the preview: (origin, normal, tangent, spacing, Np), and the origin given is used
        tcp = world.tcp_xy().copy()
        n, t = np.array([-1.0, 0.0]), np.array([0.0, -1.0])
        a = world.preview(tcp, n, t, 0.002, 3)
        b = world.preview(tcp + 0.01 * t, n, t, 0.002, 3)
        assert np.allclose(b[0], a[0] + 0.01 * t, atol=1e-9)
    finally:
        world.close()


def test_a_master_period_other_than_the_designs_is_refused():
    from cosim.runner import execute

    with pytest.raises(CosimError, match=r"T = 0\.01 s"):
        execute(RunConfig(world="model", contour="step", T=0.010))
