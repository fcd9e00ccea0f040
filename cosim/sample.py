"""One sample of a run: the record every observer sees, and the run table's columns it generates.

The fields of :class:`Sample`, in order, *are* the run table's fixed columns: each field's
metadata gives its unit and meaning, :data:`COLUMNS` and :func:`columns_for` are generated from
them, and :func:`format_row` writes a sample as one CSV line (FMPy's Recorder idea: the record
and its columns cannot drift apart). The previewed force errors p(k+1) … p(k+Np) follow the
fixed columns as ``preview_1_N`` … ``preview_Np_N``.

Column names end in their unit, written one way only: ``m_per_s`` for m/s, ``N_per_s`` for
N/s (a product would be ``N_s``), nothing for a dimensionless quantity; :func:`unit_suffix`
gives the suffix of a unit, and every field's name ends with the suffix of its unit. Tables
written before this rule (``v_n_cmd_m_s``, ``u_N_s``, ``edge_s_m``) are read under the new
names (:data:`LEGACY_COLUMNS`).

Who fills what: the robot side (:mod:`cosim.robot_side`) the measured and commanded fields,
the controller the FMU outputs (``force_error_N``, ``v_n_cmd_m_per_s``, ``u_N_per_s``), and the truth
probe (:class:`cosim.observers.TruthProbe`) the ground-truth fields (``force_true_*``,
``normal_true_*``, ``normal_error_rad``, ``edge_*``, ``tracking_error_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from operator import attrgetter
from typing import Any

import numpy as np

__all__ = ["COLUMNS", "LEGACY_COLUMNS", "PREVIEW_COLUMN", "Sample", "columns_for", "format_row",
           "unit_suffix"]

_NAN = math.nan


def _col(unit: str, meaning: str, default: Any = _NAN) -> Any:
    return field(default=default, metadata={"unit": unit, "meaning": meaning})


@dataclass(slots=True)
class Sample:
    """Everything recorded of one sample k (SI units; the field names carry them)."""

    time_s: float = _col("s", "time of the sample, k*T")
    phase: str = _col("", "approach | settle | follow | stopped", "")
    tcp_x_m: float = _col("m", "actual tcp (roller centre) x")
    tcp_y_m: float = _col("m", "actual tcp y")
    setpoint_x_m: float = _col("m", "Cartesian position set-point x handed to the robot controller")
    setpoint_y_m: float = _col("m", "set-point y")
    force_meas_x_N: float = _col("N", "measured wrist force on the tool, x (noisy)")
    force_meas_y_N: float = _col("N", "measured wrist force, y")
    force_meas_normal_N: float = _col("N", "measured normal force |f| (the FMU input f_n)")
    force_error_N: float = _col("N", "force error e = f_n - f_d (FMU output e)")
    force_true_N: float = _col("N", "true contact force magnitude")
    force_true_x_N: float = _col("N", "true contact force x")
    force_true_y_N: float = _col("N", "true contact force y")
    normal_est_x: float = _col("1", "normal estimate n = f/|f| from the measured force, x")
    normal_est_y: float = _col("1", "normal estimate y")
    normal_true_x: float = _col("1", "true edge normal at the closest edge point, x")
    normal_true_y: float = _col("1", "true edge normal y")
    normal_error_rad: float = _col("rad", "angle from the true to the estimated normal")
    v_n_cmd_m_per_s: float = _col("m/s", "normal velocity command (FMU output v_n, + towards the workpiece)")
    v_t_cmd_m_per_s: float = _col("m/s", "tangential velocity command")
    v_x_cmd_m_per_s: float = _col("m/s", "Cartesian velocity command x")
    v_y_cmd_m_per_s: float = _col("m/s", "Cartesian velocity command y")
    u_N_per_s: float = _col("N/s", "controller output u = Kt v_n (FMU output u)")
    edge_arc_length_m: float = _col("m", "arc length of the closest edge point")
    edge_distance_m: float = _col("m", "signed distance of the tcp from the edge (+ on the free side)")
    tracking_error_m: float = _col("m", "edge_distance - (roller radius - f_d/Kt): offset from the "
                                   "ideal path")
    preview: list[float] = field(default_factory=list,
                                 metadata={"unit": "N", "meaning": "previewed force error p(k+i)"})


#: the column name of the i-th previewed force error, i = 1..Np
PREVIEW_COLUMN = "preview_{}_N"

_FIXED = tuple(f for f in fields(Sample) if f.name != "preview")

#: (name, unit, meaning) of every fixed column, in table order (generated from :class:`Sample`)
COLUMNS: tuple[tuple[str, str, str], ...] = tuple(
    (f.name, f.metadata["unit"], f.metadata["meaning"]) for f in _FIXED)


#: column names of older run tables -> today's names
LEGACY_COLUMNS = {
    "v_n_cmd_m_s": "v_n_cmd_m_per_s", "v_t_cmd_m_s": "v_t_cmd_m_per_s",
    "v_x_cmd_m_s": "v_x_cmd_m_per_s", "v_y_cmd_m_s": "v_y_cmd_m_per_s",
    "u_N_s": "u_N_per_s", "edge_s_m": "edge_arc_length_m",
}


def unit_suffix(unit: str) -> str:
    """The column-name suffix of a unit: ``"m/s"`` -> ``"_m_per_s"``, ``"1"`` or ``""`` -> ``""``."""
    if unit in ("", "1"):
        return ""
    return "_" + unit.replace("/", "_per_").replace("·", "_").replace(" ", "_")


def columns_for(Np: int) -> list[str]:
    """All column names of a run table with ``Np`` preview columns."""
    return [c[0] for c in COLUMNS] + [PREVIEW_COLUMN.format(i) for i in range(1, Np + 1)]


_FLOATS = (float, np.floating)
_fixed_values = attrgetter(*(f.name for f in _FIXED))


try:  # the same line in C (optional at build time; the same text)
    from cosim._native.rows import format_row as _format_row_c
    from cosim._native.rows import format_slots as _format_slots
except ImportError:  # pragma: no cover - no C compiler at install time
    _format_row_c = _format_slots = None

# the slots of Sample's fields (member descriptors): the compiled line reads a Sample's values
# straight from them
_FIXED_SLOTS = tuple(vars(Sample)[f.name] for f in _FIXED)
_PREVIEW_SLOT = vars(Sample)["preview"]
_FLOATING = np.floating


def format_row(sample: Sample) -> str:
    """One CSV line (without the newline): floats as ``repr`` (round-trip exact), the rest as ``str``."""
    if _format_slots is not None and type(sample) is Sample:  # not a subclass: its own slots
        row = _format_slots(sample, _FIXED_SLOTS, _PREVIEW_SLOT, _FLOATING)
        if row is not None:
            return row
    preview = sample.preview
    if _format_row_c is not None and type(preview) is list:
        return _format_row_c(_fixed_values(sample), preview, _FLOATING)
    return format_row_py(sample)


def format_row_py(sample: Sample) -> str:
    """:func:`format_row` in Python (the form the compiled one, :mod:`cosim._native.rows`,
    reproduces character for character)."""
    return ",".join([repr(float(v)) if isinstance(v, _FLOATS) else str(v)
                     for v in (*_fixed_values(sample), *sample.preview)])
