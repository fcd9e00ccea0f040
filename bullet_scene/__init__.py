"""The pybullet world: PUMA 560, roller tool on a wrist F/T sensor, workpieces, sensors."""

from __future__ import annotations

from pathlib import Path

__all__ = ["urdf_path"]


def urdf_path() -> Path:
    """Path of the generated PUMA 560 + roller-tool URDF (regenerated if missing or stale).

    See :func:`bullet_scene.urdf.urdf_path`.
    """
    from bullet_scene.urdf import urdf_path as _urdf_path

    return _urdf_path()
