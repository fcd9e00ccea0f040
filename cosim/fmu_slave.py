"""The controller FMU as a co-simulation slave, stepped through fmpy.

Call order (written into the interface, as in libcosim): ``start(t0)`` → per sample
``set_inputs`` → ``outputs`` (or the two as one ``exchange``) → ``do_step(t, h)`` →
``terminate()``; ``start`` again re-initialises the same instance (``reset``) at a new start time.
Input and output buffers are ctypes arrays built once, so a sample costs three FMI calls.

The per-sample calls go through the FMU's own function pointers in C where that is built
(:mod:`cosim._native.fmi_calls`: the same calls with the same arguments and fmpy's status check,
without fmpy's Python wrapper around each), else through fmpy. fmpy's path runs whenever an
``fmiCallLogger`` is set on the fmpy instance (it must see the calls) and for a subclass that
overrides ``set_inputs``, ``outputs`` or ``do_step``.

What the FMU is (model identifier, FMI version, preview inputs, outputs, its T, f_d and Kt) is
read from its modelDescription into a frozen :class:`FmuInfo` (``slave.info``);
:func:`check_compatible` refuses an FMU that contradicts the run's configuration.
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from controllers.errors import CosimError
from cosim.atomic import pid_alive

try:
    from cosim._native.fmi_calls import FmiCalls
except ImportError:  # not built (no C compiler at install): fmpy's path
    FmiCalls = None

if TYPE_CHECKING:
    from cosim.config import RunConfig

__all__ = ["OUTPUTS", "ControllerSlave", "FmuInfo", "check_compatible", "read_fmu_info",
           "sweep_orphaned_extractions"]

#: the outputs the master reads, by name; an FMU must have ``v_n``, ``e`` and ``u`` are optional
OUTPUTS = ("v_n", "e", "u")
#: relative tolerance on the FMU's sample period against the run's
T_RTOL = 1e-9
#: the extracted FMU of a slave: ``<tmp>/cosim-fmu-<pid>-<random>``
EXTRACT_PREFIX = "cosim-fmu-"
_EXTRACTED = re.compile(re.escape(EXTRACT_PREFIX) + r"(\d+)-")
#: the per-sample FMI functions (set, get, doStep) by FMI version, as fmpy names them
_SAMPLE_CALLS = {2: ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"),
                 3: ("fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep")}
#: the methods a subclass may override to see the calls (then fmpy's path runs)
_HOOKS = ("set_inputs", "outputs", "do_step")


def sweep_orphaned_extractions(tmp: str | None = None) -> list[Path]:
    """Delete the extracted FMUs of slaves whose process no longer exists (a killed run).

    A slave deletes its folder when it terminates; a run killed by SIGKILL cannot. Each folder
    is named after its process id, so the next slave removes those of dead processes (and never
    one of a living process). Returns the folders removed.
    """
    root = Path(tmp or tempfile.gettempdir())
    removed = []
    try:
        entries = list(root.iterdir())
    except OSError:
        return removed
    for d in entries:
        m = _EXTRACTED.match(d.name)
        if m and d.is_dir() and not d.is_symlink() and not pid_alive(int(m.group(1))):
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


@dataclass(frozen=True)
class FmuInfo:
    """What a controller FMU is, as its modelDescription declares it.

    Attributes
    ----------
    model_identifier, model_name, guid : str
        The co-simulation model identifier, the model name, the GUID / instantiation token.
    fmi_version : int
        2 or 3, from the FMU's ``fmiVersion``.
    preview_inputs : int
        Number of preview inputs (``preview[1..Np]`` or the FMI 3 array ``preview``), 0 for none.
    outputs : tuple of str
        Which of :data:`OUTPUTS` it declares (``v_n`` always).
    T : float or None
        Its sample period, s: the start of its variable ``T``, else its DefaultExperiment
        stepSize; None if it states neither.
    f_d, Kt : float or None
        Start values of its variables ``f_d`` (N) and ``Kt`` (N/m), None if it has none.
    """

    model_identifier: str
    model_name: str
    guid: str
    fmi_version: int
    preview_inputs: int
    outputs: tuple[str, ...]
    T: float | None
    f_d: float | None
    Kt: float | None

    @property
    def controller(self) -> str:
        """``preview`` if it takes preview inputs, else ``linear``."""
        return "preview" if self.preview_inputs else "linear"

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for the sidecar JSON (``model`` is the model name)."""
        d = asdict(self)
        d["model"] = d.pop("model_name")
        d["outputs"] = list(self.outputs)
        d["controller"] = self.controller
        return d


def _start(variables: dict, name: str) -> float | None:
    v = variables.get(name)
    if v is None or v.start is None:
        return None
    try:
        return float(str(v.start).split()[0])
    except ValueError:
        return None


def _preview_count(variables: dict) -> int:
    if "preview" in variables:  # FMI 3 array
        size = 1
        for d in getattr(variables["preview"], "dimensions", None) or []:
            size *= int(d.start) if d.start is not None else 1
        return size
    n = 0
    while f"preview[{n + 1}]" in variables:
        n += 1
    return n


def read_fmu_info(md: Any, name: str) -> FmuInfo:
    """The :class:`FmuInfo` of a model description read by fmpy; CosimError if it is none of ours.

    ``name`` (the file name) is used in the messages.
    """
    if md.coSimulation is None:
        raise CosimError(f"{name} is not a co-simulation FMU")
    variables = {v.name: v for v in md.modelVariables}
    for var, causality in (("f_n", "input"), ("v_n", "output")):
        if var not in variables:
            raise CosimError(f"FMU {name} has no variable '{var}': not a force-controller FMU")
        v = variables[var]
        if v.causality != causality or v.type not in ("Real", "Float64"):
            raise CosimError(f"FMU {name}: '{var}' must be a real {causality}, it is a "
                             f"{v.type} {v.causality}")
    Np = _preview_count(variables)
    T = _start(variables, "T")
    if T is None and md.defaultExperiment is not None and md.defaultExperiment.stepSize:
        T = float(md.defaultExperiment.stepSize)
    return FmuInfo(
        model_identifier=md.coSimulation.modelIdentifier, model_name=md.modelName,
        guid=md.guid, fmi_version=int(md.fmiVersion.split(".")[0]), preview_inputs=Np,
        outputs=tuple(n for n in OUTPUTS if n in variables), T=T,
        f_d=_start(variables, "f_d"), Kt=_start(variables, "Kt"))


def check_compatible(info: FmuInfo, config: RunConfig, name: str) -> None:
    """Refuse an FMU that contradicts the run's configuration, with one line saying what to do.

    Checked: the controller kind (preview inputs or none) against ``--controller``, the number of
    preview inputs against ``--np``, the FMU's sample period against the run's T, its f_d
    (> 0, and equal to the run's ``--fd``). Its Kt is recorded, not checked: a controller designed
    for another stiffness than the world's is a legitimate experiment.
    """
    if info.controller != config.controller:
        what = (f"{info.preview_inputs} preview inputs (a preview controller)" if info.preview_inputs
                else "no preview inputs (a linear controller)")
        fix = (f"--controller preview --np {info.preview_inputs}" if info.preview_inputs
               else "--controller linear")
        raise CosimError(f"the FMU {name} has {what} but --controller {config.controller} was "
                         f"asked; pass {fix}")
    if info.preview_inputs not in (0, config.Np):
        raise CosimError(f"the FMU {name} has {info.preview_inputs} preview inputs but Np = "
                         f"{config.Np} was asked; use --np {info.preview_inputs} or export an FMU "
                         f"for Np = {config.Np}")
    if info.T is not None and not math.isclose(info.T, config.T, rel_tol=T_RTOL):
        raise CosimError(f"the FMU {name} samples at T = {info.T:g} s but the run's period is "
                         f"T = {config.T:g} s; export the controller for T = {config.T:g} s")
    if info.f_d is not None:
        if not (math.isfinite(info.f_d) and info.f_d > 0):
            raise CosimError(f"the FMU {name} was exported with f_d = {info.f_d:g} N: a desired "
                             "contact force must be > 0; export it again with a positive --fd")
        if not math.isclose(info.f_d, config.f_d, rel_tol=1e-12):
            raise CosimError(f"the FMU {name} holds f_d = {info.f_d:g} N but the run's is "
                             f"{config.f_d:g} N; pass --fd {info.f_d:g}")


class ControllerSlave:
    """A force-controller FMU with inputs ``f_n`` and ``preview[1..Np]`` and output ``v_n``.

    Works with our PreviewForceController / LinearForceController FMUs and any FMU with the
    same variables (a user's own controller). ``Np`` is the number of preview inputs the FMU
    declares (0 for the linear controller).
    """

    def __init__(self, path: str | Path, instance_name: str = "controller") -> None:
        path = Path(path)
        if path.is_dir():
            raise CosimError(f"FMU {path} is a directory, not an .fmu file")
        if not path.is_file():
            raise CosimError(f"FMU file {path} does not exist")
        try:
            md = fmpy.read_model_description(str(path))
        except Exception as exc:  # fmpy raises several types for a broken file
            raise CosimError(f"{path} is not a readable FMU: {exc}") from exc
        self.info = read_fmu_info(md, path.name)
        self.fmi_version = self.info.fmi_version
        self.model_name = md.modelName
        self.path = path
        variables = {v.name: v for v in md.modelVariables}
        self.Np = self.info.preview_inputs
        sweep_orphaned_extractions()
        self._unzipdir = tempfile.mkdtemp(prefix=f"{EXTRACT_PREFIX}{os.getpid()}-")
        try:
            fmpy.extract(str(path), self._unzipdir)
            cls = FMU2Slave if self.fmi_version == 2 else FMU3Slave
            # fmpy keeps FMI 3's instantiationToken in ``guid``
            self._fmu = cls(guid=md.guid, unzipDirectory=self._unzipdir,
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
            self._fmu.instantiate()
        except Exception as exc:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            raise CosimError(f"cannot load FMU {path.name}: {exc}") from exc
        self._in_vr, n_in = self._input_refs(variables)
        # outputs by name: a missing e or u reads NaN, never another output's value
        self._out_vr = (ctypes.c_uint * 3)(*[variables[n].valueReference for n in self.info.outputs])
        self._n_out = len(self.info.outputs)
        self._all_out = self._n_out == len(OUTPUTS)
        self._in = (ctypes.c_double * n_in)()
        self._out = (ctypes.c_double * 3)()
        self._n_in = n_in
        self._started = False
        self._comp = self._fmu.component
        if self.fmi_version == 2:
            self._set = self._fmu.fmi2SetReal
            self._get = self._fmu.fmi2GetReal
            self._step = self._fmu.fmi2DoStep
        else:
            self._set = self._fmu.fmi3SetFloat64
            self._get = self._fmu.fmi3GetFloat64
            self._step = self._fmu.fmi3DoStep
            self._evt = ctypes.c_bool(False)
            self._term = ctypes.c_bool(False)
            self._early = ctypes.c_bool(False)
            self._last = ctypes.c_double(0.0)
        self._native = self._compiled_calls()

    def _compiled_calls(self) -> Any:
        """The compiled per-sample calls on this instance's buffers, or None for fmpy's path.

        None without the module, or for a subclass that overrides one of :data:`_HOOKS`. The
        functions are the FMU library's symbols fmpy loaded and calls (``fmu.dll``).
        """
        cls = type(self)
        if FmiCalls is None or any(getattr(cls, m) is not getattr(ControllerSlave, m)
                                   for m in _HOOKS):
            return None
        names = _SAMPLE_CALLS[self.fmi_version]
        fns = [ctypes.cast(getattr(self._fmu.dll, n), ctypes.c_void_p).value for n in names]
        outs = self.info.outputs
        slots = tuple(outs.index(n) if n in outs else -1 for n in OUTPUTS)
        return FmiCalls(self.fmi_version, *fns, self._comp, self._in_vr, self._n_in_vr, self._in,
                        self._n_in, self._out_vr, slots, self._out, FMICallException, names)

    def _input_refs(self, variables: dict) -> tuple[ctypes.Array, int]:
        vrs = [variables["f_n"].valueReference]
        if self.Np:
            if "preview" in variables:
                vrs.append(variables["preview"].valueReference)
            else:
                vrs += [variables[f"preview[{i + 1}]"].valueReference for i in range(self.Np)]
        n_values = 1 + self.Np
        arr = (ctypes.c_uint * len(vrs))(*vrs)
        self._n_in_vr = len(vrs)
        return arr, n_values

    # ------------------------------------------------------------------ lifecycle
    def start(self, t0: float) -> None:
        """Initialise (or re-initialise after a reset) at start time ``t0`` s."""
        try:
            if self._started:
                self._fmu.reset()
            if self.fmi_version == 2:
                self._fmu.setupExperiment(startTime=t0)
                self._fmu.enterInitializationMode()
            else:
                self._fmu.enterInitializationMode(startTime=t0)
            self._fmu.exitInitializationMode()
        except Exception as exc:
            raise CosimError(f"FMU {self.path.name} refused to initialise: {exc}") from exc
        self._started = True

    def set_inputs(self, f_n: float, preview: list[float] | tuple[float, ...] | None = None) -> None:
        """Set the measured normal force (N) and the previewed force errors (N)."""
        self._in[0] = f_n
        if self.Np:
            self._in[1:self.Np + 1] = preview[:self.Np]  # type: ignore[index]
        if self.fmi_version == 2:
            self._set(self._comp, self._in_vr, self._n_in, self._in)
        else:
            self._set(self._comp, self._in_vr, self._n_in_vr, self._in, self._n_in)

    def outputs(self) -> tuple[float, float, float]:
        """``(v_n, e, u)`` for the inputs just set (direct feedthrough); NaN for one it lacks."""
        if self.fmi_version == 2:
            self._get(self._comp, self._out_vr, self._n_out, self._out)
        else:
            self._get(self._comp, self._out_vr, self._n_out, self._out, self._n_out)
        if self._all_out:
            return self._out[0], self._out[1], self._out[2]
        got = dict(zip(self.info.outputs, self._out, strict=False))
        return got["v_n"], got.get("e", math.nan), got.get("u", math.nan)

    def exchange(self, f_n: float, preview: list[float] | tuple[float, ...] | None = None
                 ) -> tuple[float, float, float]:
        """:meth:`set_inputs` then :meth:`outputs`: ``(v_n, e, u)`` for these inputs."""
        native = self._native
        if native is not None and self._fmu.fmiCallLogger is None:
            return native.exchange(f_n, preview)
        self.set_inputs(f_n, preview)
        return self.outputs()

    def do_step(self, t: float, h: float) -> None:
        """Commit the sample(s) from ``t`` to ``t + h``."""
        native = self._native
        if native is not None and self._fmu.fmiCallLogger is None:
            native.step(t, h)
        elif self.fmi_version == 2:
            self._step(self._comp, t, h, 1)
        else:
            self._step(self._comp, t, h, 1, ctypes.byref(self._evt), ctypes.byref(self._term),
                       ctypes.byref(self._early), ctypes.byref(self._last))

    def terminate(self) -> None:
        """Terminate and free the instance, and delete the extracted files."""
        self._native = None  # its function pointers die with the library
        try:
            if self._started:
                self._fmu.terminate()
            self._fmu.freeInstance()
        except Exception:
            pass
        finally:
            try:
                self._fmu.freeLibrary()
            except Exception:
                pass
            shutil.rmtree(self._unzipdir, ignore_errors=True)

    def __enter__(self) -> ControllerSlave:
        return self

    def __exit__(self, *exc: object) -> None:
        self.terminate()
