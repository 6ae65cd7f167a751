"""python -m codegen fit {ground-effect,rotor-gains,drag,inertia,yaw-gains} LOG... [options]

Each subcommand reads CSV measurement logs (columns of codegen.columns, or
named with the column options), prints the fitted parameters with standard
errors and the residual RMS, and with --out writes a copy of the profile
(--params) with the fitted keys replaced. Exit codes: 0 fitted; 2 a bad log,
profile or option (missing column, too few rows, NaN rows, heights out of
range or without spread), or a fit that did not converge, whose equations are
singular or whose result is not finite — one line on stderr, nothing written.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from codegen.fits import FitError, FitResult
from codegen.logio import LogError, read_log
from codegen.schema import (CommandParser, ParamError, Params, UsageError, add_profile_arguments, integer, number,
                            profile_from_args)

EXIT_BAD_INPUT = 2
#: |value| above this in a log column is no measurement (a 1e300 column overflows every fit)
MAX_ABS_SAMPLE = 1e9


def _common(ap: argparse.ArgumentParser, filtered: bool = True) -> None:
    add_profile_arguments(ap)   # the profile the constants come from, and that --out updates
    ap.add_argument("--out", metavar="PARAMS.toml", help="write the profile with the fitted keys replaced here")
    ap.add_argument("--freq", type=number(1, 1e5), default=None,
                    help="sample rate of the log in Hz (default: the profile's episode.freq, 512)")
    ap.add_argument("--t0", type=number(0, 1e6), default=None, help="use rows from this time on [s from the first row]")
    ap.add_argument("--t1", type=number(0, 1e6), default=None, help="use rows up to this time [s from the first row]")
    if filtered:
        ap.add_argument("--cutoff", type=number(1e-3, 1e4), default=None,
                        help="Butterworth low-pass cut-off in Hz, 4th order, zero-phase "
                             "(default: the profile's filters.imu_cutoff, 3 Hz; 0 = no filter)")
        ap.add_argument("--trim", type=number(0, 1e3), default=0.25,
                        help="seconds dropped at each end after filtering (default 0.25)")
        ap.add_argument("--column", action="append", default=[], metavar="NAME=LOGCOLUMN",
                        help="read column NAME of codegen.columns (acc_z, p, rpm_1, ...) from LOGCOLUMN of "
                             "the log, e.g. --column 'rpm_1=Motorspeed 1 (NW)'; repeatable")


def build_parser() -> argparse.ArgumentParser:
    ap = CommandParser(prog="python -m codegen fit",
                       description="Fit vehicle parameters from measurement logs (van Dam & van Kampen "
                                   "2020, Eq 10-18). Exit 2: bad input or no fit (one line); "
                                   "nothing is written then.")
    sub = ap.add_subparsers(dest="fit", metavar="{ground-effect,rotor-gains,drag,inertia,yaw-gains}")
    sub.required = True

    g = sub.add_parser("ground-effect", help="Eq 18 from a descent log (TRF, physical bounds), Fig 4",
                       description="Fit Eq 18 (ground effect, four rotor images + fountain + bias) to the "
                                   "estimated F_ext,z/m against height, by Trust Region Reflective least "
                                   "squares with bounds R 0.01..0.3 m, d, b 0.05..0.6 m, Kb 0..3, e -1..1 N/kg.")
    g.add_argument("log", help="descent log (CSV)")
    g.add_argument("--height-column", default="z",
                   help="column with the height above the obstacle in m, up positive (default z; the authors' "
                        "module: 'ENU position z')")
    g.add_argument("--force-column", default="f_ext_z",
                   help="column with F_ext,z/m in N/kg (default f_ext_z; the authors' module: F_ext_onboard_est)")
    g.add_argument("--zmin", type=number(0, 50), default=0.03, help="lowest height used [m] (default 0.03)")
    g.add_argument("--zmax", type=number(0, 50), default=1.5, help="highest height used [m] (default 1.5)")
    g.add_argument("--delay-samples", type=integer(0, 10**6), default=0,
                   help="pair each force with the height this many rows earlier (the onboard filter delays "
                        "the estimate by about 140 ms = 72 rows at 512 Hz; default 0)")
    g.add_argument("--figure", metavar="FIG4.png", help="draw Fig 4 (data, Eq 18 fit, Eq 1) to this PNG")
    g.add_argument("--max-nfev", type=integer(1, 10**6), default=None, help="limit on function evaluations per start")
    _common(g, filtered=False)

    r = sub.add_parser("rotor-gains", help="k_i/m from a hover (Eq 10, Eq 11)",
                       description="Rotor thrust gain k/m (Eq 10, equal gains; written to vehicle.k_over_m) "
                                   "and k_i/m (Eq 11, equal thrust; printed) from a hover log.")
    r.add_argument("log", help="hover log (CSV)")
    _common(r)

    d = sub.add_parser("drag", help="kD_z from an up-and-down flight (Eq 12, F_ext = 0); --axis x/y: kD_x, kD_y",
                       description="Vertical drag kD_z: F_drag,z/m from Eq 12 with F_ext = 0, fitted to "
                                   "-kD_z w|w| by linear least squares; --axis x (y): kD_x (kD_y) from a "
                                   "forward-backward (sideways) flight, Eq 13 (14) fitted to -kD u|u| (-kD v|v|).")
    d.add_argument("log", help="up-and-down log (CSV)")
    d.add_argument("--k-over-m", type=number(1e-12, 1), default=None,
                   help="rotor gain k/m (default: the profile's vehicle.k_over_m)")
    d.add_argument("--offset", action="store_true", help="fit a constant offset as well")
    d.add_argument("--axis", choices=("z", "x", "y"), default="z", help="which drag (default z, Eq 12)")
    _common(d)

    i = sub.add_parser("inertia", help="Ixx/m, Iyy/m from a pitch and a roll manoeuvre (Eq 15/16)",
                       description="Ixx/m (roll log, Eq 15) and Iyy/m (pitch log, Eq 16) with tau_ext = 0, "
                                   "using k/m and the arm lengths of the profile.")
    i.add_argument("pitch", help="pitch manoeuvre log (CSV)")
    i.add_argument("roll", help="roll manoeuvre log (CSV)")
    i.add_argument("--k-over-m", type=number(1e-12, 1), default=None,
                   help="rotor gain k/m (default: the profile's vehicle.k_over_m)")
    _common(i)

    y = sub.add_parser("yaw-gains", help="l_i/Izz from a yaw manoeuvre (Eq 17)",
                       description="Rotor torque gain l/Izz (equal l_i) from a yaw log, Eq 17 with "
                                   "tau_ext,z = 0.")
    y.add_argument("log", help="yaw manoeuvre log (CSV)")
    _common(y)
    return ap


def _window(log: Mapping[str, np.ndarray], fs: float, t0: float | None, t1: float | None,
            path: str) -> dict[str, np.ndarray]:
    n = len(next(iter(log.values())))
    i0 = 0 if t0 is None else max(int(np.ceil(t0 * fs)), 0)
    i1 = n if t1 is None else min(int(np.floor(t1 * fs)) + 1, n)
    if i1 <= i0:
        raise LogError(f"{path}: the window --t0 {t0} --t1 {t1} s holds no rows (the log is {n / fs:.3g} s long)")
    return {k: v[i0:i1] for k, v in log.items()}


def _renames(items: Sequence[str]) -> dict[str, str]:
    out = {}
    for item in items:
        name, sep, col = item.partition("=")
        if not sep or not name.strip() or not col.strip():
            raise LogError(f"--column {item!r}: expected NAME=LOGCOLUMN, e.g. 'rpm_1=Motorspeed 1 (NW)'")
        out[name.strip()] = col.strip()
    return out


def _read(path: str, required: Sequence[str], fs: float, args: argparse.Namespace,
          contiguous: bool = True) -> dict[str, np.ndarray]:
    ren = _renames(getattr(args, "column", []))
    log = read_log(path, required=[ren.get(c, c) for c in required], min_rows=2)
    for name, col in ren.items():
        log[name] = log[col]
    for c in required:
        big = np.flatnonzero(np.abs(log[c]) > MAX_ABS_SAMPLE)
        if big.size:
            raise LogError(f"{path}: column {c!r} holds {log[c][big[0]]:.3g} at line {big[0] + 2}, no "
                           f"measurement is that large (|x| <= {MAX_ABS_SAMPLE:g}); check the column and its unit")
    if contiguous and "tick" in log and len(log["tick"]) > 1:
        gaps = np.flatnonzero(np.diff(log["tick"]) != 1)
        if gaps.size:
            raise LogError(f"{path}: ticks are not consecutive (first jump at line {gaps[0] + 3}); the filtered fits "
                           "need an evenly sampled log — cut it into contiguous pieces")
    return _window(log, fs, args.t0, args.t1, path)


def _note(args: argparse.Namespace, logs: Sequence[str], res: FitResult) -> str:
    keys = ", ".join(f"{s}.{k}" for s, k in res.values)
    names = " ".join(Path(x).name for x in logs)
    return f"{keys} fitted by `python -m codegen fit {args.fit}` from {names}"


def _run(args: argparse.Namespace) -> int:
    prof: Params = profile_from_args(args)
    fs = float(args.freq) if args.freq else float(prof.episode.freq)
    if fs <= 0:
        raise LogError(f"--freq {fs}: the sample rate must be positive")
    fc = getattr(args, "cutoff", None)
    fc = float(prof.filters.imu_cutoff) if fc is None else float(fc)
    figure_done = None
    if args.fit == "ground-effect":
        from codegen.fits import ground_effect as ge
        log = _read(args.log, [args.height_column, args.force_column], fs, args, contiguous=False)
        z, f = ge.select(log[args.height_column], log[args.force_column], args.zmin, args.zmax,
                         args.log, args.delay_samples)
        fit = ge.fit_ground_effect(z, f, rotor_radius=float(prof.vehicle.rotor_radius), max_nfev=args.max_nfev)
        res, logs = fit.result, [args.log]
    elif args.fit == "rotor-gains":
        from codegen.fits.rotor_gains import REQUIRED, fit_rotor_gains
        log = _read(args.log, REQUIRED, fs, args)
        res, logs = fit_rotor_gains(log, fs, fc, args.trim, args.log), [args.log]
    elif args.fit == "drag" and args.axis != "z":
        from codegen.fits.drag import REQUIRED_XY, fit_drag_horizontal
        log = _read(args.log, REQUIRED_XY[args.axis], fs, args)
        res, logs = fit_drag_horizontal(log, args.axis, fs, fc, args.trim, args.offset, args.log), [args.log]
    elif args.fit == "drag":
        from codegen.fits.drag import REQUIRED, fit_drag
        log = _read(args.log, REQUIRED, fs, args)
        k = float(prof.vehicle.k_over_m) if args.k_over_m is None else args.k_over_m
        res, logs = fit_drag(log, k, fs, fc, args.trim, args.offset, args.log), [args.log]
    elif args.fit == "inertia":
        from codegen.fits.inertia import REQUIRED_PITCH, REQUIRED_ROLL, fit_inertia
        pitch = _read(args.pitch, REQUIRED_PITCH, fs, args)
        roll = _read(args.roll, REQUIRED_ROLL, fs, args)
        k = float(prof.vehicle.k_over_m) if args.k_over_m is None else args.k_over_m
        res = fit_inertia(pitch, roll, k, float(prof.vehicle.arm_x), float(prof.vehicle.arm_y), fs, fc,
                          args.trim, args.pitch, args.roll)
        logs = [args.pitch, args.roll]
    else:
        from codegen.fits.yaw_gains import REQUIRED, fit_yaw_gains
        log = _read(args.log, REQUIRED, fs, args)
        res, logs = fit_yaw_gains(log, fs, fc, args.trim, args.log), [args.log]
    res.check()
    print(res.report())
    if args.out:
        from codegen.paramsfile import update_params
        update_params(prof, res.values, args.out, _note(args, logs, res))
        print(f"wrote {args.out}")
    if args.fit == "ground-effect" and args.figure:
        figure_done = ge.plot_fig4(fit, args.figure, title=f"Ground effect, {Path(args.log).name} (Fig 4)")
        print(f"wrote {figure_done}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m codegen fit`; returns the exit code."""
    argv = sys.argv[1:] if argv is None else argv
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2)
        return int(exc.code or 0)
    try:
        return _run(args)
    except (LogError, ParamError, UsageError, FitError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"error: cannot write {exc.filename or args.out}: {exc.strerror or exc}; nothing was written, "
              "choose another --out / --figure or free space", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
