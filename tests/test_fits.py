"""Parameter fits (codegen.fits): recover known parameters from synthetic logs built
from the paper's equations, refuse bad logs, write nothing when a fit fails."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from codegen.fits import RPM_TO_RAD_S
from codegen.fits.cli import main as fit_main
from codegen.fits.ground_effect import eq1, eq18, fit_ground_effect
from codegen.logio import read_log, write_log
from codegen.schema import load_params

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable
FS = 512.0
G = 9.81
TRUE_GE = (0.05, 0.181, 0.253, 0.474, -0.150)  # the paper's Bebop 1 Eq 18 fit (section III.D)
K_OVER_M = 3.7352e-6
KD_Z = 0.27106224
ARM = 0.0905
IXX, IYY = 4.0e-3, 6.0e-3
L_OVER_IZZ = 2.0e-5

# check values of Eq 18 with the paper's fit, computed independently of this code
CHECK_TABLE = {0.05: -1.068, 0.10: -0.549, 0.15: -0.397, 0.20: -0.316,
               0.25: -0.267, 0.30: -0.236, 0.50: -0.184, 1.00: -0.159}


# ---------------------------------------------------------------- synthetic logs

def _state_noise(n: int, rng: np.random.Generator, sigma: float = 1.392) -> np.ndarray:
    """The paper's state noise: normal, 2nd-order Butterworth at 1.8 Hz (std ~0.12 N/kg)."""
    sos = signal.butter(2, 1.8, fs=FS, output="sos")
    return signal.sosfilt(sos, rng.normal(0.0, sigma, n + 2000))[2000:]


def descent(n_descents: int = 1, sigma: float = 1.392, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    z1 = np.arange(1.2, 0.03, -0.3 / FS)
    z = np.tile(z1, n_descents)
    rng = np.random.default_rng(seed)
    f = eq18(z, *TRUE_GE) + (_state_noise(len(z), rng, sigma) if sigma else 0.0)
    return z, f


def _base(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    t = np.arange(n) / FS
    small = lambda s: s * rng.standard_normal(n)  # noqa: E731
    return {"tick": np.arange(n, dtype=np.int64), "z": np.full(n, 1.0), "u": small(0.02), "v": small(0.02),
            "w": small(0.01), "p": small(0.01), "q": small(0.01), "r": small(0.01),
            "phi": np.zeros(n), "theta": np.zeros(n), "psi": np.zeros(n), "t": t}


def _rpm_columns(om2: np.ndarray, rng: np.random.Generator, rpm_noise: float) -> dict[str, np.ndarray]:
    om = np.sqrt(om2) / RPM_TO_RAD_S
    return {f"rpm_{i + 1}": om[i] + rpm_noise * rng.standard_normal(om.shape[1]) for i in range(4)}


def hover_log(seconds: float = 3.0, k_i=(K_OVER_M,) * 4, equal_thrust: bool = False, seed: int = 1,
              acc_noise: float = 0.3, rpm_noise: float = 20.0) -> dict[str, np.ndarray]:
    """Hover: thrust/m = -acc_z - p v + q u = sum k_i omega_i^2 (Eq 10/11 with F_ext = drag = 0)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    d = _base(n, rng)
    t = d.pop("t")
    thrust = G * (1.0 + 0.02 * np.sin(2 * np.pi * 0.7 * t))  # slow throttle wobble
    k_i = np.asarray(k_i, dtype=float)[:, None]
    if equal_thrust:
        om2 = (thrust / 4.0)[None, :] / k_i
    else:
        spread = np.array([1.03, 0.98, 1.01, 0.98])[:, None]  # unequal speeds, equal gains
        om2 = spread * thrust[None, :] / (k_i * spread).sum(axis=0)
    d["acc_z"] = -(k_i * om2).sum(axis=0) - d["p"] * d["v"] + d["q"] * d["u"] + acc_noise * rng.standard_normal(n)
    d.update(_rpm_columns(om2, rng, rpm_noise))
    return d


def updown_log(seconds: float = 12.0, seed: int = 2, acc_noise: float = 0.3, rpm_noise: float = 20.0,
               amplitude: float = 1.0) -> dict[str, np.ndarray]:
    """Up and down: acc_z = F_drag/m - (k/m) sum omega^2 - p v + q u, F_drag/m = -kD w|w| (Eq 12, F_ext = 0)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    d = _base(n, rng)
    t = d.pop("t")
    d["w"] = amplitude * np.sin(2 * np.pi * 0.25 * t) + 0.3 * np.sin(2 * np.pi * 0.6 * t + 1.0)
    thrust = G - amplitude * 2 * np.pi * 0.25 * np.cos(2 * np.pi * 0.25 * t)  # roughly what the loop would ask
    om2 = np.tile(thrust / (4 * K_OVER_M), (4, 1))
    drag = -KD_Z * d["w"] * np.abs(d["w"])
    d["acc_z"] = drag - K_OVER_M * om2.sum(axis=0) - d["p"] * d["v"] + d["q"] * d["u"] \
        + acc_noise * rng.standard_normal(n)
    d.update(_rpm_columns(om2, rng, rpm_noise))
    return d


def manoeuvre_log(kind: str, seconds: float = 6.0, seed: int = 3, rate_noise: float = 0.01,
                  rpm_noise: float = 20.0) -> dict[str, np.ndarray]:
    """Rotations built from Eq 15/16/17 with zero external torque: the rotor speeds
    produce the angular acceleration of a chosen rate history."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    d = _base(n, rng)
    t = d.pop("t")
    wobble = 0.8 * np.sin(2 * np.pi * 0.8 * t) + 0.4 * np.sin(2 * np.pi * 1.3 * t + 0.5)  # rad/s
    acc = np.gradient(wobble, 1 / FS)
    om2_0 = G / (4 * K_OVER_M)
    if kind == "roll":
        signs, torque = np.array([1, -1, -1, 1]), acc * IXX / (K_OVER_M * ARM)  # Eq 15
        d["p"] = wobble + rate_noise * rng.standard_normal(n)
    elif kind == "pitch":
        signs, torque = np.array([1, 1, -1, -1]), acc * IYY / (K_OVER_M * ARM)  # Eq 16
        d["q"] = wobble + rate_noise * rng.standard_normal(n)
    else:
        signs, torque = np.array([1, -1, 1, -1]), -acc / L_OVER_IZZ  # Eq 17
        d["r"] = wobble + rate_noise * rng.standard_normal(n)
    om2 = om2_0 + signs[:, None] * (torque / 4.0)[None, :] + 2000.0  # a little above hover
    d["acc_z"] = -K_OVER_M * om2.sum(axis=0)
    d.update(_rpm_columns(om2, rng, rpm_noise))
    return d


def _write(path: Path, data: dict[str, np.ndarray]) -> Path:
    return write_log(path, data)


def _run(*argv: str) -> int:
    return fit_main([str(a) for a in argv])


# ---------------------------------------------------------------- Eq 18 model

def test_eq18_matches_spec_table():
    for z, f in CHECK_TABLE.items():
        assert abs(float(eq18(z, *TRUE_GE)) - f) < 1e-3, z


def test_eq1_is_single_rotor_image():
    # Eq 1 at z = R/2: T_g/T_inf = 1/(1 - 1/4) = 4/3 -> F = -g/3
    assert abs(float(eq1(0.025, 0.05)) + G / 3) < 1e-12
    # Eq 18 with d, b -> large and Kb = 0 reduces to Eq 1
    assert abs(float(eq18(0.1, 0.05, 1e3, 1e3, 0.0, 0.0)) - float(eq1(0.1, 0.05))) < 1e-9


# ---------------------------------------------------------------- ground effect fit

def test_ground_effect_noise_free_recovers_curve():
    z, f = descent(sigma=0.0)
    fit = fit_ground_effect(z, f)
    zz = np.linspace(0.05, 1.0, 300)
    assert np.max(np.abs(fit.curve(zz) - eq18(zz, *TRUE_GE))) < 1e-3
    assert abs(fit.popt[0] - TRUE_GE[0]) < 1e-3 and abs(fit.popt[4] - TRUE_GE[4]) < 1e-3
    assert fit.result.rms < 1e-3


def test_ground_effect_paper_noise_recovers_curve_R_and_bias():
    z, f = descent(n_descents=10, seed=7)
    fit = fit_ground_effect(z, f)
    zz = np.linspace(0.05, 1.0, 300)
    err = np.max(np.abs(fit.curve(zz) - eq18(zz, *TRUE_GE)))
    assert err < 0.12  # stated in codegen/fits/ground_effect.py
    assert abs(fit.popt[4] - TRUE_GE[4]) < 0.06
    assert abs(fit.popt[0] - TRUE_GE[0]) < 0.004
    # the residual is the noise: filtered std ~0.12 N/kg
    assert 0.08 < fit.result.rms < 0.16
    # standard errors are reported for every parameter and e's is small
    assert fit.perr.shape == (5,) and 0 < fit.perr[4] < 0.05
    # bounds respected
    assert 0.01 <= fit.popt[0] <= 0.3 and 0.0 <= fit.popt[3] <= 3.0


def test_cli_ground_effect_writes_params_and_fig4(tmp_path, capsys):
    z, f = descent(n_descents=3, sigma=0.3, seed=3)
    n = len(z)
    log = _write(tmp_path / "descent.csv", {"tick": np.arange(n), "z": z, "f_ext_z": f})
    out, fig = tmp_path / "fitted.toml", tmp_path / "fig4.png"
    assert _run("ground-effect", log, "--out", out, "--figure", fig) == 0
    text = capsys.readouterr().out
    for name in ("ground_effect.R", "ground_effect.Kb", "ground_effect.e", "+-", "RMS"):
        assert name in text
    p = load_params(out)
    zz = np.linspace(0.05, 1.0, 200)
    ge = p.ground_effect
    assert np.max(np.abs(eq18(zz, ge.R, ge.d, ge.b, ge.Kb, ge.e) - eq18(zz, *TRUE_GE))) < 0.12
    # the rest of the profile is the source profile's
    ref = load_params("bebop1").to_dict()
    got = p.to_dict()
    ref.pop("ground_effect"), got.pop("ground_effect")
    assert got == ref
    data = fig.read_bytes()
    assert len(data) > 5000 and data[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_ground_effect_authors_column_names(tmp_path, capsys):
    """A log of the authors' module: column names with spaces, extra columns, other order."""
    z, f = descent(sigma=0.0)
    n = len(z)
    cols = ["Timestep", "Time (milliseconds)", "Body speed w", "ENU position z", "Motorspeed 1 (NW)",
            "F_ext_onboard_est", "Action chosen"]
    arr = np.column_stack([np.arange(n), np.arange(n) * 1000 / FS, np.full(n, 0.3), z,
                           np.full(n, 7740), f, np.ones(n)])
    path = tmp_path / "authors.csv"
    with path.open("w") as fh:
        fh.write(",".join(cols) + "\n")
        np.savetxt(fh, arr, fmt="%.9g", delimiter=",")
    out = tmp_path / "p.toml"
    rc = _run("ground-effect", path, "--height-column", "ENU position z", "--force-column", "F_ext_onboard_est",
              "--out", out)
    assert rc == 0, capsys.readouterr().err
    ge = load_params(out).ground_effect
    zz = np.linspace(0.05, 1.0, 200)
    assert np.max(np.abs(eq18(zz, ge.R, ge.d, ge.b, ge.Kb, ge.e) - eq18(zz, *TRUE_GE))) < 1e-3
    # with the default column names it is refused, naming the missing column
    assert _run("ground-effect", path) == 2
    assert "missing column" in capsys.readouterr().err


def test_ground_effect_delay_samples(tmp_path):
    """A force estimate lagging the height by 72 rows (140 ms) is re-aligned by --delay-samples."""
    z, f = descent(sigma=0.0)
    lag = 72
    fd = np.concatenate([np.full(lag, f[0]), f[:-lag]])
    log = _write(tmp_path / "lag.csv", {"z": z, "f_ext_z": fd})
    out = tmp_path / "p.toml"
    assert _run("ground-effect", log, "--delay-samples", lag, "--out", out) == 0
    ge = load_params(out).ground_effect
    zz = np.linspace(0.05, 1.0, 200)
    assert np.max(np.abs(eq18(zz, ge.R, ge.d, ge.b, ge.Kb, ge.e) - eq18(zz, *TRUE_GE))) < 1e-3


# ---------------------------------------------------------------- bad logs: exit 2, nothing written

def _assert_refused(tmp_path, capsys, argv, expect, code=2):
    out, fig = tmp_path / "never.toml", tmp_path / "never.png"
    rc = _run(*argv, "--out", out, *(["--figure", fig] if argv[0] == "ground-effect" else []))
    err = capsys.readouterr().err
    assert rc == code, err
    assert expect in err, err
    assert not out.exists() and not fig.exists()


def test_bad_log_missing_column(tmp_path, capsys):
    z, f = descent(sigma=0.0)
    log = tmp_path / "d.csv"  # write_log would fill f_ext_z with zeros: write the CSV by hand
    log.write_text("z,other\n" + "\n".join(f"{a:.6f},0" for a in z) + "\n")
    _assert_refused(tmp_path, capsys, ["ground-effect", log], "missing column")
    hover = hover_log()
    hover.pop("rpm_3")
    path = tmp_path / "h.csv"
    cols = list(hover)
    path.write_text(",".join(cols) + "\n" + "\n".join(",".join(f"{hover[c][i]:.9g}" for c in cols)
                                                      for i in range(len(hover["acc_z"]))) + "\n")
    _assert_refused(tmp_path, capsys, ["rotor-gains", path], "rpm_3")


def test_bad_log_too_few_points(tmp_path, capsys):
    z, f = descent(sigma=0.0)
    log = _write(tmp_path / "short.csv", {"z": z[-10:], "f_ext_z": f[-10:]})
    _assert_refused(tmp_path, capsys, ["ground-effect", log], "at least")
    h = hover_log(seconds=0.6)
    _assert_refused(tmp_path, capsys, ["rotor-gains", _write(tmp_path / "h.csv", h)], "at least")


def test_bad_log_nan_rows(tmp_path, capsys):
    z, f = descent(sigma=0.0)
    f = f.copy()
    f[100] = np.nan
    log = _write(tmp_path / "nan.csv", {"z": z, "f_ext_z": f})
    _assert_refused(tmp_path, capsys, ["ground-effect", log], "NaN")
    h = hover_log()
    h["acc_z"][50] = np.nan
    _assert_refused(tmp_path, capsys, ["rotor-gains", _write(tmp_path / "h.csv", h)], "NaN")


def test_bad_log_heights_out_of_range(tmp_path, capsys):
    z, f = descent(sigma=0.0)
    high = _write(tmp_path / "high.csv", {"z": z + 2.0, "f_ext_z": f})  # never near the obstacle
    _assert_refused(tmp_path, capsys, ["ground-effect", high], "heights out of range")
    mm = _write(tmp_path / "mm.csv", {"z": z * 1000.0, "f_ext_z": f})  # millimetres
    _assert_refused(tmp_path, capsys, ["ground-effect", mm], "heights out of range")
    mid = _write(tmp_path / "mid.csv", {"z": np.clip(z, 0.5, None), "f_ext_z": f})  # stops at 0.5 m
    _assert_refused(tmp_path, capsys, ["ground-effect", mid], "heights out of range")


def test_bad_log_not_contiguous(tmp_path, capsys):
    h = hover_log()
    h["tick"] = h["tick"].copy()
    h["tick"][500:] += 7
    _assert_refused(tmp_path, capsys, ["rotor-gains", _write(tmp_path / "h.csv", h)], "not consecutive")


def test_bad_profile_is_refused(tmp_path, capsys):
    z, f = descent(sigma=0.0)
    log = _write(tmp_path / "d.csv", {"z": z, "f_ext_z": f})
    _assert_refused(tmp_path, capsys, ["ground-effect", log, "--params", "no_such_vehicle"], "no profile")


# ---------------------------------------------------------------- no fit: exit 2 (one line), nothing written

def test_nonconvergence_writes_nothing(tmp_path, capsys):
    z, f = descent(sigma=0.3)
    log = _write(tmp_path / "d.csv", {"z": z, "f_ext_z": f})
    _assert_refused(tmp_path, capsys, ["ground-effect", log, "--max-nfev", "1"], "did not converge")


def test_singular_drag_writes_nothing(tmp_path, capsys):
    d = updown_log()
    d["w"] = np.zeros_like(d["w"])  # no vertical motion: w|w| carries no information
    _assert_refused(tmp_path, capsys, ["drag", _write(tmp_path / "u.csv", d)], "singular")


def test_singular_inertia_writes_nothing(tmp_path, capsys):
    h = hover_log()  # no rotor differential: Eq 15/16 regressor constant
    for c in ("rpm_1", "rpm_2", "rpm_3", "rpm_4"):
        h[c] = np.full_like(h[c], 7740.0)
    path = _write(tmp_path / "flat.csv", h)
    _assert_refused(tmp_path, capsys, ["inertia", path, path], "singular")


# ---------------------------------------------------------------- rotor gains, drag, inertia, yaw

def test_rotor_gains_eq10_equal_gains(tmp_path, capsys):
    out = tmp_path / "p.toml"
    assert _run("rotor-gains", _write(tmp_path / "hover.csv", hover_log()), "--out", out) == 0
    k = load_params(out).vehicle.k_over_m
    assert abs(k / K_OVER_M - 1) < 0.005
    assert "Eq 11" in capsys.readouterr().out


def test_rotor_gains_eq11_equal_thrust():
    from codegen.fits.rotor_gains import fit_rotor_gains
    k_i = np.array([3.6e-6, 3.8e-6, 3.7e-6, 3.9e-6])
    res = fit_rotor_gains(hover_log(k_i=k_i, equal_thrust=True), FS, 3.0)
    got = np.array([res.extra[f"Eq 11 k_{i}/m"] for i in range(1, 5)])
    assert np.max(np.abs(got / k_i - 1)) < 0.005
    # Eq 10 then gives the gain that reproduces the total thrust: 4 / sum(1/k_i)
    assert abs(res.values[("vehicle", "k_over_m")] / (4 / np.sum(1 / k_i)) - 1) < 0.005


def test_drag_fit(tmp_path):
    out = tmp_path / "p.toml"
    log = _write(tmp_path / "updown.csv", updown_log())
    assert _run("drag", log, "--k-over-m", K_OVER_M, "--out", out) == 0
    assert abs(load_params(out).vehicle.kd_z / KD_Z - 1) < 0.03
    # with a 1 % wrong k/m, the offset option absorbs most of the error
    from codegen.fits.drag import fit_drag
    res = fit_drag(updown_log(), K_OVER_M * 1.01, FS, 3.0, offset=True)
    assert abs(res.values[("vehicle", "kd_z")] / KD_Z - 1) < 0.1


def sideways_log(axis: str, kd: float, seconds: float = 12.0, seed: int = 5, acc_noise: float = 0.3):
    """Back and forth along body x (axis "x") or y: acc = F_drag/m minus the Coriolis terms Eq 13 / 14
    add back (F_ext = 0), F_drag/m = -kD s|s|, s = u or v."""
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    d = _base(n, rng)
    t = d.pop("t")
    s = np.sin(2 * np.pi * 0.2 * t) + 0.4 * np.sin(2 * np.pi * 0.55 * t + 0.5)
    d["u" if axis == "x" else "v"] = s
    d["r"] = 0.2 * np.sin(2 * np.pi * 0.3 * t)          # some yaw: the Coriolis terms are not zero
    drag = -kd * s * np.abs(s)
    d["acc_x"] = d["acc_y"] = acc_noise * rng.standard_normal(n)
    if axis == "x":
        d["acc_x"] = drag - d["q"] * d["w"] + d["r"] * d["v"] + acc_noise * rng.standard_normal(n)
    else:
        d["acc_y"] = drag - d["r"] * d["u"] + d["p"] * d["w"] + acc_noise * rng.standard_normal(n)
    return d


@pytest.mark.parametrize("axis,kd", [("x", 0.35), ("y", 0.22)])
def test_horizontal_drag_fit(tmp_path, axis, kd):
    """kD_x / kD_y (Eq 13 / 14, F_ext = 0) recovered from a back-and-forth log to 3 %, written as
    vehicle.kd_x / kd_y; a log without motion along that axis is refused."""
    out = tmp_path / "p.toml"
    log = _write(tmp_path / "side.csv", sideways_log(axis, kd))
    assert _run("drag", log, "--axis", axis, "--out", out) == 0
    assert abs(getattr(load_params(out).vehicle, f"kd_{axis}") / kd - 1) < 0.03
    from codegen.fits import FitError
    from codegen.fits.drag import fit_drag_horizontal
    still = sideways_log("y" if axis == "x" else "x", kd)
    still["u" if axis == "x" else "v"] = np.full(len(still["tick"]), 0.01)   # hovering along this axis
    with pytest.raises(FitError, match="no motion along body"):
        fit_drag_horizontal(still, axis, FS)


def test_inertia_fit(tmp_path):
    params = tmp_path / "arm.toml"
    from codegen.paramsfile import update_params
    update_params("bebop1", {("vehicle", "arm_x"): ARM, ("vehicle", "arm_y"): ARM,
                             ("vehicle", "k_over_m"): K_OVER_M}, params)
    pitch = _write(tmp_path / "pitch.csv", manoeuvre_log("pitch"))
    roll = _write(tmp_path / "roll.csv", manoeuvre_log("roll", seed=4))
    out = tmp_path / "p.toml"
    assert _run("inertia", pitch, roll, "--params", params, "--out", out) == 0
    v = load_params(out).vehicle
    assert abs(v.ixx_over_m / IXX - 1) < 0.03 and abs(v.iyy_over_m / IYY - 1) < 0.03
    # swapping the logs gives the other axis' rotor pattern: refused as no fit
    assert _run("inertia", roll, pitch, "--params", params, "--out", tmp_path / "swap.toml") == 2
    assert not (tmp_path / "swap.toml").exists()


def test_yaw_gains_fit(tmp_path):
    out = tmp_path / "p.toml"
    assert _run("yaw-gains", _write(tmp_path / "yaw.csv", manoeuvre_log("yaw")), "--out", out) == 0
    assert abs(load_params(out).vehicle.l_over_izz / L_OVER_IZZ - 1) < 0.03


# ---------------------------------------------------------------- --help

@pytest.mark.parametrize("sub", ["ground-effect", "rotor-gains", "drag", "inertia", "yaw-gains"])
def test_help_of_each_subcommand(sub, capsys):
    assert _run(sub, "--help") == 0
    text = capsys.readouterr().out
    assert "--out" in text and "--params" in text
    if sub == "ground-effect":
        assert "--height-column" in text and "--force-column" in text and "--figure" in text


def test_help_through_python_m_codegen():
    r = subprocess.run([PY, "-m", "codegen", "fit", "--help"], cwd=ROOT, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0
    for sub in ("ground-effect", "rotor-gains", "drag", "inertia", "yaw-gains"):
        assert sub in r.stdout


# ---------------------------------------------------------------- round trip through the simulator

MEASURE = ROOT / "sim" / "measure.py"


def _truth(truth: dict, section: str, key: str) -> float:
    """A true parameter from truth.json: {section: {key: v}}, {"section.key": v} or {key: v}."""
    if isinstance(truth.get(section), dict) and key in truth[section]:
        return float(truth[section][key])
    for k in (f"{section}.{key}", key):
        if k in truth:
            return float(truth[k])
    raise KeyError(f"truth.json has no {section}.{key}: {sorted(truth)}")


@pytest.fixture(scope="module")
def measured(measurement_flights):
    """The simulator's measurement flights (`python -m sim measure --seed 0`, conftest: flown once per run)."""
    if not MEASURE.exists():
        pytest.skip("sim/measure.py does not exist yet: round-trip tests need `python -m sim measure`")
    return measurement_flights


def test_column_option_reads_other_names(tmp_path, capsys):
    """--column NAME=LOGCOLUMN maps the authors' names (with spaces) onto ours."""
    h = hover_log()
    theirs = {"acc_z": "Body Acceleration w", "p": "Body rate p", "q": "Body rate q", "u": "Body speed u",
              "v": "Body speed v", "rpm_1": "Motorspeed 1 (NW)", "rpm_2": "Motorspeed 2 (NE)",
              "rpm_3": "Motorspeed 3 (SE)", "rpm_4": "Motorspeed 4 (SW)"}
    cols = list(theirs)
    path = tmp_path / "authors_hover.csv"
    with path.open("w") as fh:
        fh.write(",".join(theirs[c] for c in cols) + "\n")
        np.savetxt(fh, np.column_stack([h[c] for c in cols]), fmt="%.9g", delimiter=",")
    out = tmp_path / "p.toml"
    argv = ["rotor-gains", path, "--out", out]
    for c in cols:
        argv += ["--column", f"{c}={theirs[c]}"]
    assert _run(*argv) == 0, capsys.readouterr().err
    assert abs(load_params(out).vehicle.k_over_m / K_OVER_M - 1) < 0.005
    assert _run("rotor-gains", path, "--column", "acc_z") == 2
    assert "NAME=LOGCOLUMN" in capsys.readouterr().err


@pytest.fixture(scope="module")
def measured_clean(tmp_path_factory):
    """A noise-free descent flight of the simulator (isolates the model from the sensor noise)."""
    if not MEASURE.exists():
        pytest.skip("sim/measure.py does not exist yet: round-trip tests need `python -m sim measure`")
    import json
    out = tmp_path_factory.mktemp("measure_clean")
    r = subprocess.run([PY, "-m", "sim", "measure", "--params", "bebop1", "--out", str(out), "--seed", "0", "--noise-scale", "0",
                        "--flights", "descent"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return out, json.loads((out / "truth.json").read_text())


# The on-board estimate is the Eq 12 estimate through the 4th-order 3 Hz filter: it lags the height by
# about 140 ms = 72 rows, and below about 0.06 m (where F changes faster than the filter passes) and
# in the first 0.1 m of the descent (the speed and the descent bias ramping up) it is not a delayed
# Eq 18; the fit therefore uses 0.06..0.9 m with --delay-samples 72.
GE_ARGS = ("--delay-samples", "72", "--zmin", "0.06", "--zmax", "0.9")


def _expected_curve(truth: dict, z: np.ndarray) -> np.ndarray:
    """What the estimate should show: Eq 18 with the truth's parameters and the bias the sim expects
    in the estimate (the hover initialisation at 1 m absorbs the ground effect present there)."""
    ge = truth["ground_effect"]
    return eq18(z, ge["R"], ge["d"], ge["b"], ge["Kb"], truth["e_expected_in_estimate"])


def test_roundtrip_ground_effect_noise_free(measured_clean, tmp_path):
    out_dir, truth = measured_clean
    out = tmp_path / "ge.toml"
    assert _run("ground-effect", out_dir / "descent.csv", *GE_ARGS, "--out", out) == 0
    ge, t = load_params(out).ground_effect, truth["ground_effect"]
    zz = np.linspace(0.06, 0.9, 300)
    assert np.max(np.abs(eq18(zz, ge.R, ge.d, ge.b, ge.Kb, ge.e) - _expected_curve(truth, zz))) < 0.01
    assert abs(ge.R - t["R"]) < 0.002 and abs(ge.d - t["d"]) < 0.01 and abs(ge.b - t["b"]) < 0.02
    assert abs(ge.Kb - t["Kb"]) < 0.05 and abs(ge.e - truth["e_expected_in_estimate"]) < 0.005


def test_roundtrip_all_fits_chained(measured, tmp_path, capsys):
    """hover -> k/m; up-down (with that k/m) -> kD_z; pitch/roll -> Ixx/m, Iyy/m; yaw -> l/Izz;
    descent -> Eq 18: each step reads the previous step's profile, the last one holds every fit."""
    d, truth = measured
    p = [tmp_path / f"p{i}.toml" for i in range(6)]
    fig = tmp_path / "fig4.png"
    assert _run("rotor-gains", d / "hover.csv", "--out", p[1]) == 0
    assert _run("drag", d / "updown.csv", "--params", p[1], "--out", p[2]) == 0
    assert _run("inertia", d / "pitch.csv", d / "roll.csv", "--params", p[2], "--out", p[3]) == 0
    assert _run("yaw-gains", d / "yaw.csv", "--params", p[3], "--out", p[4]) == 0
    assert _run("ground-effect", d / "descent.csv", *GE_ARGS, "--params", p[4], "--out", p[5],
                "--figure", fig) == 0
    text = capsys.readouterr().out
    v = load_params(p[5]).vehicle
    # errors measured on the default flights, seeds 0-3: k/m and k_i/m <= 0.6 %, kD_z <= 5.6 %,
    # Ixx/m, Iyy/m <= 0.9 %, l/Izz <= 0.3 %
    assert abs(v.k_over_m / truth["k_over_m_eq10"] - 1) < 0.01
    eq11 = [float(line.split("=")[1]) for line in text.splitlines() if "Eq 11 k_" in line]
    assert len(eq11) == 4 and np.max(np.abs(np.array(eq11) / np.array(truth["k_over_m_eq11"]) - 1)) < 0.01
    assert abs(v.kd_z / truth["kd_z"] - 1) < 0.10
    assert abs(v.ixx_over_m / truth["ixx_over_m"] - 1) < 0.03
    assert abs(v.iyy_over_m / truth["iyy_over_m"] - 1) < 0.03
    assert abs(v.l_over_izz / truth["l_over_izz"][0] - 1) < 0.03
    # Eq 18 from one noisy descent at 0.1 m/s (estimate noise ~0.12 N/kg). The constant bias of the
    # estimate also carries the error of the estimator's own 2 s k/m initialisation (seeds 0-3:
    # -0.09..+0.19 N/kg away from truth's e_expected_in_estimate), so e is checked against the bias
    # the log actually shows: the mean of f_ext_z minus the true Eq 18 shape (e = 0) above 0.3 m.
    ge, t = load_params(p[5]).ground_effect, truth["ground_effect"]
    log = read_log(d / "descent.csv", required=["z", "f_ext_z"])
    z, f = log["z"][:-72], log["f_ext_z"][72:]
    far = (z > 0.3) & (z < 0.9)
    shape_true = lambda zz: eq18(zz, t["R"], t["d"], t["b"], t["Kb"], 0.0)  # noqa: E731
    bias = float(np.mean(f[far] - shape_true(z[far])))
    assert abs(ge.e - bias) < 0.03  # seeds 0-3: within 0.015
    zz = np.linspace(0.06, 0.9, 300)
    shape_fit = eq18(zz, ge.R, ge.d, ge.b, ge.Kb, 0.0)
    assert np.max(np.abs(shape_fit - shape_true(zz))) < 0.2  # seeds 0-3: 0.05..0.15 N/kg
    assert abs(ge.R - t["R"]) < 0.025  # seeds 0-3: 0.006..0.019 m
    assert abs(ge.e - truth["e_expected_in_estimate"]) < 0.25
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------- degenerate data: exit 2, nothing written

def test_a_1e300_force_column_is_refused(tmp_path, capsys):
    """finite but absurd samples overflow the least squares (RMS inf): refused before the fit"""
    z, _ = descent(sigma=0.0)
    log = _write(tmp_path / "big.csv", {"z": z, "f_ext_z": np.full_like(z, 1e300)})
    _assert_refused(tmp_path, capsys, ["ground-effect", log], "no measurement is that large")


def test_a_constant_height_is_refused(tmp_path, capsys):
    """Eq 18 cannot be fitted without a height spread: the old code 'converged' and wrote a profile"""
    z, f = descent(sigma=0.3)
    log = _write(tmp_path / "flat.csv", {"z": np.full_like(z, 0.1), "f_ext_z": f})
    _assert_refused(tmp_path, capsys, ["ground-effect", log], "no height spread")


def test_a_fit_result_that_is_not_finite_is_refused():
    """the last guard of every fit: NaN or infinite values, errors or residuals are no fit"""
    from codegen.fits import FitError, FitResult
    key = ("vehicle", "kd_z")
    FitResult("t", {key: 0.3}, {key: 0.01}, 10, 0.1, "m/s^2").check()   # finite: accepted
    for values, stderr, rms in [({key: np.nan}, {key: 0.01}, 0.1), ({key: 0.3}, {key: np.inf}, 0.1),
                                ({key: 0.3}, {key: 0.01}, np.inf)]:
        with pytest.raises(FitError, match="no usable fit"):
            FitResult("t", values, stderr, 10, rms, "m/s^2").check()
