"""The co-simulation's physical world: PUMA 560 + roller tool, a workpiece, contact and sensors.

:class:`Scene` owns one private pybullet DIRECT client (never the global one) and everything in
it (``connection_mode=pybullet.GUI`` opens the GUI window instead, to watch a run). The
co-simulation master uses it once per sample ``T``::

    with Scene("step", force_noise_std=0.2, seed=1) as scene:
        scene.reset(scene.start_position(s=0.0, gap=0.002))   # free space, sensor tared
        for k in range(n):
            f = scene.measured_force()          # (fx, fy) N, force of the workpiece on the tool
            ...                                 # controller FMU, normal/tangent from f
            offsets = scene.preview(n_hat, t_hat, spacing=v * T, n_points=5)
            scene.set_setpoint(xy)              # Cartesian tcp set-point (m, world)
            scene.advance_sample()              # T of physics: controller sub-steps + contact

Coordinate layout (world frame = the robot's DH frame 0)
--------------------------------------------------------
- The PUMA 560 base (DH frame 0, on the mounting surface; the shoulder is ``d1`` above it)
  is at the world origin; ``z`` up.
- The tool points straight down, its orientation fixed in the world; the tcp (roller centre)
  moves in the horizontal plane ``z = tcp_height`` (default: the height of
  :data:`bullet_scene.kinematics.WORK_TCP`, the arm's comfortable working point).
- The workpiece's local frame (edge starting at its origin heading ``+x``, material at ``+y``,
  see :mod:`bullet_scene.workpieces`) is placed with its origin at ``edge_origin`` (default
  ``(0.46, 0.10)`` m) and turned by ``edge_yaw`` (default -90°): the lead-in edge is the line
  ``x = 0.46`` m, travelled toward ``-y``; the material is on the far side (``x > 0.46``),
  the roller on the robot side, so the roller centre runs along ``x = 0.45`` m (the ``x`` of
  ``WORK_TCP``) from ``y = 0.10`` m toward ``y = -0.20`` m. Convex turns bend the edge away from
  the robot (``+x``). The workpiece is drawn as a block from the floor (``z = 0``) up to
  ``tcp_height + plate_height / 2``; a grey floor is drawn at ``z = 0`` (visual only).
- The measured force, the true contact force and the preview offsets are in the tool frame
  {T} of the paper, which is parallel to the world frame (approach 2): ``x, y`` world axes.

Sign conventions: forces are the force **the workpiece exerts on the tool** (pointing from
the edge toward the tool, ``K_t d n``); ``penetration`` is ``r - distance(roller centre, edge)``
(positive in contact, negative = the gap); preview offsets are positive where the edge ahead
comes toward the tool (see :mod:`bullet_scene.sensors`).

Per-sample cost is kept low: ids are cached, the sub-step loop only calls the controller's
``substep``, the contact's ``apply`` (one ``getLinkState``, a few float operations, one
``applyExternalForce``) and ``stepSimulation``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as _pybullet

from bullet_scene.arm_stiffness import contact_stiffness_for_total, static_compliance
from bullet_scene.contact import BulletContact, ContactState, EdgeContact
from bullet_scene.joint_servo import PhysicalArmController, native_setpoint
from bullet_scene.native_loop import CompiledLoop, native_contact_force, native_substeps
from bullet_scene.position_controller import CartesianPositionController
from bullet_scene.robot import Robot
from bullet_scene.scene_config import DEFAULT_EDGE_ORIGIN, DEFAULT_EDGE_YAW, SceneConfig
from bullet_scene.sensors import (
    WORKPIECE_RAY_GROUP,
    PreviewReading,
    PreviewSensor,
    WristForceSensor,
    exact_preview,
)
from bullet_scene.workpieces import EdgeQuery, Workpiece, make_workpiece
from controllers.errors import CosimError

__all__ = ["DEFAULT_EDGE_ORIGIN", "DEFAULT_EDGE_YAW", "Scene", "SceneConfig", "SubSteps"]


class SubSteps:
    """A scene's physics sub-steps: ``run(n)`` is ``n`` rounds of the arm controller's
    ``substep``, the contact's ``apply`` and pybullet's ``stepSimulation``, in one compiled call
    (:func:`bullet_scene.native_loop.native_substeps`) where the parts are the project's own,
    else in Python. A part of its own so that a timer can wrap the loop as a whole
    (``Scene(wrap_part=...)``, name ``"substeps"``) without unfusing it."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self._native: CompiledLoop | None = None  # the compiled loop of the current parts

    def run(self, n: int) -> None:
        """``n`` physics steps with the scene's current controller and contact."""
        scene = self.scene
        native = self._native  # the same loop in C, where the parts are our own
        if native is None or not native.fits(scene):
            native = self._native = native_substeps(scene)
        if native is not None:
            native(n)
            return
        substep = scene.controller.substep
        apply = scene.contact.apply
        step = scene.pb.stepSimulation
        cid = scene.client
        for _ in range(n):
            substep()
            apply()
            step(physicsClientId=cid)


class Scene:
    """A PUMA 560 with a roller on a wrist F/T sensor pressing a workpiece edge.

    Parameters
    ----------
    contour : str, pathlib.Path or Workpiece
        ``straight``, ``step``, ``step-concave``, ``curved``, ``curved-concave``, a CSV contour
        file (mm, see :func:`bullet_scene.workpieces.contour_from_csv`), or a workpiece in its
        local frame.
    config : SceneConfig, optional
        The scene's settings (see :class:`~bullet_scene.scene_config.SceneConfig`; default:
        all defaults).
    pybullet : module-like, optional
        The pybullet API every call of the scene and its parts goes through: the ``pybullet``
        module itself (the default), or an object with the same functions and constants that
        forwards to it (pybullet_utils' ``BulletClient`` pattern), e.g. to log or time the
        calls (:mod:`cosim.bench`). Its ``connect`` makes the scene's client; every part of
        the scene, the workpiece body and the arm's stiffness probe at set-up included, calls
        through it.
    wrap_part : callable, optional
        ``wrap_part(name, part) -> part``: called once the scene is built with its arm
        position controller (``"controller"``), its contact (``"contact"``) and then its
        sub-step runner (``"substeps"``, a :class:`SubSteps`: a sample's physics steps, the
        compiled loop where the parts are the project's own); the scene uses what it returns
        in their place, e.g. a decorator that times ``run`` (:mod:`cosim.bench.breakdown`). A
        returned decorator must forward every other attribute (reads and writes) to the part;
        a wrapped controller or contact runs the Python sub-step loop. Default: the parts
        themselves.
    **settings
        Settings to change in ``config`` (any :class:`SceneConfig` field, e.g.
        ``friction=0.2``), a shorthand for ``config.with_(...)``.
    """

    def __init__(
        self,
        contour: str | Path | Workpiece = "straight",
        config: SceneConfig | None = None,
        *,
        pybullet: Any = None,
        wrap_part: Callable[[str, Any], Any] | None = None,
        **settings: Any,
    ) -> None:
        cfg = (config or SceneConfig()).with_(**settings) if settings else (config or SceneConfig())
        #: the scene's settings (validated once, by SceneConfig)
        self.config: SceneConfig = cfg
        local = contour if isinstance(contour, Workpiece) else make_workpiece(
            contour, smoothing_mm=cfg.smoothing_mm
        )
        self.workpiece: Workpiece = local.transformed(cfg.edge_origin, cfg.edge_yaw)
        self.physics_dt = float(cfg.physics_dt)
        self.sample_time = float(cfg.sample_time)
        self.tcp_height = float(cfg.tcp_height)
        self.seed = int(cfg.seed)

        #: the pybullet API in use (the module unless one was passed)
        self.pb = pb = _pybullet if pybullet is None else pybullet
        self.client: int = pb.connect(cfg.connection_mode)
        if self.client < 0:
            mode = "GUI" if cfg.connection_mode == pb.GUI else "DIRECT"
            raise CosimError(f"pybullet.connect({mode}) failed")
        try:
            pb.setGravity(0.0, 0.0, -9.81, physicsClientId=self.client)
            self._add_arm(cfg)
            self._add_workpiece_body(cfg)
            self._add_contact_and_sensors(cfg)
        except Exception:
            pb.disconnect(physicsClientId=self.client)
            raise
        #: a sample's physics sub-steps (the ``"substeps"`` part of ``wrap_part``)
        self.substeps = SubSteps(self)
        if wrap_part is not None:
            self.controller = wrap_part("controller", self.controller)
            self.contact = wrap_part("contact", self.contact)
            self.substeps = wrap_part("substeps", self.substeps)
        self._substeps = self.controller.substeps_per_sample
        self._sample = 0
        self._noise = np.zeros(2)
        self._noise_model = None if cfg.force_noise is None else cfg.force_noise(self.force_sensor.rng)
        self._is_reset = False
        self._closed = False

    def _add_arm(self, cfg: SceneConfig) -> None:
        """The robot, its position controller (ideal or physical arm) and the roller's radius."""
        pb, cid = self.pb, self.client
        self.arm = cfg.arm
        self.robot = Robot(cid, arm=cfg.arm, pybullet=pb)
        self.controller: CartesianPositionController | PhysicalArmController
        if cfg.arm == "physical":
            self.controller = PhysicalArmController(
                self.robot, cfg.arm_params, T=self.sample_time, physics_dt=self.physics_dt)
        else:
            self.controller = CartesianPositionController(
                self.robot, T=self.sample_time, physics_dt=self.physics_dt, model=cfg.arm_model
            )
        self.controller.configure_physics()
        links = self.robot.link_index
        self._tcp_link = links["tcp"]
        self._roller_link = links["roller"]
        shape = pb.getCollisionShapeData(self.robot.body, self._roller_link,
                                         physicsClientId=cid)
        if not shape or shape[0][2] != pb.GEOM_SPHERE:
            raise CosimError("the robot's roller link must have one sphere collision shape")
        #: roller radius, m (from the URDF's sphere collision shape)
        self.roller_radius: float = float(shape[0][3][0])

    def _add_workpiece_body(self, cfg: SceneConfig) -> None:
        """The workpiece's body (the preview rays' target only: no collision with the robot)
        and the floor (visual only)."""
        pb, cid = self.pb, self.client
        self.workpiece_body = self.workpiece.build_body(
            cid, self.tcp_height, height=cfg.plate_height, visual_bottom=0.0, pybullet=pb
        )
        floor = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[1.2, 1.2, 0.002],
                                     rgbaColor=[0.82, 0.82, 0.80, 1.0], physicsClientId=cid)
        pb.createMultiBody(0.0, -1, floor, [0.2, 0.0, -0.002], physicsClientId=cid)
        pb.setCollisionFilterGroupMask(self.workpiece_body, -1, WORKPIECE_RAY_GROUP, 1,
                                       physicsClientId=cid)
        for link in range(-1, pb.getNumJoints(self.robot.body, physicsClientId=cid)):
            pb.setCollisionFilterPair(self.robot.body, self.workpiece_body, link, -1, 0,
                                      physicsClientId=cid)

    def _add_contact_and_sensors(self, cfg: SceneConfig) -> None:
        """The penalty contact (its stiffness in series with the arm's compliance gives
        ``K_t``), the wrist force sensor and the preview sensor, each with its seeded noise."""
        pb, cid = self.pb, self.client
        force_seq, preview_seq = np.random.SeedSequence(self.seed).spawn(2)
        #: total system stiffness K_t (contact and arm in series), N/m
        self.total_stiffness = float(cfg.stiffness)
        #: the arm's static compliance along the workpiece normal at its working pose, m/N
        self.arm_compliance = (
            0.0 if cfg.arm == "ideal" else static_compliance(self, cfg.arm_params))
        contact_k = contact_stiffness_for_total(cfg.stiffness, self.arm_compliance)
        self.contact_model = EdgeContact(
            self.workpiece, self.roller_radius, contact_k, cfg.damping, cfg.friction,
            roller_friction=cfg.roller_friction,
        )
        self.contact = BulletContact(
            self.contact_model, cid, self.robot.body, self._roller_link, self._tcp_link,
            pybullet=pb,
        )
        self.force_sensor = WristForceSensor(
            cid, self.robot.body, self.robot.joint_index["ft_sensor"],
            noise_std=cfg.force_noise_std, rng=np.random.default_rng(force_seq), pybullet=pb,
        )
        self.preview_sensor = PreviewSensor(
            cid, self.workpiece_body, self.tcp_height, half_length=cfg.preview_half_length,
            noise_std=cfg.preview_noise_std, rng=np.random.default_rng(preview_seq),
            pybullet=pb,
        )

    # ----------------------------------------------------------------- life cycle
    def __enter__(self) -> Scene:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if not self._closed:
            self.pb.disconnect(physicsClientId=self.client)
            self._closed = True

    # ----------------------------------------------------------------- set-up
    @property
    def stiffness(self) -> float:
        """The contact's own stiffness, N/m (``K_t`` for the ideal arm; see ``stiffness``)."""
        return self.contact_model.stiffness

    @property
    def sample_index(self) -> int:
        """Samples advanced since :meth:`reset`."""
        return self._sample

    @property
    def time(self) -> float:
        """Simulated time since :meth:`reset`, s (from the integer sample counter)."""
        return self._sample * self.sample_time

    def start_position(self, s: float = 0.0, gap: float = 0.002) -> np.ndarray:
        """A free-space tcp position ``(x, y)`` opposite arc length ``s``, ``gap`` clear of the edge.

        Parameters
        ----------
        s : float
            Arc length along the edge, m.
        gap : float
            Clearance between the roller surface and the edge, m (negative: pressed in).
        """
        wp = self.workpiece
        return wp.point_at(s) + (self.roller_radius + gap) * wp.normal_at(s)

    def reset(self, tcp_xy: Sequence[float], settle_samples: int = 3) -> None:
        """Put the arm at rest with the tcp at ``(x, y, tcp_height)`` and tare the wrist sensor.

        The arm settles for ``settle_samples`` samples with the contact force switched off, the
        sensor is tared (tool weight removed), then the contact is switched on and the sample
        counter and time restart at 0. Start in free space (see :meth:`start_position`) unless
        a sudden contact force is wanted.
        """
        xyz = self._xyz(tcp_xy)
        self.controller.reset(xyz)
        self.contact.enabled = False
        for _ in range(max(1, int(settle_samples))):
            self.controller.set_setpoint(xyz)
            self.substeps.run(self._substeps)
        self.force_sensor.tare()
        self.contact.enabled = True
        self._sample = 0
        self._noise = np.zeros(2)
        if self._noise_model is not None:
            self._reading = self._noise_model.reset(self.force_sensor.force_world()[:2])
        self._is_reset = True

    def _xyz(self, xy: Sequence[float]) -> np.ndarray:
        v = np.asarray(xy, dtype=float).reshape(-1).tolist()  # floats: no numpy reductions
        if len(v) not in (2, 3) or not all(map(math.isfinite, v)):
            raise CosimError(f"tcp position must be 2 finite numbers (x, y) in m, got {xy!r}")
        return np.array([v[0], v[1], self.tcp_height])

    # ----------------------------------------------------------------- stepping
    def set_setpoint(self, xy: Sequence[float]) -> None:
        """Cartesian tcp set-point ``(x, y)`` (m, world) for the coming sample."""
        if not self._is_reset:
            raise CosimError("Scene.reset() must be called before set_setpoint()")
        ctrl = self.controller
        # the physical arm's whole set-point path in one C call where the controller is exactly
        # ours (False: a case the Python path handles, its errors included)
        if (native_setpoint is not None and type(ctrl) is PhysicalArmController
                and "set_setpoint" not in ctrl.__dict__
                and native_setpoint(ctrl, xy, self.tcp_height)):
            return
        ctrl.set_setpoint(self._xyz(xy))

    def advance_sample(self) -> None:
        """Run one sample ``T`` of physics: controller sub-steps, contact force every sub-step."""
        if not self._is_reset:
            raise CosimError("Scene.reset() must be called before advance_sample()")
        self.substeps.run(self._substeps)
        self._sample += 1
        if self._noise_model is not None:
            self._reading = self._noise_model.step(self.force_sensor.force_xy())
        elif self.force_sensor.noise_std > 0:
            self._noise = self.force_sensor.rng.normal(0.0, self.force_sensor.noise_std, 2)

    # ----------------------------------------------------------------- measurements
    def measured_force(self) -> np.ndarray:
        """Wrist sensor reading ``(fx, fy)``, N: tared, tool frame (= world axes), with noise.

        The force the workpiece exerts on the tool (pointing from the edge to the tool). The
        noise sample is drawn once per :meth:`advance_sample`, so repeated calls agree.
        """
        if self._noise_model is not None:
            return self._reading
        return self.force_sensor.force_world()[:2] + self._noise

    def measured_force_noiseless(self) -> np.ndarray:
        """Wrist sensor reading ``(fx, fy, fz)``, N, tared, without noise."""
        return self.force_sensor.force_world()

    def tcp_position(self) -> np.ndarray:
        """tcp (roller centre) position ``(x, y, z)``, m, world."""
        st = self.pb.getLinkState(self.robot.body, self._tcp_link, computeForwardKinematics=1,
                             physicsClientId=self.client)
        return np.array(st[4])

    def tcp_velocity(self) -> np.ndarray:
        """tcp linear velocity ``(vx, vy, vz)``, m/s, world."""
        st = self.pb.getLinkState(self.robot.body, self._tcp_link, computeLinkVelocity=1,
                             computeForwardKinematics=1, physicsClientId=self.client)
        return np.array(st[6])

    def contact_state(self) -> ContactState:
        """The exact contact at the current tcp position and velocity."""
        p, v = self.tcp_state()
        return self.contact_model.evaluate(p[:2], v[:2])

    def tcp_state(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """tcp position ``(x, y, z)`` (m) and, where the contact law uses it, linear velocity
        ``(vx, vy, vz)`` (m/s, else zeros), world, from one pybullet read: what
        :meth:`true_force_at` takes (:meth:`tcp_position` and :meth:`tcp_velocity` read the
        same link state, each with a call of its own)."""
        if self.contact_model.uses_velocity:
            st = self.pb.getLinkState(self.robot.body, self._tcp_link, computeLinkVelocity=1,
                                      computeForwardKinematics=1, physicsClientId=self.client)
            return st[4], st[6]
        st = self.pb.getLinkState(self.robot.body, self._tcp_link, computeForwardKinematics=1,
                                  physicsClientId=self.client)
        return st[4], (0.0, 0.0, 0.0)

    def true_force(self) -> np.ndarray:
        """True contact force ``(fx, fy)`` on the tool at the current state, N (the force of
        :meth:`contact_state`, totalled the same way without building its contact records)."""
        return self.true_force_at(*self.tcp_state())

    def true_force_at(self, p: Sequence[float], v: Sequence[float]) -> np.ndarray:
        """:meth:`true_force` with the tcp state ``p`` (m), ``v`` (m/s) of :meth:`tcp_state`
        already read (the state must be the current one: the law may re-select its features)."""
        return np.array(self.true_force_xy_at(p, v))

    def true_force_xy_at(self, p: Sequence[float], v: Sequence[float]) -> tuple[float, float]:
        """:meth:`true_force_at` as two floats ``(fx, fy)``, N (no array: the truth probe's read
        of every sample)."""
        if self.contact.model is self.contact_model:  # the compiled law, where it is ours
            f = native_contact_force(self.contact, p[0], p[1], v[0], v[1])
            if f is not None:
                return f
        fx, fy = self.contact_model.force(p[:2], v[:2]).tolist()
        return fx, fy

    def edge(self) -> EdgeQuery:
        """Exact edge geometry at the tcp: distance, closest point, normal, tangent, s."""
        return self.workpiece.query(self.tcp_position()[:2])

    def penetration(self) -> float:
        """``r - distance(roller centre, edge)``, m: > 0 in contact, < 0 is the gap."""
        return self.roller_radius - float(self.edge().distance)

    def preview_reading(
        self, normal: Sequence[float], tangent: Sequence[float], spacing: float, n_points: int
    ) -> PreviewReading:
        """Full preview measurement from the current tcp (see :class:`PreviewSensor`)."""
        return self.preview_sensor.measure(
            self.tcp_position()[:2], normal, tangent, spacing, n_points
        )

    def preview(
        self, normal: Sequence[float], tangent: Sequence[float], spacing: float, n_points: int
    ) -> np.ndarray:
        """Preview offsets of the edge ahead, m, shape ``(n_points,)``.

        Parameters
        ----------
        normal, tangent : sequence of float
            Current unit normal (edge → tool) and tangent (travel direction), e.g. from the
            measured force.
        spacing : float
            Look-ahead spacing ``v T``, m.
        n_points : int
            Preview length ``Np``.
        """
        return self.preview_reading(normal, tangent, spacing, n_points).offsets

    def exact_preview(
        self, normal: Sequence[float], tangent: Sequence[float], spacing: float, n_points: int
    ) -> PreviewReading:
        """The preview measurement from the exact edge geometry (no noise)."""
        return exact_preview(self.workpiece, self.tcp_position()[:2], normal, tangent, spacing,
                             n_points, self.preview_sensor.half_length)

    # ----------------------------------------------------------------- picture
    def render(
        self,
        path: str | Path,
        width: int = 800,
        height: int = 600,
        target: Sequence[float] | None = None,
        distance: float = 1.6,
        yaw: float = 60.0,
        pitch: float = -25.0,
    ) -> Path:
        """Render the scene offscreen (``ER_TINY_RENDERER``) to a PNG file.

        Parameters
        ----------
        path : str or pathlib.Path
            Output PNG file (parent directories are created).
        width, height : int
            Image size, pixels.
        target : sequence of float, optional
            Camera target, m (default between the robot base and the tcp).
        distance, yaw, pitch : float
            Camera distance (m) and orientation (degrees), as in
            ``computeViewMatrixFromYawPitchRoll``.

        Returns
        -------
        pathlib.Path
        """
        from matplotlib import image as mpimg

        if not (16 <= width <= 4096 and 16 <= height <= 4096):
            raise CosimError(f"render size {width}x{height} out of range (16..4096)")
        cid = self.client
        if target is None:
            tcp = self.tcp_position()
            target = (0.6 * tcp[0], 0.6 * tcp[1], 0.35)
        view = self.pb.computeViewMatrixFromYawPitchRoll(
            list(target), distance, yaw, pitch, 0.0, 2, physicsClientId=cid
        )
        proj = self.pb.computeProjectionMatrixFOV(50.0, width / height, 0.02, 10.0,
                                             physicsClientId=cid)
        img = self.pb.getCameraImage(width, height, view, proj, renderer=self.pb.ER_TINY_RENDERER,
                                physicsClientId=cid)
        rgba = np.asarray(img[2], dtype=np.uint8).reshape(height, width, 4)
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        mpimg.imsave(out, rgba[..., :3])
        return out
