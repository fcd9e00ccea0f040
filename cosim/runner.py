"""One run end to end: design → FMU → world → master → CSV table and sidecar JSON.

The sample period has one owner: the master's ``RunConfig.T`` (the robot controller's period).
The design's arm model (a plant file's ``T``, here) and a user FMU (its ``T`` parameter, else its
default experiment's step: :func:`cosim.fmu_slave.check_compatible`) must agree with it; a
mismatch is refused before any run, since a controller designed or stepped at another period
would run, and lie, at this one.
"""

from __future__ import annotations

import functools
import json
import math
import platform
import subprocess
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

from bullet_scene.workpieces import make_workpiece
from controllers.errors import CosimError
from controllers.plant import ArmModel
from controllers.presets import DesignPair, design_pair
from cosim.atomic import write_json_atomic
from cosim.config import RunConfig
from cosim.designs import load_plant_file
from cosim.fmu_slave import ControllerSlave, check_compatible
from cosim.inputs import INPUT_FIELDS, file_sha256, input_files
from cosim.master import RunResult, run_loop
from cosim.outputs import check_output_file, refuse_overlap
from cosim.table import AtomicCsvWriter, columns_for
from cosim.world import ModelWorld, World

__all__ = ["arm_record", "check_outputs", "check_period", "design_for", "execute", "fmu_for",
           "force_noise_for", "make_world", "project_provenance", "sidecar_path"]


def design_for(config: RunConfig) -> DesignPair:
    """The design pair a run uses (the paper preset unless ``plant`` names a file)."""
    arm = None if config.plant == "paper" else load_plant_file(config.plant)
    return design_pair(arm, rho=config.rho, Np=config.Np, f_d=config.f_d, Kt=config.Kt)


def fmu_for(config: RunConfig, pair: DesignPair) -> Path:
    """The FMU to run: the user's ``--fmu`` or our exported one (cached by design digest)."""
    if config.fmu is not None:
        return Path(config.fmu)
    from fmus.export import cached_fmu

    design = pair.preview if config.controller == "preview" else pair.linear
    return Path(cached_fmu(design, config.fmi_version))


def make_world(config: RunConfig, arm: ArmModel, gui: bool = False, pybullet: Any = None,
               wrap_part: Callable[[str, Any], Any] | None = None) -> World:
    """The pybullet scene (``world="bullet"``) or the design-model world (``"model"``).

    ``gui`` opens the pybullet scene in the GUI window (see :func:`cosim.gui.check_gui`).
    ``pybullet``: the pybullet API the scene calls through (default the module itself; a
    proxy with the same functions, e.g. :class:`cosim.bench.CallRecorder`) and ``wrap_part``
    (a wrapper of the scene's arm controller and contact, e.g. the breakdown's timers): the
    scene's hooks (see :class:`~bullet_scene.scene.Scene`), not for the model.
    """
    if config.world == "model":
        from bullet_scene.scene import DEFAULT_EDGE_ORIGIN, DEFAULT_EDGE_YAW

        wp = make_workpiece(config.contour, config.smoothing_mm,
                            corner_radius=config.corner_radius).transformed(
            DEFAULT_EDGE_ORIGIN, DEFAULT_EDGE_YAW)
        radius = {} if config.roller_radius is None else {"roller_radius": config.roller_radius}
        return ModelWorld(wp, arm, config.Kt, noise=config.white_noise, preview_noise=config.preview_noise,
                          seed=config.seed, force_noise=force_noise_for(config), **radius)
    from cosim.bullet_world import BulletWorld

    return BulletWorld(config, arm, gui=gui, pybullet=pybullet, wrap_part=wrap_part)


def force_noise_for(config: RunConfig):
    """The wrist-sensor model factory of a run (None: the worlds' white noise of ``noise`` N)."""
    from bullet_scene.force_noise import force_noise_factory

    return force_noise_factory(config.noise_model, T=config.T, full_scale=config.sensor_full_scale,
                               noise_counts=config.sensor_noise_counts, stage=config.sensor_filter)


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("contour-cosim", "numpy", "scipy", "pybullet", "fmpy", "pandas"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "unknown"
    return out


def arm_record(config: RunConfig) -> dict | None:
    """The arm a run used, for the sidecar: its name and its parameter file's SHA-256."""
    if config.world == "model":
        return None
    if config.arm == "ideal":
        return {"name": "ideal", "params_file": None, "sha256": None}
    from bullet_scene.arm_params import DEFAULT_PARAMS_FILE, params_digest

    path = Path(config.arm_params) if config.arm_params else DEFAULT_PARAMS_FILE
    return {"name": "physical", "params_file": str(path), "sha256": params_digest(path)}


@functools.cache
def project_provenance() -> dict[str, str | bool | None]:
    """The project's version and, when it runs from a git checkout, the commit.

    Returns ``{"version", "git_commit", "git_dirty"}``; the git fields are ``None`` outside a
    checkout or without git. Never raises: a run does not fail for want of provenance.
    """
    from cosim.cli import package_version

    out: dict[str, str | bool | None] = {"version": package_version(), "git_commit": None,
                                         "git_dirty": None}
    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():  # a worktree has a .git file, a clone a directory
        return out
    try:
        def git(*args: str) -> str:
            return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                                  timeout=10, check=True).stdout.strip()

        commit = git("rev-parse", "HEAD")
        out["git_commit"] = commit if len(commit) == 40 else None
        out["git_dirty"] = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError, ValueError):
        pass
    return out


def sidecar_path(table: Path) -> Path:
    """The JSON beside a run table."""
    return table.with_suffix(".json")


def check_outputs(config: RunConfig, out: str | Path) -> Path:
    """Refuse a table path (or its sidecar) that cannot be written or would destroy an input."""
    table = check_output_file(out, "--out")
    side = sidecar_path(table)
    if side == table:
        raise CosimError(f"--out {table}: the sidecar JSON would overwrite the table itself; "
                         "give the table a .csv name")
    check_output_file(side, "the sidecar")
    inputs = {INPUT_FIELDS[f]: p for f, p in input_files(config).items()}
    refuse_overlap({"--out": table, "its sidecar": side}, inputs)
    return table


def check_period(config: RunConfig, pair: DesignPair) -> None:
    """Refuse a design period that differs from the master's ``T`` (one owner of T; a user
    FMU's period is checked against it by :func:`cosim.fmu_slave.check_compatible`)."""
    T = config.T
    if not math.isclose(pair.arm.T, T, rel_tol=1e-9, abs_tol=0.0):
        what = f"the plant file {config.plant}" if config.plant != "paper" else "the paper's arm"
        raise CosimError(f"{what} has T = {pair.arm.T:g} s but the run samples every "
                         f"T = {T:g} s; give a plant identified at T = {T:g} s")


def execute(config: RunConfig, out: str | Path | None = None, *, gui: bool = False) -> RunResult:
    """Run one co-simulation; write the table ``out`` (CSV) and its sidecar JSON if given.

    ``gui`` shows the pybullet world in its GUI window while it runs (the table is the same).

    Everything is validated and built before the first line is written; the table and the
    sidecar appear only when the run has finished (atomically), so a failed or interrupted
    run leaves no partial file.
    """
    if out is not None:
        out = check_outputs(config, out)  # before any work
    # unknown contour, bad contour file or corner radius: fail before any work
    make_workpiece(config.contour, config.smoothing_mm, corner_radius=config.corner_radius)
    pair = design_for(config)
    check_period(config, pair)
    fmu = fmu_for(config, pair)
    fmu_hash = file_sha256(fmu)
    slave = ControllerSlave(fmu)
    try:
        check_compatible(slave.info, config, fmu.name)  # before the world is built
        world = make_world(config, pair.arm, gui=gui)
        try:
            if out is None:
                return run_loop(config, world, slave)
            with AtomicCsvWriter(out, columns_for(config.Np)) as writer:
                result = run_loop(config, world, slave, writer.write)
                path = writer.commit()
                design = pair.preview if slave.Np else pair.linear
                # a user's FMU: the version is the FMU's, and the design is not ours to state
                recorded = config if config.fmu is None else \
                    config.with_(fmi_version=slave.info.fmi_version)
                write_json_atomic(sidecar_path(path), {
                    "config": recorded.to_dict(),
                    "design": None if config.fmu else json.loads(design.to_json()),
                    "fmu": {"path": str(fmu), "sha256": fmu_hash, **slave.info.to_dict()},
                    "arm": arm_record(config),
                    "versions": _versions(),
                    "project": project_provenance(),
                    "summary": result.summary,
                    "columns": columns_for(config.Np),
                })
            return result
        finally:
            world.close()
    finally:
        slave.terminate()
