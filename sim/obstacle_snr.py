"""python -m sim obstacles: the SNR of each obstacle's signal at its reference distance and the
distance each can be detected from, against the ground's (bench/results/obstacles.json).

SNR as Eq 22 for the ground (sim.noise.snr_db): 10 log10(A^2 / sigma_f^2), A the signal at the
reference distance minus its far value (sim.obstacles.signal), sigma_f the profile's filtered
state noise (filters.noise_sigma through the 1.8 Hz Butterworth). Detection distance: the
largest distance where |A(d)| reaches sigma_f (0 dB) and where it reaches one state bin
(state.bin_width). The torque has no noise in the profile, so no SNR is given for it.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from codegen.schema import (CommandParser, Params, UsageError, add_profile_arguments, load_truth, parse_changes,
                            run_command)
from sim import obstacles
from sim.noise import SNR_HEIGHT, filtered_std_ratio

ROOT = Path(__file__).resolve().parents[1]
OUT = "bench/results/obstacles.json"
FAR = 5.0          # m: the upper end of the detection search (every |signal| there is below 1e-3 N/kg)

#: each task's signal: (law in sim.obstacles.signal, what it is, reference distance from the profile)
SIGNALS = {
    "ground": ("ground", "F_ext,z/m, Eq 18", lambda p: SNR_HEIGHT),
    "ceiling": ("ceiling", "F_ext,z/m, Eq 2 per rotor", lambda p: SNR_HEIGHT),
    "wall": ("wall", "F_ext,y/m away from the wall", lambda p: p.wall.d_ref),
    "wall_down": ("wall_down", "F_ext,z/m near the wall", lambda p: p.wall.d_ref),
}


def sigma_f(p: Params) -> float:
    """Filtered state-noise std [N/kg] of the profile (sim.noise)."""
    return p.filters.noise_sigma * filtered_std_ratio(p.filters.noise_cutoff, p.episode.freq)


def reach(kind: str, p: Params, level: float, lo: float, hi: float = FAR) -> float | None:
    """Largest distance in [lo, hi] where |signal| >= level (|signal| falls with distance):
    bisection to 0.1 mm; None if not even at lo."""
    return reach_of(lambda d: abs(float(obstacles.signal(kind, d, p)[0])), level, lo, hi)


def reach_of(size, level: float, lo: float, hi: float = FAR) -> float | None:
    """Largest distance in [lo, hi] where size(d) >= level, size falling with distance (bisection
    to 0.1 mm); None if not even at lo."""
    f = lambda d: size(d) - level  # noqa: E731
    if f(lo) < 0:
        return None
    a, b = lo, hi
    while b - a > 1e-4:
        m = 0.5 * (a + b)
        a, b = (m, b) if f(m) >= 0 else (a, m)
    return round(a, 4)


def table(p: Params) -> dict:
    """The SNR / detection table of truth profile p (JSON-able)."""
    sf = sigma_f(p)
    bin_w = p.state.bin_width
    lows = {"ground": p.ground_effect.z_min, "ceiling": p.ceiling.c_min, "wall": p.wall.d_min,
            "wall_down": p.wall.d_min}
    rows = {}
    for name, (kind, what, ref) in SIGNALS.items():
        d = ref(p)
        a = float(obstacles.signal(kind, d, p)[0])
        rows[name] = {"signal": what, "ref_distance_m": d, "amplitude": round(a, 4),
                      "snr_db": round(10.0 * math.log10(a * a / sf ** 2), 2),
                      "detect_0db_m": reach(kind, p, sf, lows[name]),
                      "detect_bin_m": reach(kind, p, bin_w, lows[name])}
    tw = obstacles.wall_wrench(p.wall.d_ref, p, bearing=math.pi / 2)
    tc = obstacles.ceiling_wrench(SNR_HEIGHT, p, theta=math.radians(5.0))
    return {"profile": Path(p.source).name, "sigma_f": round(sf, 4), "bin_width": bin_w, "signals": rows,
            "torques": {"wall_tau_x_at_d_ref": round(float(tw.tx[0]), 4),
                        "ceiling_tau_y_at_0.15m_pitch_5deg": round(float(tc.ty[0]), 4),
                        "snr": "none: the profile has no torque noise"}}


def _main(argv: list[str] | None) -> int:
    ap = CommandParser(prog="python -m sim obstacles", description=__doc__.split("\n\n")[0])
    add_profile_arguments(ap)
    ap.add_argument("--truth", default=None, metavar="NAME|PATH",
                    help="the true vehicle and world (default <params>_truth; --overlay and --set apply to it)")
    ap.add_argument("--out", default=str(ROOT / OUT), help=f"JSON to write (default {OUT})")
    args = ap.parse_args(argv)
    truth = load_truth(args.params, args.truth)
    for o in args.overlays:
        truth = truth.overlay(o)
    changes = parse_changes(args.set_)
    t = table(truth.replace(**changes) if changes else truth)
    out = Path(args.out)
    if not out.parent.is_dir():
        raise UsageError(f"--out {out}: folder {out.parent} does not exist; create it or choose another path")
    out.write_text(json.dumps(t, indent=1) + "\n")
    print(json.dumps(t, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point; bad input prints one line and returns 2."""
    return run_command(_main, argv)


def far_values(p: Params) -> dict:
    """|signal| at FAR for every law (the search's upper end lies beyond every detection)."""
    return {k: abs(float(obstacles.signal(v[0], FAR, p)[0])) for k, v in SIGNALS.items()}


if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.exit(main())
