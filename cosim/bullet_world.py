"""The pybullet PUMA 560 scene as a co-simulation world (adapter to :class:`cosim.world.World`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pybullet as pb

from bullet_scene.scene import Scene
from bullet_scene.scene_config import SceneConfig
from bullet_scene.sensors import PreviewSensor
from bullet_scene.workpieces import make_workpiece
from controllers.plant import ArmModel
from cosim.config import RunConfig
from cosim.runner import force_noise_for

__all__ = ["BulletWorld", "scene_config"]


def scene_config(config: RunConfig, arm: ArmModel, gui: bool = False) -> SceneConfig:
    """The scene settings of a run (the one place a RunConfig becomes a SceneConfig)."""
    return SceneConfig(physics_dt=config.physics_dt, sample_time=config.T, stiffness=config.Kt,
                       friction=config.friction, roller_friction=config.roller_friction,
                       force_noise_std=config.white_noise, preview_noise_std=config.preview_noise,
                       seed=config.seed, arm_model=arm, smoothing_mm=config.smoothing_mm,
                       arm=config.arm, arm_params=config.arm_params,
                       force_noise=force_noise_for(config),
                       connection_mode=pb.GUI if gui else pb.DIRECT)


class BulletWorld:
    """:class:`bullet_scene.scene.Scene` seen through the master's per-sample interface.

    ``pybullet``: the pybullet API the scene calls through (default the module), and
    ``wrap_part``: a wrapper of the scene's arm controller and contact (default none), both
    the scene's hooks (see :class:`~bullet_scene.scene.Scene`); ``gui`` opens the pybullet GUI
    window.
    """

    def __init__(self, config: RunConfig, arm: ArmModel, gui: bool = False,
                 pybullet: Any = None, wrap_part: Callable[[str, Any], Any] | None = None) -> None:
        shaped = config.corner_radius != 0.0 or config.smoothing_mm is not None
        contour = make_workpiece(config.contour, config.smoothing_mm,
                                 corner_radius=config.corner_radius) if shaped else config.contour
        self.scene = Scene(contour, scene_config(config, arm, gui), pybullet=pybullet,
                           wrap_part=wrap_part)
        self.T = config.T
        self._gui = None
        if gui:
            from cosim.gui import GuiView

            self._gui = GuiView(self.scene.client, config.T)
        self.workpiece = self.scene.workpiece
        self.contour = self.workpiece  # placed exactly as planned
        self.roller_radius = self.scene.roller_radius
        # the tcp state of the current sample (position, velocity), read once from pybullet:
        # the master asks for the tcp twice and the truth probe for the force at it
        self._tcp: np.ndarray | None = None
        self._state: tuple | None = None

    def reset(self, tcp_xy: np.ndarray) -> None:
        self._tcp = self._state = None
        self.scene.reset(tcp_xy)

    def set_setpoint(self, xy: Sequence[float]) -> None:
        self.scene.set_setpoint(xy)

    def advance_sample(self) -> None:
        self._tcp = self._state = None
        self.scene.advance_sample()
        if self._gui is not None:
            self._gui.frame(self.scene.tcp_position(), self.scene.measured_force())

    def _tcp_now(self) -> np.ndarray:
        if self._tcp is None:
            self._state = self.scene.tcp_state()
            self._tcp = np.array(self._state[0])
        return self._tcp

    def measured_force(self) -> np.ndarray:
        return self.scene.measured_force()

    def true_force(self) -> np.ndarray:
        """The ground truth (:class:`cosim.world.GroundTruth`): the scene's exact contact force."""
        return np.array(self.true_force_xy())

    def true_force_xy(self) -> tuple[float, float]:
        """:meth:`true_force` as two floats ``(fx, fy)``, N (what the truth probe reads)."""
        if self._state is None:
            self._tcp_now()
        return self.scene.true_force_xy_at(*self._state)  # type: ignore[misc]

    def tcp_xy(self) -> np.ndarray:
        return self._tcp_now()[:2]

    def preview(self, origin: np.ndarray, normal: np.ndarray, tangent: np.ndarray,
                spacing: float, Np: int) -> np.ndarray:
        return self.scene.preview_sensor.measure(origin, normal, tangent, spacing, Np).hits

    def preview_fan(self, preview: Callable[..., np.ndarray]) -> PreviewSensor | None:
        """The preview sensor, for a robot side that casts its fan and estimates from the hits
        in one compiled call (:meth:`~bullet_scene.sensors.PreviewSensor.fan`) instead of
        calling ``preview``, the world's :meth:`preview` as it would call it; None where it
        must call ``preview``: one that is not this world's own (a timed or replaced one), a
        world that is not exactly this class, or a sensor without the compiled fan."""
        if type(self) is not BulletWorld or preview != self.preview:
            return None
        sensor = self.scene.preview_sensor
        return sensor if sensor.fan() is not None else None

    def close(self) -> None:
        self.scene.close()
