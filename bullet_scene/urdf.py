"""Generate the PUMA 560 + roller-tool URDF from the DH and inertial tables.

The URDF is an output of this module, never edited by hand: :func:`urdf_text` renders it
from :mod:`bullet_scene.puma560_data` and :mod:`bullet_scene.tool_geometry`, and
:func:`urdf_path` (re-exported as ``bullet_scene.urdf_path``) writes it to a cache file,
rewriting the file whenever it is missing or differs from what the generator produces now.

Frames
------
URDF puts a joint's fixed offset *before* its rotation, standard DH puts it *after*
(``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``). The generator therefore gives
joint ``joint_i`` the fixed offset ``Tz(d_{i-1}) Tx(a_{i-1}) Rx(alpha_{i-1})`` of the
previous DH link and the axis ``z``:

- ``base_link``'s frame is DH frame 0; ``joint_1``'s origin is the identity.
- ``link_i``'s URDF frame is DH frame ``i-1`` turned by ``theta_i`` about ``z_{i-1}``; DH frame
  ``i`` is ``link_i * Tz(d_i) Tx(a_i) Rx(alpha_i)``. For ``link_6`` this offset is the identity
  (``d6 = a6 = alpha6 = 0``), so ``link_6``'s frame *is* DH frame 6, at the wrist centre.
- Joint angles are exactly the standard DH joint variables (no offsets, same signs, same zero
  pose); the URDF joint limits are the real arm's (:data:`~bullet_scene.puma560_data.QLIM`).

Each link's inertial block is the tabulated centre of mass and inertia, moved from DH frame
``i`` into the URDF link frame (load with ``pybullet.URDF_USE_INERTIA_FROM_FILE``, which
:class:`bullet_scene.robot.Robot` does; otherwise pybullet recomputes inertias from collision
shapes). The table is used as published, except where pybullet cannot take it: pybullet
replaces an inertia tensor that violates the triangle inequality (each principal moment at most
the sum of the other two) by zero, and wants positive masses. So :func:`physical_inertia`
floors each moment at :data:`MIN_INERTIA` and raises the smallest moment by the deficit where
an inequality fails, and link 1's tabulated mass 0 becomes :data:`LINK1_MASS`. This touches:

- link 1 (tabulated ``m = 0``, ``diag(0, 0.35, 0)``): mass 1 kg at its centre of mass, which lies
  on joint 1's axis, and ``Ixx`` raised to 0.3499. Link 1 only turns about its ``y`` axis (joint
  1's axis), so neither changes the arm's motion; ``Izz`` (zero) becomes :data:`MIN_INERTIA`.
- link 3 (``diag(0.066, 0.086, 0.0125)``, ``Ixx + Izz < Iyy``): ``Izz`` raised to 0.020 kg m^2
  (the forearm's moment about its own long axis; +0.0075 kg m^2).

Two arms (:data:`ARMS`): ``"ideal"`` is the table above; ``"physical"`` adds to each link
``i`` the reflected rotor inertia ``G_i^2 Jm_i`` of its joint's motor (Corke's data,
:data:`~bullet_scene.puma560_data.MOTORS`) about the joint axis, because pybullet has no
joint armature (``changeDynamics(armature=...)`` is refused). A rotor is a body of its own
that spins at ``G qd_i``; putting ``G^2 Jm`` on link ``i`` gives exactly the reflected
inertia on the joint's own motion, and two approximations: (1) the term is seen as
``G^2 Jm (qd_{i-1} + qd_i)^2`` where an earlier parallel joint moves link ``i`` too (joints 2
and 3 are parallel: joint 3's rotor adds ``G_3^2 Jm_3`` = 0.58 kg m^2 to joint 2's inertia and
couples the two; a real rotor adds only ``Jm G`` there); (2) pybullet zeroes an inertia tensor
that breaks the triangle inequality, so the deficit is put on the smallest transverse moment
(:func:`physical_inertia`), where a real rotor's transverse inertia is only ``~Jm / 2``. Both
are measured in the tests and docs/physics.md (the joint-space mass matrix against
``M_links + diag(G^2 Jm)``).

Collision shapes: only the roller has one (a sphere of the roller radius at the tcp), so
contact (the other helper's penalty force on ``roller``) has a single point and rays of the
preview sensor cannot hit the arm. Arm links carry simple visual cylinders only.

Tool (from :mod:`bullet_scene.tool_geometry`): ``link_6 -[ft_sensor]-> sensor -[shaft_joint]->
shaft -[roller_joint]-> roller -[tcp_joint]-> tcp``, all fixed joints. ``ft_sensor`` is the
6-axis wrist force/torque sensor (enable it with ``pybullet.enableJointForceTorqueSensor``);
its joint frame has the axes of DH frame 6 and sits on the flange face.
"""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

import numpy as np

from bullet_scene import tool_geometry as tg
from bullet_scene.plain_sum import plain_sum
from bullet_scene.puma560_data import DH, LINKS, MOTORS, QLIM
from fileio import write_text_atomic

__all__ = [
    "ARMS",
    "JOINT_NAMES",
    "LINK1_MASS",
    "MIN_INERTIA",
    "SERVO_MAX_TORQUE",
    "SERVO_MAX_VELOCITY",
    "URDF_FILENAME",
    "physical_inertia",
    "rotor_on_link",
    "urdf_path",
    "urdf_text",
]

JOINT_NAMES: tuple[str, ...] = tuple(f"joint_{i}" for i in range(1, 7))
URDF_FILENAME = "puma560_roller.urdf"
#: The arms the generator renders: the URDF file name of each.
ARMS: dict[str, str] = {"ideal": URDF_FILENAME, "physical": "puma560_roller_physical.urdf"}

#: Mass given to a link tabulated with mass 0 (link 1), kg; see the module docstring.
LINK1_MASS: float = 1.0
#: Value given to a principal moment of inertia that is tabulated as 0, kg m^2.
MIN_INERTIA: float = 1e-4
#: Torque authority of each joint's position servo, N m (written as the URDF ``effort``).
#: Not the real arm's motor limits: the simulated servo is deliberately stiff, so that the
#: Cartesian dynamics come from the controller's shaping filter and contact forces of tens
#: of newtons barely deflect the arm.
SERVO_MAX_TORQUE: tuple[float, ...] = (2000.0, 2000.0, 1000.0, 200.0, 200.0, 200.0)
#: Joint speed limit written to the URDF, rad/s (informative; pybullet does not enforce it).
SERVO_MAX_VELOCITY: float = 5.0

_BASE_MASS = 50.0  # kg, nominal pedestal (the base is fixed)
_TINY_MASS = 1e-3  # kg, for the tcp marker link (pybullet wants positive masses)
_TINY_INERTIA = 1e-8  # kg m^2


def _fmt(v: float) -> str:
    return repr(float(v)) if v != 0 else "0"


def _vec(v) -> str:
    return " ".join(_fmt(x) for x in v)


def _origin(parent: ET.Element, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(xyz), rpy=_vec(rpy))


def _inertial(link: ET.Element, mass: float, xyz, rpy, inertia) -> None:
    """``inertia`` in the toolbox order (Ixx, Iyy, Izz, Ixy, Iyz, Ixz)."""
    ixx, iyy, izz, ixy, iyz, ixz = inertia
    el = ET.SubElement(link, "inertial")
    _origin(el, xyz, rpy)
    ET.SubElement(el, "mass", value=_fmt(mass))
    ET.SubElement(
        el, "inertia", ixx=_fmt(ixx), ixy=_fmt(ixy), ixz=_fmt(ixz), iyy=_fmt(iyy),
        iyz=_fmt(iyz), izz=_fmt(izz),
    )


def _cylinder(link: ET.Element, radius: float, length: float, xyz, rpy, colour: str) -> None:
    """Add a visual cylinder (along the local z of ``rpy``) to ``link``."""
    el = ET.SubElement(link, "visual")
    _origin(el, xyz, rpy)
    geom = ET.SubElement(el, "geometry")
    ET.SubElement(geom, "cylinder", radius=_fmt(radius), length=_fmt(length))
    ET.SubElement(el, "material", name=colour)


def _solid_cylinder_inertia(m: float, r: float, h: float) -> tuple[float, ...]:
    ixx = m * (3 * r * r + h * h) / 12.0
    return (ixx, ixx, m * r * r / 2.0, 0.0, 0.0, 0.0)


def _fixed_joint(robot: ET.Element, name: str, parent: str, child: str, xyz, rpy=(0, 0, 0)):
    j = ET.SubElement(robot, "joint", name=name, type="fixed")
    _origin(j, xyz, rpy)
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=child)


def physical_inertia(inertia: tuple[float, ...]) -> tuple[float, ...]:
    """Make tabulated principal moments acceptable to pybullet (see the module docstring).

    Parameters
    ----------
    inertia : tuple of float
        ``(Ixx, Iyy, Izz, Ixy, Iyz, Ixz)`` with zero products of inertia.

    Returns
    -------
    tuple of float
        The same, with zero moments replaced by :data:`MIN_INERTIA` and the triangle
        inequality restored (with a 1e-6 relative margin) by raising the smallest moment.
    """
    if any(inertia[3:]):
        raise ValueError("products of inertia are not supported")
    m = [float(v) if v > 0 else MIN_INERTIA for v in inertia[:3]]
    for _ in range(3):
        k = int(np.argmax(m))
        deficit = m[k] - (plain_sum(m) - m[k])
        if deficit <= 0:
            break
        others = [i for i in range(3) if i != k]
        j = min(others, key=lambda i: m[i])
        m[j] += deficit + 1e-6 * m[k]  # margin: pybullet's test is strict in floating point
    return (*m, 0.0, 0.0, 0.0)


#: Principal axis (0 x, 1 y, 2 z of DH frame ``i``) that takes each link's triangle-inequality
#: deficit once the rotor inertia is on it: the transverse axis whose direction at the working
#: pose (tool down, :data:`bullet_scene.kinematics.Q_WORK`) is most nearly horizontal, so that
#: the added transverse inertia stays out of joint 1's motion (measured: see the tests).
_DEFICIT_AXIS: tuple[int, ...] = (0, 0, 0, 2, 0, 0)


def rotor_on_link(i: int, inertia: tuple[float, ...]) -> tuple[float, ...]:
    """Link ``i``'s tabulated moments (0-based) with the reflected rotor inertia ``G^2 Jm`` added
    about the joint axis, and the triangle inequality restored (see the module docstring).

    The inertial frame is DH frame ``i``, i.e. the URDF link frame turned by ``alpha_i`` about
    x, so the joint axis (link z) is DH ``z`` for ``alpha = 0`` and DH ``y`` for
    ``alpha = +-pi/2`` (every PUMA link is one of the two). The deficit, with the 1e-6
    relative margin of :func:`physical_inertia`, goes on :data:`_DEFICIT_AXIS`.
    """
    alpha = DH[i][2]
    axis = 2 if abs(np.sin(alpha)) < 1e-12 else 1
    m = [float(v) if v > 0 else MIN_INERTIA for v in inertia[:3]]
    m[axis] += MOTORS[i].G ** 2 * MOTORS[i].Jm
    deficit = m[axis] - (plain_sum(m) - m[axis])
    if deficit > 0:
        m[_DEFICIT_AXIS[i]] += deficit + 1e-6 * m[axis]
    return (*m, *inertia[3:])


def _build(arm: str = "ideal") -> ET.Element:
    """The URDF tree of ``arm``: materials, the base, the six PUMA links, the tool."""
    robot = ET.Element("robot", name="puma560_roller")
    robot.append(ET.Comment(
        " GENERATED by bullet_scene/urdf.py from bullet_scene/puma560_data.py and "
        "bullet_scene/tool_geometry.py; do not edit. "
    ))
    for name, rgba in (("grey", "0.6 0.6 0.62 1"), ("dark", "0.2 0.2 0.22 1"),
                       ("orange", "0.9 0.5 0.1 1"), ("steel", "0.75 0.75 0.8 1")):
        mat = ET.SubElement(robot, "material", name=name)
        ET.SubElement(mat, "color", rgba=rgba)

    base = ET.SubElement(robot, "link", name="base_link")
    d1 = DH[0][0]
    _inertial(base, _BASE_MASS, (0, 0, 0), (0, 0, 0), (1.0, 1.0, 1.0, 0.0, 0.0, 0.0))
    _cylinder(base, 0.09, d1 - 0.1, (0, 0, (d1 - 0.1) / 2), (0, 0, 0), "dark")
    _add_arm_links(robot, arm)
    _add_tool(robot)
    return robot


def _add_arm_links(robot: ET.Element, arm: str) -> None:
    """The six revolute joints and links from the DH table, each link in its DH frame's pose."""
    parent = "base_link"
    prev_offset = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # joint origin: DH offset of link i-1
    for i, ((d, a, alpha), data, (lo, hi)) in enumerate(zip(DH, LINKS, QLIM, strict=True)):
        name = f"link_{i + 1}"
        joint = ET.SubElement(robot, "joint", name=JOINT_NAMES[i], type="revolute")
        _origin(joint, *prev_offset)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=name)
        ET.SubElement(joint, "axis", xyz="0 0 1")
        ET.SubElement(joint, "limit", lower=_fmt(lo), upper=_fmt(hi),
                      effort=_fmt(SERVO_MAX_TORQUE[i]), velocity=_fmt(SERVO_MAX_VELOCITY))
        ET.SubElement(joint, "dynamics", damping="0", friction="0")

        link = ET.SubElement(robot, "link", name=name)
        # DH frame i in this link's URDF frame: Trans(a, 0, d) Rx(alpha)
        rx = np.array([[1, 0, 0], [0, np.cos(alpha), -np.sin(alpha)],
                       [0, np.sin(alpha), np.cos(alpha)]])
        com = np.array([a, 0.0, d]) + rx @ np.asarray(data.com)
        mass, inertia = data.mass, data.inertia
        if mass == 0:
            mass = LINK1_MASS
        if arm == "physical":
            inertia = rotor_on_link(i, inertia)
        inertia = physical_inertia(inertia)
        _inertial(link, mass, com, (alpha, 0.0, 0.0), inertia)
        # visuals: the joint housing along z, then the d offset (along z), then a (along x)
        _cylinder(link, 0.07 if i < 3 else 0.04, 0.14 if i < 3 else 0.08, (0, 0, 0),
                  (0, 0, 0), "grey")
        if d != 0:
            _cylinder(link, 0.05 if i < 3 else 0.035, abs(d), (0, 0, d / 2), (0, 0, 0), "grey")
        if a != 0:
            _cylinder(link, 0.05, abs(a), (a / 2, 0, d), (0, np.pi / 2, 0), "grey")
        prev_offset = ((a, 0.0, d), (alpha, 0.0, 0.0))
        parent = name
    assert prev_offset == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), "link_6 must be DH frame 6"


def _add_tool(robot: ET.Element) -> None:
    """The tool along z6: wrist F/T sensor, shaft, roller (one sphere collision shape), tcp."""
    _fixed_joint(robot, "ft_sensor", "link_6", "sensor", (0, 0, tg.FLANGE_OFFSET))
    sensor = ET.SubElement(robot, "link", name="sensor")
    h = tg.SENSOR_THICKNESS
    _inertial(sensor, tg.SENSOR_MASS, (0, 0, h / 2), (0, 0, 0),
              _solid_cylinder_inertia(tg.SENSOR_MASS, tg.SENSOR_RADIUS, h))
    _cylinder(sensor, tg.SENSOR_RADIUS, h, (0, 0, h / 2), (0, 0, 0), "dark")

    _fixed_joint(robot, "shaft_joint", "sensor", "shaft", (0, 0, h))
    shaft = ET.SubElement(robot, "link", name="shaft")
    ls = tg.SHAFT_LENGTH
    _inertial(shaft, tg.SHAFT_MASS, (0, 0, ls / 2), (0, 0, 0),
              _solid_cylinder_inertia(tg.SHAFT_MASS, tg.SHAFT_RADIUS, ls))
    _cylinder(shaft, tg.SHAFT_RADIUS, ls, (0, 0, ls / 2), (0, 0, 0), "steel")

    _fixed_joint(robot, "roller_joint", "shaft", "roller", (0, 0, ls + tg.ROLLER_WIDTH / 2))
    roller = ET.SubElement(robot, "link", name="roller")
    _inertial(roller, tg.ROLLER_MASS, (0, 0, 0), (0, 0, 0),
              _solid_cylinder_inertia(tg.ROLLER_MASS, tg.ROLLER_RADIUS, tg.ROLLER_WIDTH))
    _cylinder(roller, tg.ROLLER_RADIUS, tg.ROLLER_WIDTH, (0, 0, 0), (0, 0, 0), "orange")
    col = ET.SubElement(roller, "collision")
    _origin(col)
    ET.SubElement(ET.SubElement(col, "geometry"), "sphere", radius=_fmt(tg.ROLLER_RADIUS))

    _fixed_joint(robot, "tcp_joint", "roller", "tcp", (0, 0, 0), (np.pi, 0, 0))
    tcp = ET.SubElement(robot, "link", name="tcp")
    _inertial(tcp, _TINY_MASS, (0, 0, 0), (0, 0, 0),
              (_TINY_INERTIA, _TINY_INERTIA, _TINY_INERTIA, 0.0, 0.0, 0.0))


def _check_arm(arm: str) -> str:
    if arm not in ARMS:
        raise ValueError(f"unknown arm {arm!r}: use one of {', '.join(ARMS)}")
    return arm


@lru_cache(maxsize=2)
def urdf_text(arm: str = "ideal") -> str:
    """The URDF document (str) of ``arm`` (see :data:`ARMS`), rendered from the tables."""
    root = _build(_check_arm(arm))
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _cache_dirs() -> list[Path]:
    dirs = []
    env = os.environ.get("COSIM_URDF_DIR")
    if env:
        dirs.append(Path(env))
    dirs.append(Path(__file__).resolve().parent / ".cosim-cache")  # git-ignored
    dirs.append(Path(tempfile.gettempdir()) / f"contour-cosim-{os.getuid()}")
    return dirs


def urdf_path(arm: str = "ideal") -> Path:
    """Path of the generated URDF of ``arm``, (re)written if missing or stale.

    The file lives in ``$COSIM_URDF_DIR`` if set, else in ``bullet_scene/.cosim-cache/``
    (git-ignored), else (read-only install) in a per-user temporary directory. It is written
    atomically (:func:`fileio.write_text_atomic`), so concurrent processes are safe.

    Returns
    -------
    pathlib.Path
        The URDF file; its content equals :func:`urdf_text`.
    """
    text = urdf_text(arm)
    last_error: OSError | None = None
    for d in _cache_dirs():
        path = d / ARMS[arm]
        try:
            if path.is_file() and path.read_text() == text:
                return path
            return write_text_atomic(path, text)
        except OSError as exc:
            last_error = exc
    raise OSError(f"cannot write the URDF to any cache directory: {last_error}")
