"""The plant FMU's variable table: parameters from :class:`cosim.config.RunConfig`, inputs, outputs.

One table, read by the FMU class (:mod:`cosim.plant_fmu.slave`) to register its variables and by
the system export (:mod:`cosim.system_export`) to write a run's parameter values:

* **parameters** are the robot side's and the world's fields of ``RunConfig`` (the controller's
  own fields — ``controller``, ``rho``, ``fmi_version``, ``fmu`` — belong to the controller FMU).
  ``Np`` is structural (it fixes the number of ``preview[i]`` outputs) and is fixed when the FMU
  is exported. A ``RunConfig`` field that may be None is a Real whose value 0 means None (the
  description says what None means for it).
* **inputs**: ``v_n`` (m/s), ``v_t`` (m/s, used when ``use_v_t_input``), ``u`` (N/s, the
  controller's u for the record only, used when ``use_u_input``).
* **outputs**: the controller's inputs ``f_n`` and ``preview[1..Np]`` at the current
  communication point, the run's state (phase, end, flags, summary metrics), and the record of
  the last completed sample, one ``record.<column>`` per run-table column (:mod:`cosim.sample`).
"""

from __future__ import annotations

import types
import typing
from dataclasses import MISSING, dataclass, fields
from typing import Any

from cosim.config import RunConfig
from cosim.sample import COLUMNS

__all__ = [
    "CONTROLLER_FIELDS",
    "EXTRA_PARAMETERS",
    "INPUTS",
    "PARAMETER_DOCS",
    "STATE_OUTPUTS",
    "WORLD_DEFAULT",
    "WORLD_DEFAULT_FIELDS",
    "Param",
    "config_parameters",
    "record_outputs",
]

#: RunConfig fields that are the controller's, not the plant's
CONTROLLER_FIELDS = ("controller", "rho", "fmi_version", "fmu", "extra")

#: unit and meaning of each RunConfig field the plant FMU takes as a parameter (a field added to
#: RunConfig without an entry here is exported with an empty unit; a test refuses that)
PARAMETER_DOCS: dict[str, tuple[str, str]] = {
    "contour": ("", "built-in contour name (straight, step, step-concave, curved, curved-concave) "
                    "or the path of a contour CSV file (mm)"),
    "speed": ("m/s", "tangential speed in the follow phase"),
    "Np": ("1", "preview length (number of preview[i] outputs), fixed at export"),
    "plant": ("", "'paper' (A(z) of eq. 17) or a plant JSON file: the arm model of the model world"),
    "f_d": ("N", "desired contact force (the f_n output holds f_d before contact)"),
    "Kt": ("N/m", "total contact stiffness (model world; preview force errors, eq. 3)"),
    "noise": ("N", "white force-sensor noise standard deviation per axis (noise_model white); "
                   "negative: the default (0.2 N with the white model; the jr3 model takes none)"),
    "preview_noise": ("m", "preview-sensor noise standard deviation"),
    "friction": ("1", "roller-edge friction coefficient (pybullet world)"),
    "roller_friction": ("1", "rolling roller's resistance coefficient c = F_t / F_n; negative: the "
                             "world's default (0.0019, the published estimate, in the pybullet world; "
                             "0 in the model world, which has no tangential force)"),
    "corner_radius": ("m", "corner-rounding radius of the step contour (0 = sharp)"),
    "seed": ("1", "seed of the sensor noise"),
    "duration": ("s", "longest following time; 0: to the end of the contour"),
    "world": ("", "bullet: the pybullet PUMA 560; model: the design model A(z) with a spring contact"),
    "approach_speed": ("m/s", "free-space approach speed along the expected normal"),
    "approach_gap": ("m", "distance of the roller from the edge at the start"),
    "settle_time": ("s", "time on the desired force with v_t = 0 before following"),
    "start_s": ("m", "arc length of the contour where the approach aims"),
    "stop_s": ("m", "arc length where following stops; 0: the end of the contour"),
    "end_margin": ("m", "following stops this far before the end of the contour"),
    "contact_threshold": ("N", "measured force that counts as contact"),
    "force_limit": ("N", "measured force that ends the run (safety limit)"),
    "lost_contact_time": ("s", "time below the contact threshold that ends the run"),
    "stop_outside_band": ("", "end the run when the true force leaves the band [9.5, 13] N"),
    "lookahead": ("", "preview roller centres: tangent (along the current tangent) or predicted "
                      "(the arm model on the planned tangential set-points)"),
    "noise_model": ("", "wrist-sensor model: white (noise N per reading) or jr3 (the sensor_* fields)"),
    "sensor_full_scale": ("N", "jr3 sensor: force full scale; one count = full scale / 16384"),
    "sensor_noise_counts": ("1", "jr3 sensor: gauge noise std on the raw 8 kHz stream, counts"),
    "sensor_filter": ("1", "jr3 sensor: DSP filter stage read, 0 (none) .. 6; 3 = 31.25 Hz"),
    "normal_filter": ("s", "time constant of the normal estimator's low-pass; 0: n = f/|f| per sample"),
    "normal_estimator": ("", "normal estimator kind; empty: chosen from normal_filter"),
    "roller_radius": ("m", "roller radius (model world only); 0: the robot tool's 10 mm"),
    "contour_smoothing": ("m", "smoothing of a contour CSV file (spline distance from its points); "
                               "0: the polyline as given"),
    "T": ("s", "sample period; the communication step size must be T (T/2 with half_step)"),
    "physics_dt": ("s", "physics time step of the pybullet world (T must be a multiple)"),
    "arm": ("", "physical: the PUMA's drives (rotor inertia, gears, friction) under a joint servo; "
                "ideal: eq. (17) imposed over a stiff servo (pybullet world)"),
    "arm_params": ("", "the physical arm's parameter file (JSON); empty: the calibrated one "
                       "shipped with the package"),
}


@dataclass(frozen=True)
class Param:
    """One FMU parameter: its name, FMI type, unit, meaning and default (start) value."""

    name: str
    kind: str  #: "Real", "Integer", "Boolean" or "String"
    unit: str
    description: str
    start: Any
    optional: bool = False  #: a RunConfig field that may be None, encoded as 0 / ""


#: RunConfig fields whose None means "the default" (the world's roller friction, the noise
#: model's white level): an FMU Real whose negative value means None (0 is a value of its own:
#: a frictionless roller in the pybullet world, a noiseless white sensor)
WORLD_DEFAULT_FIELDS = ("roller_friction", "noise")
#: the FMU's value of a :data:`WORLD_DEFAULT_FIELDS` parameter that means None
WORLD_DEFAULT = -1.0

#: parameters of the FMU that are not RunConfig fields (the FMU's own switches)
EXTRA_PARAMETERS: tuple[Param, ...] = (
    Param("use_v_t_input", "Boolean", "", "take the tangential speed of the follow phase from the "
          "input v_t instead of the parameter speed", False),
    Param("use_u_input", "Boolean", "", "record the controller's u from the input u; false: record "
          "Kt v_n", False),
    Param("half_step", "Boolean", "", "the master steps T/2: the first half of each sample holds, "
          "the second does the sample (the paper's loop in a Jacobi master with a latched "
          "controller, see docs)", False),
)


def _kind(tp: Any) -> tuple[str, bool]:
    """FMI type of a RunConfig annotation, and whether it may be None."""
    hints = typing.get_args(tp) if isinstance(tp, types.UnionType) else (tp,)
    optional = type(None) in hints
    base = next(h for h in hints if h is not type(None))
    kind = {bool: "Boolean", int: "Integer", float: "Real", str: "String"}.get(base)
    if kind is None:
        raise TypeError(f"RunConfig field of type {tp!r} has no FMI type")
    return kind, optional


def config_parameters(config: RunConfig | None = None) -> tuple[Param, ...]:
    """The RunConfig fields as FMU parameters, with ``config``'s values as their start values.

    Without ``config`` (the FMU's own defaults) a :data:`WORLD_DEFAULT_FIELDS` parameter starts
    at :data:`WORLD_DEFAULT`, so that it follows the ``world`` the importer sets.
    """
    generic = config is None
    config = RunConfig() if config is None else config
    hints = typing.get_type_hints(RunConfig)
    out = []
    for f in fields(RunConfig):
        if f.name in CONTROLLER_FIELDS or (f.default is MISSING and f.default_factory is MISSING):
            continue
        kind, optional = _kind(hints[f.name])
        unit, doc = PARAMETER_DOCS.get(f.name, ("", f"RunConfig.{f.name}"))
        value = getattr(config, f.name)
        if f.name in WORLD_DEFAULT_FIELDS:
            optional = False  # None is WORLD_DEFAULT, not 0
            if generic or value is None:
                value = WORLD_DEFAULT
        if value is None:
            value = "" if kind == "String" else 0
        if kind == "Real":
            value = float(value)
        out.append(Param(f.name, kind, unit, doc, value, optional))
    return tuple(out)


#: the inputs: (name, unit, description)
INPUTS: tuple[tuple[str, str, str], ...] = (
    ("v_n", "m/s", "normal velocity command of the controller, + towards the workpiece "
                   "(ignored in the approach)"),
    ("v_t", "m/s", "tangential speed in the follow phase (used when use_v_t_input)"),
    ("u", "N/s", "the controller's u, recorded only (used when use_u_input)"),
)

#: outputs describing the run at the current communication point: (name, FMI type, unit, description)
STATE_OUTPUTS: tuple[tuple[str, str, str, str], ...] = (
    ("f_n", "Real", "N", "the controller's force input: measured normal force |f| from the contact "
                         "sample on, f_d before (so that a controller stepped from t = 0 sees zero "
                         "error during the approach)"),
    ("f_meas", "Real", "N", "measured normal force |f| (noisy wrist sensor)"),
    ("f_true", "Real", "N", "true contact force magnitude"),
    ("tcp_x", "Real", "m", "actual tcp (roller centre) x"),
    ("tcp_y", "Real", "m", "actual tcp y"),
    ("phase", "Integer", "", "0 approach, 1 settle, 2 follow, 3 stopped"),
    ("controller_active", "Boolean", "", "the controller is in the loop (from the contact sample on)"),
    ("done", "Boolean", "", "the run has ended; further steps hold every output"),
    ("completed", "Boolean", "", "the run ended because its task was done (end of contour, duration)"),
    ("end_reason", "String", "", "why the run ended (empty while it runs)"),
    ("error", "Boolean", "", "bad parameters or an internal failure: see error_message and the log"),
    ("error_message", "String", "", "what went wrong (empty when error is false)"),
    ("samples", "Integer", "", "samples recorded so far"),
    ("follow_samples", "Integer", "", "samples in the follow phase so far"),
    ("rms_force_error", "Real", "N", "rms of the true force error over the follow phase"),
    ("peak_force_error", "Real", "N", "peak |true force error| over the follow phase"),
    ("fraction_outside_band", "Real", "1", "fraction of follow samples outside [9.5, 13] N"),
    ("rms_tracking_error", "Real", "m", "rms tracking error over the follow phase"),
)


def record_outputs() -> tuple[tuple[str, str, str, str], ...]:
    """``record.<column>`` outputs of the last completed sample: (name, FMI type, unit, meaning).

    The phase column becomes an Integer code (:data:`STATE_OUTPUTS` ``phase``); every other
    column is a Real. ``record.k`` is the sample's index (-1 before the first sample).
    """
    out = [("record.k", "Integer", "", "index k of the recorded sample (-1: none yet)")]
    for name, unit, meaning in COLUMNS:
        if name == "phase":
            out.append((f"record.{name}", "Integer", "", "0 approach, 1 settle, 2 follow, 3 stopped"))
        else:
            out.append((f"record.{name}", "Real", unit, meaning))
    return tuple(out)
