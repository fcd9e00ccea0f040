"""Configuration of one co-simulation run, validated before anything is built or written."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from controllers.design import DEFAULT_FD, DEFAULT_KT
from controllers.errors import CosimError
from controllers.paper import PAPER_NP, PAPER_RHO, PAPER_T
from controllers.preview import check_preview_length

__all__ = ["BAND", "MAX_SPEED", "RunConfig", "default_roller_friction"]

#: the paper's force band, N (section 4)
BAND = (9.5, 13.0)
#: fastest tangential speed accepted, m/s (the paper's fastest run was 93 mm/s)
MAX_SPEED = 1.0
CONTROLLERS = ("preview", "linear")
WORLDS = ("bullet", "model")
NOISE_MODELS = ("white", "jr3")
LOOKAHEADS = ("tangent", "predicted")
ARMS = ("physical", "ideal")
#: the white noise model's level when none is given, N per axis per reading
DEFAULT_WHITE_NOISE = 0.2


def default_roller_friction(world: str, friction: float = 0.0) -> float:
    """The roller's rolling coefficient a run gets when none is given (``roller_friction=None``).

    The pybullet world: the published rolling-resistance-plus-bearing estimate, 0.0019
    (:data:`bullet_scene.roller_friction.PUBLISHED`: the paper mounts a roller bearing "to
    minimize contact friction", section 2, so the friction is small but not nil). The
    design-model world: 0 by definition (the paper's design plant, eqs. 1-2, has no tangential
    force). A roller given a sliding Coulomb ``friction`` does not also roll: 0.
    """
    if world == "model" or friction > 0:
        return 0.0
    from bullet_scene.roller_friction import PUBLISHED

    return PUBLISHED.coefficient


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines one run; equal configs give byte-identical tables.

    Units: speed in m/s, forces in N, times in s, Kt in N/m (the CLI takes mm/s).
    """

    contour: str = "straight"
    controller: str = "preview"
    speed: float = 0.020
    Np: int = PAPER_NP
    rho: float = PAPER_RHO
    plant: str = "paper"
    f_d: float = DEFAULT_FD
    Kt: float = DEFAULT_KT
    #: white sensor noise, N per axis per reading: the ``noise_model="white"`` level only (None:
    #: :data:`DEFAULT_WHITE_NOISE` with the white model, resolved on construction; it must stay
    #: None with the jr3 model, whose noise is its sensor_* fields: a level given there is refused,
    #: not silently unused)
    noise: float | None = None
    preview_noise: float = 0.0
    friction: float = 0.0
    #: the roller's rolling coefficient; None: the world's default (:func:`default_roller_friction`:
    #: 0.0019 in the pybullet world, 0 in the design-model world), resolved on construction
    roller_friction: float | None = None
    corner_radius: float = 0.0
    seed: int = 0
    duration: float | None = None
    fmi_version: int = 2
    fmu: str | None = None
    world: str = "bullet"
    approach_speed: float = 0.010
    approach_gap: float = 0.003
    settle_time: float = 1.0
    start_s: float = 0.02
    stop_s: float | None = None
    end_margin: float = 0.02
    contact_threshold: float = 1.0
    force_limit: float = 60.0
    lost_contact_time: float = 0.1
    stop_outside_band: bool = False
    normal_filter: float = 0.0
    #: None: ``low-pass`` when ``normal_filter`` > 0, else ``per-sample`` (see cosim.normal_estimator)
    normal_estimator: str | None = None
    #: the preview's future roller centres: "tangent" (along the current tangent, eq. 3 as
    #: built) or "predicted" (the arm model on the planned tangential set-points,
    #: :mod:`cosim.study_lookahead`)
    lookahead: str = "tangent"
    #: wrist-sensor model: "jr3" (the default: a JR3-style sensor of the paper's era,
    #: :mod:`bullet_scene.force_noise`, the sensor_* fields below, ``noise`` unused) or "white"
    #: (``noise`` N per axis per reading; docs/notes-study.md gives the grounds of both)
    noise_model: str = "jr3"
    sensor_full_scale: float = 100.0
    sensor_noise_counts: float = 1.0
    sensor_filter: int = 3
    roller_radius: float | None = None
    #: smoothing of a CSV contour file, m (None: the polyline as given; see
    #: :func:`bullet_scene.workpieces.contour_from_csv`)
    contour_smoothing: float | None = None
    T: float = PAPER_T
    physics_dt: float = 0.001
    arm: str = "physical"
    arm_params: str | None = None

    def __post_init__(self) -> None:
        if self.roller_friction is None and self.world in WORLDS:
            friction = self.friction if isinstance(self.friction, int | float) else 0.0
            object.__setattr__(self, "roller_friction", default_roller_friction(self.world, friction))
        if self.noise is None and self.noise_model == "white":
            object.__setattr__(self, "noise", DEFAULT_WHITE_NOISE)
        # the checks in their order (the first problem found is the one reported)
        self._check_numbers()
        self._check_sensing()
        self._check_contact()
        self._check_timing()
        self._check_files()

    def _check_numbers(self) -> None:
        """The controller, the world, and every number: finite, in range."""
        if self.controller not in CONTROLLERS and self.fmu is None:
            raise CosimError(f"unknown controller {self.controller!r}: use one of {', '.join(CONTROLLERS)}")
        if self.world not in WORLDS:
            raise CosimError(f"unknown world {self.world!r}: use one of {', '.join(WORLDS)}")
        _finite_positive("speed", self.speed, "m/s")
        if self.speed > MAX_SPEED:
            raise CosimError(f"speed {self.speed * 1e3:g} mm/s is absurd (at most {MAX_SPEED * 1e3:g} mm/s)")
        for name, unit in (("rho", ""), ("f_d", "N"), ("Kt", "N/m"), ("approach_speed", "m/s"),
                           ("T", "s"), ("physics_dt", "s"), ("force_limit", "N"),
                           ("contact_threshold", "N"), ("lost_contact_time", "s")):
            _finite_positive(name, getattr(self, name), unit)
        for name, unit in (("noise", "N"), ("preview_noise", "m"), ("friction", ""),
                           ("roller_friction", ""), ("corner_radius", "m"),
                           ("settle_time", "s"), ("start_s", "m"), ("end_margin", "m"),
                           ("approach_gap", "m"), ("normal_filter", "s")):
            v = getattr(self, name)
            if v is None and name == "noise":  # the jr3 model's (checked with the sensing)
                continue
            if not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise CosimError(f"{name} must be finite and >= 0{' ' + unit if unit else ''}, "
                                 f"got {v!r}")

    def _check_sensing(self) -> None:
        """The look-ahead, the sensor model and the normal estimator."""
        if self.lookahead not in LOOKAHEADS:
            raise CosimError(f"unknown look-ahead {self.lookahead!r}: use one of {', '.join(LOOKAHEADS)}")
        if self.noise_model not in NOISE_MODELS:
            raise CosimError(f"unknown noise model {self.noise_model!r}: "
                             f"use one of {', '.join(NOISE_MODELS)}")
        if self.noise_model != "white" and self.noise is not None:
            raise CosimError(f"noise = {self.noise:g} N is the white noise model's level, but the "
                             f"noise model is {self.noise_model}: set noise_model='white' "
                             "(--noise-model white), or the sensor_* fields (--sensor-*) for the "
                             f"{self.noise_model} model")
        _finite_positive("sensor_full_scale", self.sensor_full_scale, "N")
        if not (isinstance(self.sensor_noise_counts, int | float) and math.isfinite(self.sensor_noise_counts)
                and self.sensor_noise_counts >= 0):
            raise CosimError(f"sensor_noise_counts must be finite and >= 0, got {self.sensor_noise_counts!r}")
        if isinstance(self.sensor_filter, bool) or self.sensor_filter not in range(7):
            raise CosimError(f"sensor_filter must be a JR3 filter stage 0..6, got {self.sensor_filter!r}")
        _check_normal_estimator(self.normal_estimator, self.normal_filter)
        if self.duration is not None:
            _finite_positive("duration", self.duration, "s")

    def _check_contact(self) -> None:
        """Friction and the roller: which world each applies to."""
        if self.roller_friction > 0 and self.friction > 0:
            raise CosimError("a roller either rolls (--roller-friction) or slides (--friction): set one")
        if self.roller_friction > 0 and self.world == "model":
            raise CosimError(f"--roller-friction {self.roller_friction:g}: the design-model world is "
                             "frictionless by definition (eqs. 1-2 have no tangential force); drop "
                             "--roller-friction or use --world bullet")
        if self.roller_radius is not None:
            _finite_positive("roller_radius", self.roller_radius, "m")
            if self.world != "model":
                raise CosimError("the roller radius is part of the robot's tool geometry; "
                                 "--roller-radius applies to --world model only")
        if self.friction and self.world == "model":
            raise CosimError("the design-model world has no contact friction; "
                             "--friction applies to --world bullet only")

    def _check_timing(self) -> None:
        """The contour window, Np, the FMI version, the seed, T against the physics step."""
        if self.contour_smoothing is not None:
            _finite_positive("contour_smoothing", self.contour_smoothing, "m")
            if not self.contour.lower().endswith(".csv"):
                raise CosimError("contour smoothing applies to a CSV contour file only, "
                                 f"not to the built-in contour {self.contour!r}")
        if self.stop_s is not None:
            _finite_positive("stop_s", self.stop_s, "m")
            if self.stop_s <= self.start_s:
                raise CosimError(f"stop_s = {self.stop_s} m must lie beyond start_s = {self.start_s} m")
        check_preview_length(self.Np)
        if self.fmi_version not in (2, 3):
            raise CosimError(f"fmi_version must be 2 or 3, got {self.fmi_version!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise CosimError(f"seed must be an integer >= 0, got {self.seed!r}")
        ratio = self.T / self.physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise CosimError(f"T = {self.T} s must be an integer multiple of physics_dt = "
                             f"{self.physics_dt} s")
        if self.force_limit <= self.f_d:
            raise CosimError("force_limit must exceed the desired force f_d")

    def _check_files(self) -> None:
        """The FMU, contour, plant and arm files (their kind, and the arm file's content)."""
        if self.fmu is not None and not Path(self.fmu).exists():
            raise CosimError(f"--fmu {self.fmu} does not exist")
        from cosim.inputs import check_input_files  # the files' kind (a directory, a device)

        check_input_files(self)
        if self.arm not in ARMS:
            raise CosimError(f"unknown arm {self.arm!r}: use one of {', '.join(ARMS)}")
        if self.arm_params is not None:
            if self.arm != "physical":
                raise CosimError("--arm-params applies to --arm physical only")
            from bullet_scene.arm_params import load_params

            load_params(self.arm_params)  # a bad or missing file: one line, before any work

    @property
    def smoothing_mm(self) -> float | None:
        """The contour smoothing in the workpiece module's unit, mm (None: none)."""
        return None if self.contour_smoothing is None else self.contour_smoothing * 1e3

    @property
    def normal_estimator_kind(self) -> str:
        """The normal estimator the run uses (:data:`cosim.normal_estimator.KINDS`)."""
        if self.normal_estimator is not None:
            return self.normal_estimator
        return "low-pass" if self.normal_filter > 0 else "per-sample"

    @property
    def white_noise(self) -> float:
        """The white noise level the worlds add, N per axis per reading (0 unless ``white``)."""
        return self.noise if self.noise_model == "white" and self.noise is not None else 0.0

    @property
    def substeps(self) -> int:
        """Physics steps per controller sample."""
        return round(self.T / self.physics_dt)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for the sidecar JSON."""
        return asdict(self)

    def with_(self, **changes: Any) -> RunConfig:
        """A copy with some fields changed (validated again).

        A roller friction equal to the default of this config's world (and sliding friction)
        follows a change of either: ``RunConfig().with_(world="model")`` is frictionless, as
        ``RunConfig(world="model")`` is. So does the default white noise level a change of the
        noise model: ``RunConfig(noise_model="white").with_(noise_model="jr3")`` is valid.
        """
        if ("world" in changes or "friction" in changes) and "roller_friction" not in changes:
            if self.roller_friction == default_roller_friction(self.world, self.friction):
                changes["roller_friction"] = None
        if "noise_model" in changes and "noise" not in changes and self.noise == DEFAULT_WHITE_NOISE:
            changes["noise"] = None  # the default level follows the model, as it is set
        return replace(self, **changes)


def _check_normal_estimator(kind: str | None, tau: float) -> None:
    from cosim.normal_estimator import KINDS

    if kind is None:
        return
    if kind not in KINDS:
        raise CosimError(f"unknown normal estimator {kind!r}: use one of {', '.join(KINDS)}")
    if kind == "low-pass":
        if not tau > 0:
            raise CosimError("the low-pass normal estimator needs its time constant: give "
                             "--normal-filter S > 0")
    elif tau > 0:
        raise CosimError(f"the {kind} normal estimator takes no time constant, but normal_filter = "
                         f"{tau:g} s was given: drop --normal-filter or use --normal-estimator low-pass")


def _finite_positive(name: str, v: object, unit: str) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise CosimError(f"{name} must be finite and > 0 {unit}".rstrip() + f", got {v!r}")
