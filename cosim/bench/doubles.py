"""Public test doubles: a world without physics and a preview estimator that costs nothing.

They let the master be timed (and tested) alone: :func:`cosim.master.run_loop` over
:class:`NullWorld` runs every phase with the real FMU and nothing else.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from cosim.config import RunConfig

__all__ = ["NullEstimator", "NullWorld"]


class NullWorld:
    """A world without physics for the master-only benchmark: constant contact, straight edge.

    The force is f_d along the edge normal, the tcp stays put and the preview sensor sees the
    straight edge (precomputed points), so the master's loop runs every phase with the FMU
    and costs nothing else.
    """

    def __init__(self, config: RunConfig) -> None:
        from bullet_scene.scene import DEFAULT_EDGE_ORIGIN, DEFAULT_EDGE_YAW
        from bullet_scene.tool_geometry import ROLLER_RADIUS
        from bullet_scene.workpieces import make_workpiece

        self.T = config.T
        self.workpiece = make_workpiece(config.contour).transformed(DEFAULT_EDGE_ORIGIN,
                                                                    DEFAULT_EDGE_YAW)
        self.contour = self.workpiece
        self.roller_radius = ROLLER_RADIUS
        s0 = config.start_s
        n = self.workpiece.normal_at(s0)
        self._tcp = self.workpiece.point_at(s0) + n * (self.roller_radius - config.f_d / config.Kt)
        self._force = config.f_d * n
        self._edge = self.workpiece.point_at(s0)
        self._hits: np.ndarray | None = None

    def reset(self, tcp_xy: np.ndarray) -> None:
        """Nothing to reset."""

    def set_setpoint(self, xy: Sequence[float]) -> None:
        """Ignored: the tool does not move."""

    def advance_sample(self) -> None:
        """No physics."""

    def measured_force(self) -> np.ndarray:
        """f_d along the edge normal, N."""
        return self._force

    def true_force(self) -> np.ndarray:
        """The same as the measured force, N."""
        return self._force

    def tcp_xy(self) -> np.ndarray:
        """The tcp, pressed in by f_d / Kt, m."""
        return self._tcp

    def preview(self, origin: np.ndarray, normal: np.ndarray, tangent: np.ndarray,
                spacing: float, Np: int) -> np.ndarray:
        """The straight edge's points ahead (computed once), m."""
        if self._hits is None or len(self._hits) != Np + 1:
            i = np.arange(Np + 1)[:, None]
            self._hits = self._edge[None, :] + i * spacing * tangent[None, :]
        return self._hits

    def close(self) -> None:
        """Nothing to close."""


class NullEstimator:
    """Preview estimation that costs nothing (zero previews): it is preview sensing, not master.

    A factory with :class:`cosim.preview_estimator.PreviewEstimator`'s signature (pass the
    class as ``run_loop(..., preview_estimator=NullEstimator)``).
    """

    def __init__(self, radius: float, Kt: float, **_: Any) -> None:
        self._zeros: np.ndarray | None = None

    def update(self, tcp: np.ndarray, t_hat: np.ndarray, spacing: float, hits: np.ndarray,
               fallback_contact: np.ndarray) -> np.ndarray:
        """Zeros, one per preview point."""
        if self._zeros is None or len(self._zeros) != len(hits) - 1:
            self._zeros = np.zeros(len(hits) - 1)
        return self._zeros
