"""Geometry and masses of the roller tool, in one place.

The tool is mounted on the PUMA 560 flange, along DH axis ``z6`` (which points out of the
flange), in this order::

    link_6 (DH frame 6, wrist centre)
      --[ft_sensor, fixed, at the flange]--> sensor   (6-axis wrist F/T sensor body)
      --[shaft_joint, fixed]-->               shaft    (rigid shaft)
      --[roller_joint, fixed]-->              roller   (roller bearing; sphere collision)
      --[tcp_joint, fixed]-->                 tcp      (massless frame at the roller centre)

All offsets are along ``z6``. The ``tcp`` frame sits at the roller centre and is turned by
``Rx(pi)`` from ``link_6``, so that with the tool pointing straight down (``z6 = -z_world``,
``x6 = x_world``) the tcp frame's axes are the world axes: the tool frame {T} of the paper
(approach 2: tool orientation fixed in the world) then has the world's x, y axes, and the roller
moves in a horizontal plane. Values are typical of a small wrist sensor (ATI Gamma class) and a
light roller on a steel shaft; they are nominal, not measurements of the paper's tool.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "FLANGE_OFFSET",
    "ROLLER_MASS",
    "ROLLER_RADIUS",
    "ROLLER_WIDTH",
    "SENSOR_MASS",
    "SENSOR_RADIUS",
    "SENSOR_THICKNESS",
    "SHAFT_LENGTH",
    "SHAFT_MASS",
    "SHAFT_RADIUS",
    "TCP_OFFSET",
    "TOOL_DOWN_R06",
    "tcp_in_link6",
]

#: Wrist centre (DH frame 6 origin) to the tool-mounting face of the flange, along z6, m.
FLANGE_OFFSET: float = 0.05625
#: Wrist F/T sensor: thickness along z6 (m), radius (m), mass (kg).
SENSOR_THICKNESS: float = 0.0333
SENSOR_RADIUS: float = 0.038
SENSOR_MASS: float = 0.255
#: Shaft from the sensor's tool face to the roller's top face: length (m), radius (m), mass (kg).
SHAFT_LENGTH: float = 0.150
SHAFT_RADIUS: float = 0.006
SHAFT_MASS: float = 0.133
#: Roller bearing (a cylinder about z6): radius (m), width along its axis (m), mass (kg).
ROLLER_RADIUS: float = 0.010
ROLLER_WIDTH: float = 0.012
ROLLER_MASS: float = 0.030

#: Wrist centre to tcp (roller centre) along z6, m.
TCP_OFFSET: float = FLANGE_OFFSET + SENSOR_THICKNESS + SHAFT_LENGTH + ROLLER_WIDTH / 2

#: Orientation of DH frame 6 in the world when the tool points straight down: ``Rx(pi)``
#: (x6 = x_world, y6 = -y_world, z6 = -z_world). The tcp frame is then world-aligned.
TOOL_DOWN_R06: np.ndarray = np.diag([1.0, -1.0, -1.0])
TOOL_DOWN_R06.setflags(write=False)


def tcp_in_link6() -> np.ndarray:
    """Homogeneous transform of the tcp frame in DH frame 6 (``link_6``).

    Returns
    -------
    numpy.ndarray
        4x4 transform ``Tz(TCP_OFFSET) Rx(pi)``.
    """
    t = np.eye(4)
    t[:3, :3] = np.diag([1.0, -1.0, -1.0])
    t[2, 3] = TCP_OFFSET
    return t
