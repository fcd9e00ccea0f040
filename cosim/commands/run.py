"""``cosim run``: one co-simulation run to a CSV table (and a sidecar JSON)."""

from __future__ import annotations

import argparse
import math

from controllers.errors import CosimError
from controllers.paper import PAPER_NP, PAPER_RHO
from cosim.config import DEFAULT_WHITE_NOISE, RunConfig
from cosim.normal_estimator import KINDS


def add_run_options(p: argparse.ArgumentParser) -> None:
    """Options that define a run (shared with ``cosim sweep``)."""
    p.add_argument("--contour", default="straight",
                   help="straight, step, step-concave, curved, curved-concave, or a CSV file (mm)")
    p.add_argument("--controller", choices=("preview", "linear"), default="preview")
    p.add_argument("--np", dest="Np", type=int, default=PAPER_NP, help=f"preview length (default {PAPER_NP})")
    p.add_argument("--rho", type=float, default=PAPER_RHO, help=f"rho = Q/R (default {PAPER_RHO:g})")
    p.add_argument("--noise", type=float, default=None,
                   help="--noise-model white: force-sensor noise std per axis, N "
                   f"(default {DEFAULT_WHITE_NOISE})")
    p.add_argument("--lookahead", choices=("tangent", "predicted"), default=RunConfig.lookahead,
                   help="preview centres along the current tangent (default) or along the tool's "
                   "path predicted by the arm model from the planned tangential set-points")
    p.add_argument("--noise-model", choices=("white", "jr3"), default=RunConfig.noise_model,
                   help="wrist-sensor model: jr3 (a JR3-style sensor of the paper's era read through "
                   "its DSP filter: --sensor-* options; the default) or white (--noise N per axis "
                   "per reading)")
    p.add_argument("--sensor-full-scale", type=float, default=RunConfig.sensor_full_scale,
                   help="jr3: force full scale, N; one count = FS/16384 "
                   f"(default {RunConfig.sensor_full_scale:g})")
    p.add_argument("--sensor-noise-counts", type=float, default=RunConfig.sensor_noise_counts,
                   help="jr3: gauge noise std on the raw 8 kHz stream, counts "
                   f"(default {RunConfig.sensor_noise_counts:g})")
    p.add_argument("--sensor-filter", type=int, default=RunConfig.sensor_filter,
                   help="jr3: DSP filter stage read, 0 (none) .. 6; 3 = 31.25 Hz (default "
                   f"{RunConfig.sensor_filter})")
    p.add_argument("--preview-noise", type=float, default=0.0, help="preview-sensor noise std, mm")
    p.add_argument("--friction", type=float, default=0.0,
                   help="sliding Coulomb friction coefficient of the roller on the edge (default 0)")
    p.add_argument("--roller-friction", type=float, default=None,
                   help="rolling roller's tangential/normal force ratio: rolling resistance plus "
                   "the bearing's friction moment at the rim (default: the published estimate "
                   "0.0019 in the pybullet world, 0 in the design-model world, whose plant has "
                   "no tangential force; 0 with --friction)")
    p.add_argument("--corner-radius", type=float, default=0.0,
                   help="rounding radius of the step's corner, mm (step contours; default 0: sharp)")
    p.add_argument("--normal-filter", type=float, default=0.0,
                   help="time constant of a low-pass on the force used for the normal, s "
                   "(default 0: n = f/|f| of each sample, as in the paper)")
    p.add_argument("--normal-estimator", choices=KINDS, default=None,
                   help="how the contact normal is estimated: per-sample n = f/|f| (the default), "
                   "low-pass (the force low-passed, time constant --normal-filter; the default when "
                   "--normal-filter is given) or balanced (low-pass with the time constant that "
                   "balances lag on the contour's sharpest curve against the force noise); see "
                   "cosim/normal_estimator.py")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--fd", type=float, default=RunConfig.f_d,
                   help=f"desired force, N (default {RunConfig.f_d})")
    p.add_argument("--plant", default="paper", help="'paper' or a plant JSON file (the design's arm)")
    p.add_argument("--fmi", dest="fmi_version", type=int, choices=(2, 3), default=2,
                   help="FMI version of the exported FMU (default 2)")
    p.add_argument("--fmu", default=None, help="run this controller FMU instead of exporting ours")
    p.add_argument("--roller-radius", type=float, default=None,
                   help="roller radius, mm (--world model only; the robot's tool has 10 mm)")
    p.add_argument("--world", choices=("bullet", "model"), default="bullet",
                   help="bullet: the pybullet PUMA 560 (default); model: the design model A(z)")
    p.add_argument("--start-mm", type=float, default=RunConfig.start_s * 1e3,
                   help="arc length where following starts (approach and settle there), mm "
                   f"(default {RunConfig.start_s * 1e3:g})")
    p.add_argument("--stop-mm", type=float, default=None,
                   help="arc length where following stops, mm (default: the end of the contour less "
                   f"{RunConfig.end_margin * 1e3:g} mm)")
    p.add_argument("--smoothing-mm", type=float, default=None,
                   help="fit a smoothing spline about this far from a CSV contour's points, mm "
                   "(default: the polyline as given)")
    add_arm_options(p)


def add_arm_options(p: argparse.ArgumentParser) -> None:
    """``--arm`` and ``--arm-params`` (shared by run, sweep, reproduce, scene-check, sysid)."""
    p.add_argument("--arm", choices=("physical", "ideal"), default="physical",
                   help="physical: the PUMA's drives (rotor inertia, gears, friction) under a "
                   "joint servo (default); ideal: eq. (17) imposed over a stiff servo")
    p.add_argument("--arm-params", default=None, metavar="FILE",
                   help="the physical arm's parameter file (default: the calibrated one shipped "
                   "with the package; see cosim calibrate-arm)")


def _check_mm(option: str, value: float | None, unit: str, zero_ok: bool) -> None:
    """Refuse a bad millimetre option in the command line's own unit (RunConfig speaks SI)."""
    if value is None:
        return
    ok = math.isfinite(value) and (value >= 0 if zero_ok else value > 0)
    if not ok:
        raise CosimError(f"{option} must be a finite number {'>=' if zero_ok else '>'} 0 {unit}, "
                         f"got {value:g}")


def _white_noise(args: argparse.Namespace) -> float:
    """``--noise``: the white model's level; refused with the jr3 model, which has its own."""
    if args.noise is not None and args.noise_model != "white":
        raise CosimError(f"--noise {args.noise:g} is the white noise model's level, but the noise "
                         f"model is {args.noise_model}: add --noise-model white (or use --sensor-* "
                         "for the jr3 model)")
    return args.noise  # None: the model's own (RunConfig resolves it)


def config_from_args(args: argparse.Namespace, **override: object) -> RunConfig:
    """A :class:`RunConfig` from parsed options (speeds in mm/s on the command line)."""
    _check_mm("--preview-noise", args.preview_noise, "mm", zero_ok=True)
    _check_mm("--roller-radius", args.roller_radius, "mm", zero_ok=False)
    _check_mm("--corner-radius", args.corner_radius, "mm", zero_ok=True)
    _check_mm("--speed", getattr(args, "speed", None), "mm/s", zero_ok=False)
    _check_mm("--start-mm", args.start_mm, "mm", zero_ok=True)
    _check_mm("--stop-mm", args.stop_mm, "mm", zero_ok=False)
    _check_mm("--smoothing-mm", args.smoothing_mm, "mm", zero_ok=False)
    if args.stop_mm is not None and args.stop_mm <= args.start_mm:
        raise CosimError(f"--stop-mm {args.stop_mm:g} must lie beyond --start-mm {args.start_mm:g}")
    noise = _white_noise(args)
    kw = dict(
        contour=args.contour, controller=args.controller, Np=args.Np, rho=args.rho,
        noise=noise, preview_noise=args.preview_noise * 1e-3, friction=args.friction,
        roller_friction=args.roller_friction, corner_radius=args.corner_radius * 1e-3,
        seed=args.seed, f_d=args.fd, plant=args.plant, fmi_version=args.fmi_version, fmu=args.fmu,
        world=args.world, normal_filter=args.normal_filter, normal_estimator=args.normal_estimator,
        noise_model=args.noise_model, arm=args.arm, arm_params=args.arm_params,
        lookahead=args.lookahead,
        sensor_full_scale=args.sensor_full_scale, sensor_noise_counts=args.sensor_noise_counts,
        sensor_filter=args.sensor_filter,
        roller_radius=None if args.roller_radius is None else args.roller_radius * 1e-3,
        start_s=args.start_mm * 1e-3, stop_s=None if args.stop_mm is None else args.stop_mm * 1e-3,
        contour_smoothing=None if args.smoothing_mm is None else args.smoothing_mm * 1e-3,
    )
    if getattr(args, "speed", None) is not None:
        kw["speed"] = args.speed * 1e-3
    if getattr(args, "duration", None) is not None:
        kw["duration"] = args.duration
    kw.update(override)
    return RunConfig(**kw)  # type: ignore[arg-type]


def add_parser(sub: argparse._SubParsersAction, name: str) -> None:
    """Register ``cosim run``."""
    p = sub.add_parser(name, help="one co-simulation run to a CSV table",
                       description="Co-simulate the controller FMU with the PUMA 560 scene: approach, "
                       "settle on f_d, follow the edge at the tangential speed. Writes RUN.csv (one row "
                       "per sample) and RUN.json (configuration, versions, summary).")
    add_run_options(p)
    p.add_argument("--speed", type=float, default=20.0, help="tangential speed, mm/s (default 20)")
    p.add_argument("--duration", type=float, default=None,
                   help="longest following time, s (default: to the end of the contour)")
    p.add_argument("--out", required=True, help="output CSV table")
    p.add_argument("--master", choices=("ours", "libcosim"), default="ours",
                   help="ours: our Gauss-Seidel master (the paper's loop, default); libcosim: export "
                   "the system (plant FMU + controller FMU, OUT.system/) and run it in OSP libcosim")
    p.add_argument("--schedule", choices=("jacobi", "paper"), default=None,
                   help="with --master libcosim: jacobi (plain fixed step, one-sample delay; default) "
                   "or paper (half-step plant and latched controller: the paper's loop)")
    p.add_argument("--gui", action="store_true",
                   help="watch the run in the pybullet GUI window (needs a display; --world bullet)")
    p.add_argument("--video", default=None, metavar="FILE.mp4|FILE.gif",
                   help="after the run, render it from its table to a video (offscreen; the table "
                   "is the same with or without)")
    p.add_argument("--video-fps", type=float, default=None,
                   help="video frame rate, 1/s (default 25 for MP4, 10 for GIF)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute the run and print its summary."""
    from cosim.runner import execute

    config = config_from_args(args)
    if args.video is not None:
        from cosim.video import check_video_path

        check_video_path(args.video, args.video_fps)
    if args.gui and getattr(args, "master", "ours") == "libcosim":
        raise CosimError("--gui shows our master's pybullet world; it does not apply to --master libcosim")
    if args.gui:
        from cosim.gui import check_gui

        check_gui(config)
    if getattr(args, "master", "ours") == "libcosim":
        _run_libcosim(config, args)
    else:
        if getattr(args, "schedule", None) is not None:
            raise CosimError("--schedule applies to --master libcosim only (our master is the paper's loop)")
        result = execute(config, args.out, gui=args.gui)
        s = result.summary
        line = (f"{args.out}: {config.controller} on {config.contour} at {config.speed * 1e3:g} mm/s: "
                f"{result.end_reason}")
        if s.get("follow_samples"):
            line += (f"; rms force error {s['rms_force_error_N']:.3f} N, peak "
                     f"{s['peak_force_error_N']:.3f} N, {100 * s['fraction_outside_band']:.1f} % outside "
                     "[9.5, 13] N")
        print(line)
    if args.video is not None:  # from the table, whichever master wrote it
        from cosim.video import render_video

        n = render_video(args.out, args.video, fps=args.video_fps)
        print(f"{args.video}: {n} frames")
    return 0  # a run that stopped early is a result (its reason is in the table), not an error


def _run_libcosim(config: RunConfig, args: argparse.Namespace) -> int:
    """``--master libcosim``: the exported system in OSP libcosim (:mod:`cosim.libcosim_master`)."""
    from cosim.libcosim_master import execute_libcosim

    schedule = args.schedule or "jacobi"
    s = execute_libcosim(config, args.out, schedule)
    line = (f"{args.out}: {config.controller} on {config.contour} at {config.speed * 1e3:g} mm/s, "
            f"libcosim ({schedule}): {s['end_reason']}")
    if s.get("follow_samples"):
        line += (f"; rms force error {s['rms_force_error']:.3f} N, peak {s['peak_force_error']:.3f} N, "
                 f"{100 * s['fraction_outside_band']:.1f} % outside [9.5, 13] N")
    print(line)
    return 0
