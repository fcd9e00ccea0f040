"""Roller–workpiece contact: an exact penalty contact computed from the workpiece's edge geometry.

Why not pybullet's own contact
------------------------------
pybullet applies its contact stiffness per contact point, counts seams between primitives twice,
keeps stale points on hulls and spikes at triangle edges of concave meshes (see
``design-notes.md``), so the stiffness the force loop sees would not be the paper's ``K_t``
along the whole path. Here the force is computed from the exact edge geometry of
:class:`bullet_scene.workpieces.Workpiece` and applied with ``applyExternalForce`` to the
roller link before every physics step; pybullet's collision between robot and workpiece is
switched off (the workpiece body is only a visual and a target for the preview rays).

The model
---------
The roller is a disc of radius ``r`` in the horizontal plane through its centre ``p``. The edge is
split into *features*: the open interiors of its segments and arcs, and its convex corners
(concave corners have none: a disc cannot touch a concave corner point alone). The features'
regions of influence (points whose perpendicular foot lies inside a segment/arc, or inside a
convex corner's normal cone) partition the free side along a convex or smooth edge, so exactly
one feature is active there: no double counting at seams or convex corners. A feature ``i`` with
signed distance ``δ_i`` to ``p`` is in contact when its penetration ``d_i = r - δ_i`` lies in
``(0, 2r)``; its force on the roller is

    F_i = (K_t d_i + c ḋ_i)⁺ n_i  -  μ (K_t d_i + c ḋ_i)⁺ v_t / max(|v_t|, v_slip),

with ``n_i`` the feature's outward normal (edge → roller centre), ``ḋ_i = -v·n_i`` from the
roller velocity ``v``, ``v_t = v - (v·n_i) n_i`` the roller centre's velocity along the edge,
``(·)⁺ = max(·, 0)`` (the penalty never pulls), ``c`` the damping (default 0) and ``μ`` the
tangential coefficient (default 0: an ideal roller), regularised linearly below ``v_slip``.
``μ`` is either a sliding Coulomb coefficient (``friction``: a tool that slides) or the
roller's rolling coefficient (``roller_friction``: rolling resistance plus the bearing's
friction moment referred to the rim, :mod:`bullet_scene.roller_friction`, published value
0.0019); a roller either rolls or slides, so at most one of them is set. Along a straight edge
or an arc the normal force is therefore exactly ``K_t d``.

At a concave corner two faces touch the roller at once and each contributes its own
``K_t d_i n_i`` (the ideal two-face force). Contacts whose normals differ by less than
``merge_angle`` (default 15°) are one physical contact — e.g. the faces of a finely sampled
smoothed contour at a slightly concave vertex — and only the deepest of them counts, so a
smooth contour given as a dense polyline still has stiffness ``K_t``, not a multiple of it.

Per-step cost is kept low: the features within ``r + 2 m`` of a reference point (``m`` =
``cache_margin``) are selected with numpy once, and the per-step evaluation loops over these few
candidates in plain Python until the roller has moved more than ``m`` from the reference point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bullet_scene.plain_sum import plain_sum
from bullet_scene.workpiece import Feature, Workpiece
from controllers.paper import PAPER_KT

__all__ = ["KT_PAPER", "BulletContact", "Contact", "ContactState", "EdgeContact"]

#: The paper's total contact stiffness K_t = 13.85 N/mm, in N/m.
KT_PAPER: float = PAPER_KT


@dataclass(frozen=True)
class Contact:
    """One active contact between roller and edge.

    Attributes
    ----------
    penetration : float
        ``d = r - δ`` (m), > 0.
    normal : tuple of float
        Outward unit normal (edge → roller centre), world ``(x, y)``.
    point : tuple of float
        Contact point on the roller surface, ``p - r n`` (m).
    force : tuple of float
        Force of the workpiece on the roller, ``(x, y)`` (N).
    """

    penetration: float
    normal: tuple[float, float]
    point: tuple[float, float]
    force: tuple[float, float]


@dataclass(frozen=True)
class ContactState:
    """Total contact of the roller at one instant.

    Attributes
    ----------
    force : numpy.ndarray
        Total force of the workpiece on the roller, ``(x, y)`` (N); zero in free space.
    contacts : tuple of Contact
        The active contacts (empty in free space, two at a concave corner).
    penetration : float
        Largest penetration of the active contacts (m), 0 in free space.
    """

    force: np.ndarray
    contacts: tuple[Contact, ...]
    penetration: float


class EdgeContact:
    """Penalty contact of a roller disc with a workpiece edge (no pybullet needed).

    Parameters
    ----------
    workpiece : Workpiece
        The edge, in the coordinates the roller position is given in.
    roller_radius : float
        Roller radius ``r`` (m).
    stiffness : float
        Contact stiffness ``K_t`` (N/m); default the paper's 13.85 N/mm.
    damping : float
        Contact damping ``c`` (N s/m) on the penetration rate; default 0 (the paper models the
        contact as a pure stiffness).
    friction : float
        Sliding Coulomb friction coefficient ``μ`` along the tangent; default 0.
    slip_speed : float
        Tangential speed below which the tangential force is regularised linearly (m/s).
    merge_angle_deg : float
        Contacts with normals closer than this are merged (deepest kept), degrees.
    cache_margin : float
        Distance the roller may move before the candidate features are re-selected (m).
    roller_friction : float
        The rolling roller's tangential/normal force ratio ``c = c_rr + 0.5 μ_b d / r``
        (:class:`bullet_scene.roller_friction.RollerFriction`; the published value
        :data:`bullet_scene.roller_friction.PUBLISHED` gives 0.0019); default 0 (ideal roller).
    """

    def __init__(
        self,
        workpiece: Workpiece,
        roller_radius: float,
        stiffness: float = KT_PAPER,
        damping: float = 0.0,
        friction: float = 0.0,
        slip_speed: float = 1e-3,
        merge_angle_deg: float = 15.0,
        cache_margin: float = 5e-3,
        roller_friction: float = 0.0,
    ) -> None:
        if not roller_radius > 0:
            raise ValueError("roller_radius must be positive")
        if not stiffness > 0 or damping < 0 or friction < 0 or not slip_speed > 0:
            raise ValueError("stiffness > 0, damping >= 0, friction >= 0, slip_speed > 0")
        if not (math.isfinite(roller_friction) and roller_friction >= 0):
            raise ValueError(f"roller_friction must be finite and >= 0, got {roller_friction!r}")
        if friction > 0 and roller_friction > 0:
            raise ValueError("a roller either rolls (roller_friction) or slides (friction): set one")
        self.workpiece = workpiece
        self.radius = float(roller_radius)
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        self.friction = float(friction)
        self.roller_friction = float(roller_friction)
        #: coefficient of the regularised tangential force: the sliding or the rolling one
        self.tangential_coefficient = self.friction + self.roller_friction
        self.slip_speed = float(slip_speed)
        self.cos_merge = math.cos(math.radians(merge_angle_deg))
        self.margin = float(cache_margin)
        self._ref: tuple[float, float] | None = None
        self._cand: list[Feature] = []

    @property
    def uses_velocity(self) -> bool:
        """Whether the force depends on the roller velocity (damping or friction set)."""
        return self.damping > 0 or self.tangential_coefficient > 0

    # ----------------------------------------------------------------- features
    def _select(self, x: float, y: float) -> None:
        """Re-select the candidate features near ``(x, y)``."""
        self._cand = self.workpiece.features_near(x, y, self.radius + 2.0 * self.margin)
        self._ref = (x, y)

    # ----------------------------------------------------------------- evaluation
    def _raw(self, x: float, y: float) -> list[tuple[float, float, float]]:
        """Active contacts ``(d, nx, ny)`` at roller centre ``(x, y)``, deepest first, merged."""
        ref = self._ref
        if ref is None or math.hypot(x - ref[0], y - ref[1]) > self.margin:
            self._select(x, y)
        r = self.radius
        found: list[tuple[float, float, float]] = []
        for f in self._cand:
            hit = f.interior(x, y)
            if hit is None:
                continue
            d = r - hit[0]
            if 0.0 < d < 2.0 * r:
                found.append((d, hit[1], hit[2]))
        if len(found) > 1:
            found.sort(reverse=True)
            kept: list[tuple[float, float, float]] = []
            for c in found:
                if all(c[1] * k[1] + c[2] * k[2] < self.cos_merge for k in kept):
                    kept.append(c)
            found = kept
        return found

    def forces(
        self, x: float, y: float, vx: float = 0.0, vy: float = 0.0
    ) -> list[tuple[float, float, float, float, float]]:
        """Per-contact forces at roller centre ``(x, y)`` moving with ``(vx, vy)``.

        Returns
        -------
        list of tuple
            ``(fx, fy, d, nx, ny)`` per active contact: force on the roller (N), penetration
            (m), outward normal. Fast path used every physics step.
        """
        k, c, mu = self.stiffness, self.damping, self.tangential_coefficient
        if c == 0.0 and mu == 0.0:
            # the pure stiffness (the default): fn = k d > 0 for every raw contact (d > 0)
            return [(k * d * nx, k * d * ny, d, nx, ny) for d, nx, ny in self._raw(x, y)]
        out = []
        for d, nx, ny in self._raw(x, y):
            vn = vx * nx + vy * ny
            fn = k * d - c * vn
            if fn <= 0.0:
                continue
            fx, fy = fn * nx, fn * ny
            if mu > 0.0:
                tx, ty = vx - vn * nx, vy - vn * ny
                scale = mu * fn / max(math.hypot(tx, ty), self.slip_speed)
                fx -= scale * tx
                fy -= scale * ty
            out.append((fx, fy, d, nx, ny))
        return out

    def evaluate(self, xy, velocity=(0.0, 0.0)) -> ContactState:
        """Contact state at roller centre ``xy`` (m) moving with ``velocity`` (m/s).

        Parameters
        ----------
        xy : sequence of float
            Roller centre ``(x, y)`` (m).
        velocity : sequence of float
            Roller centre velocity ``(vx, vy)`` (m/s); used only for damping and friction.
        """
        x, y = float(xy[0]), float(xy[1])
        res = self.forces(x, y, float(velocity[0]), float(velocity[1]))
        r = self.radius
        contacts = tuple(
            Contact(d, (nx, ny), (x - r * nx, y - r * ny), (fx, fy)) for fx, fy, d, nx, ny in res
        )
        # the start 0.0: no contact totals to float zeros (an int 0 would write '0' in the tables)
        total = np.array([plain_sum((c.force[0] for c in contacts), 0.0),
                          plain_sum((c.force[1] for c in contacts), 0.0)])
        pen = max((c.penetration for c in contacts), default=0.0)
        return ContactState(total, contacts, pen)

    def force(self, xy, velocity=(0.0, 0.0)) -> np.ndarray:
        """Total force of the workpiece on the roller at ``xy``, ``(x, y)`` in N.

        The sum of :meth:`forces` in contact order (what :meth:`evaluate` totals), without
        building the per-contact records.
        """
        res = self.forces(float(xy[0]), float(xy[1]), float(velocity[0]), float(velocity[1]))
        return np.array([plain_sum((c[0] for c in res), 0.0), plain_sum((c[1] for c in res), 0.0)])


class BulletContact:
    """Applies an :class:`EdgeContact` to a pybullet body before every physics step.

    Parameters
    ----------
    model : EdgeContact
        The contact law (workpiece in world coordinates).
    client : int
        pybullet physics client id.
    body : int
        Body id of the robot (or test body) carrying the roller.
    roller_link : int
        Link index the force is applied to.
    centre_link : int
        Link whose URDF frame origin is the roller centre (the ``tcp`` link; may equal
        ``roller_link`` if its frame is at the centre).
    pybullet : module-like, optional
        The pybullet API the calls go through (default the ``pybullet`` module; see
        :class:`bullet_scene.robot.Robot`).

    Notes
    -----
    Call :meth:`apply` right before every ``stepSimulation``: pybullet clears external forces
    after each step. The force is evaluated from the state at the start of the step (explicit
    penalty coupling; stable for ``K_t`` = 13.85 N/mm at 1 ms by a wide margin).
    """

    def __init__(
        self, model: EdgeContact, client: int, body: int, roller_link: int, centre_link: int,
        pybullet: Any = None,
    ) -> None:
        if pybullet is None:
            import pybullet
        self._pb = pybullet
        self.model = model
        self.client = client
        self.body = body
        self.roller_link = roller_link
        self.centre_link = centre_link
        self.enabled = True
        #: per-contact forces applied in the last :meth:`apply` ``(fx, fy, d, nx, ny)``
        self.last: list[tuple[float, float, float, float, float]] = []

    def centre(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Current roller centre position (m) and velocity (m/s), world frame."""
        st = self._pb.getLinkState(
            self.body,
            self.centre_link,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=self.client,
        )
        return st[4], st[6]

    def apply(self) -> None:
        """Evaluate the contact at the current state and apply it for the next step."""
        if not self.enabled:
            self.last = []
            return
        pb = self._pb
        model = self.model
        uses_velocity = model.damping > 0 or model.tangential_coefficient > 0  # uses_velocity, inlined
        # positional (bodyUniqueId, linkIndex, computeLinkVelocity, computeForwardKinematics,
        # physicsClientId): this runs before every physics step, and keywords cost ~0.7 us
        st = pb.getLinkState(self.body, self.centre_link, 1 if uses_velocity else 0, 1, self.client)
        x, y, z = st[4]
        if uses_velocity:
            vx, vy = st[6][0], st[6][1]
        else:
            vx = vy = 0.0
        res = model.forces(x, y, vx, vy)
        if res:
            r = model.radius
            for fx, fy, _d, nx, ny in res:
                pb.applyExternalForce(
                    self.body,
                    self.roller_link,
                    (fx, fy, 0.0),
                    (x - r * nx, y - r * ny, z),
                    pb.WORLD_FRAME,
                    physicsClientId=self.client,
                )
        self.last = res
