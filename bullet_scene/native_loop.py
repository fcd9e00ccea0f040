"""A sample's physics sub-steps in one C call (issue 16): servo, contact law, ``stepSimulation``.

:meth:`bullet_scene.scene.SubSteps.run` runs, per physics step, the arm controller's
``substep``, the contact's ``apply`` and pybullet's ``stepSimulation`` — 28 times a sample,
each step coming back to Python three times. :func:`native_substeps` gives the same loop in C
(:mod:`bullet_scene._native.substeps`, built by ``pip install`` with the servo): the physical
arm's torque law (the same as :mod:`bullet_scene._native.servo`), the edge contact law of
:class:`bullet_scene.contact.EdgeContact` (its ``_raw`` and ``forces``, the features'
``interior``) and the pybullet calls, each with the same arguments through the same pybullet
object (a recording proxy logs the same calls). Every floating-point operation is the Python
path's in its order, so runs are byte-identical (``tests/test_native_loop.py`` pins it).

It is used only where the parts are exactly the project's own classes (a wrapped or replaced
controller or contact, e.g. the bench's timers, runs the Python loop); the ideal arm's
controller keeps its Python ``substep``, called from the C loop.
"""

from __future__ import annotations

import math
from typing import Any

from bullet_scene.contact import BulletContact, EdgeContact
from bullet_scene.edges import ArcFloats, Corner, SegmentFloats
from bullet_scene.joint_servo import PhysicalArmController
from bullet_scene.position_controller import CartesianPositionController

try:  # optional at build time, as the servo
    from bullet_scene._native.substeps import contact_force as _contact_force
    from bullet_scene._native.substeps import run_plan as _run_plan
    from bullet_scene._native.substeps import run_substeps as _run_substeps
    from bullet_scene._native.substeps import substeps_plan as _substeps_plan
except ImportError:  # pragma: no cover - no C compiler at install time
    _contact_force = _run_substeps = _run_plan = _substeps_plan = None

__all__ = ["NATIVE", "CompiledLoop", "native_contact_force", "native_substeps"]

#: whether the compiled loop was built
NATIVE = _run_substeps is not None

_FEATURES = (SegmentFloats, ArcFloats, Corner)


def _own(obj: Any, cls: type, method: str) -> bool:
    """``obj`` is exactly a ``cls`` whose ``method`` is the class's (not patched on it)."""
    return type(obj) is cls and method not in vars(obj)


def native_substeps(scene: Any) -> CompiledLoop | None:
    """The compiled sub-step loop for ``scene``'s current parts, or None (use the Python loop).

    Parameters
    ----------
    scene : bullet_scene.scene.Scene
        Its ``controller``, ``contact``, ``pb`` and ``client``.

    Returns
    -------
    CompiledLoop or None
        ``run(n)``: ``n`` physics steps, as ``n`` rounds of ``controller.substep()``,
        ``contact.apply()``, ``pb.stepSimulation(physicsClientId=client)``. None when the
        compiled loop was not built or a part is not exactly the project's class.
    """
    if _run_substeps is None:
        return None
    ctrl, contact = scene.controller, scene.contact
    physical = _own(ctrl, PhysicalArmController, "substep") and ctrl.native is not None
    if not (physical or _own(ctrl, CartesianPositionController, "substep")):
        return None
    if not (_own(contact, BulletContact, "apply") and type(contact.model) is EdgeContact):
        return None
    return CompiledLoop(scene, physical)


class CompiledLoop:
    """:func:`native_substeps`' answer: ``run(n)`` for one scene's parts, the loop's constants
    (the pybullet functions, ids, gains, the contact law's parameters: what
    :func:`_servo_args` and :func:`_contact_args` give) parsed by C once, each sample passing
    only what changes (the servo's step index, references, integral and gravity feed-forward;
    the contact's switch, reference point and candidate features). :meth:`fits` says whether
    it is still the loop of a scene's parts (:class:`bullet_scene.scene.SubSteps` keeps it
    while it is)."""

    def __init__(self, scene: Any, physical: bool) -> None:
        self.controller, self.contact = ctrl, contact = scene.controller, scene.contact
        self.model = contact.model
        self.physical = physical
        self._substep = ctrl.substep
        self._plan = _substeps_plan(_servo_args(ctrl) if physical else None,
                                    _contact_args(contact), scene.pb.stepSimulation,
                                    scene.client)

    def fits(self, scene: Any) -> bool:
        """Whether this is still the loop for ``scene``'s parts (the compiled loop still
        switched on, the same objects, none patched since, the compiled torque law still asked
        for where it was)."""
        ctrl, contact = self.controller, self.contact
        return (_run_substeps is not None and scene.controller is ctrl and scene.contact is contact
                and contact.model is self.model and "substep" not in ctrl.__dict__
                and "apply" not in contact.__dict__
                and (not self.physical or ctrl.native is not None))

    def __call__(self, n: int) -> None:
        """``n`` physics steps (the Python loop's state left as that loop leaves it)."""
        ctrl, contact = self.controller, self.contact
        model = contact.model
        enabled = contact.enabled
        if self.physical:
            tau, last = _run_plan(self._plan, n, None, ctrl._i, ctrl._ref_rows, ctrl._ie,
                                  ctrl._gravity, enabled, model._ref, model._cand)
            if n > 0:
                ctrl._i += n
                ctrl._last_tau = tau
        else:
            _, last = _run_plan(self._plan, n, self._substep, 0, None, None, None, enabled,
                                model._ref, model._cand)
        if not enabled:
            contact.last = []
        elif last is not None:
            contact.last = last


def native_contact_force(contact: Any, x: float, y: float, vx: float,
                         vy: float) -> tuple[float, float] | None:
    """The contact law's total force at roller centre ``(x, y)`` moving with ``(vx, vy)``
    (N; :meth:`bullet_scene.contact.EdgeContact.force`) by the compiled loop's contact law, or
    None (the compiled loop was not built, or the contact is not exactly the project's)."""
    if _contact_force is None or not (_own(contact, BulletContact, "apply")
                                      and type(contact.model) is EdgeContact):
        return None
    return _contact_force(_contact_args(contact), x, y, vx, vy)


def _servo_args(ctrl: PhysicalArmController) -> tuple:
    """What :meth:`PhysicalArmController.substep` reads, for the C loop (its constants are
    parsed once per :class:`CompiledLoop`; :func:`native_contact_force` passes it each call)."""
    robot = ctrl.robot
    pb = robot.pb
    return (pb.getJointStates, pb.setJointMotorControlArray, robot.body, ctrl._joints,
            pb.TORQUE_CONTROL, ctrl._ref_rows, ctrl._i, ctrl._kv_f, ctrl._kpos, ctrl._ki,
            ctrl._ie, ctrl._gravity, ctrl._tau_max_f, ctrl.physics_dt, ctrl._friction)


def _contact_args(contact: BulletContact) -> tuple:
    """What :meth:`BulletContact.apply` and :meth:`EdgeContact.forces` read (parsed once per
    :class:`CompiledLoop`; :func:`native_contact_force` passes it each call)."""
    model = contact.model
    pb = contact._pb

    def reselect(x: float, y: float) -> list:
        model._select(x, y)
        return model._cand

    uses_velocity = model.damping > 0 or model.tangential_coefficient > 0
    return (pb.getLinkState, pb.applyExternalForce, contact.body, contact.centre_link,
            contact.roller_link, pb.WORLD_FRAME, uses_velocity, model.stiffness, model.damping,
            model.tangential_coefficient, model.slip_speed, model.radius, model.cos_merge,
            model.margin, model._ref, model._cand, reselect, _FEATURES, math.hypot)
