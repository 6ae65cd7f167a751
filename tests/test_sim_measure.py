"""Simulated measurement flights, the CLI, and the on-board estimator reference."""
import json

import numpy as np
import pytest

from codegen.columns import NAMES
from codegen.logio import read_log
from codegen.schema import load_params
from sim.estimator import RAW, Estimator, estimate_log
from sim.groundeffect import G, GroundEffect, f_ext_eq18, quad_ratio
from sim.measure import FLIGHTS, fly, main, true_rotor_gains

P = load_params("bebop1")
GE = GroundEffect.from_params(P)


@pytest.fixture(scope="module")
def cli_out(measurement_flights):
    """The folder `python -m sim measure --params bebop1 --seed 0` wrote (conftest: flown once per run)."""
    return measurement_flights[0]


@pytest.fixture(scope="module")
def clean_descent():
    return fly("descent", P, noise_scale=0.0)


def test_cli_writes_every_file_with_the_column_header(cli_out):
    for name in FLIGHTS:
        path = cli_out / f"{name}.csv"
        assert path.read_text().split("\n", 1)[0] == ",".join(NAMES)
        log = read_log(path, required=RAW + ("z", "f_ext_z"), min_rows=1000)
        assert np.all(np.isfinite(log["f_ext_z"]))
    t = json.loads((cli_out / "truth.json").read_text())
    np.testing.assert_allclose(t["k_over_m"], true_rotor_gains(P))
    for key in ("kd_z", "ixx_over_m", "iyy_over_m", "l_over_izz", "ground_effect", "k_over_m_eq10"):
        assert key in t


def test_noisy_hover_estimate_near_zero_with_paper_like_noise(cli_out):
    log = read_log(cli_out / "hover.csv")
    f = estimate_log(log, P, init="none", k_over_m=true_rotor_gains(P))["f_ext_z"]
    assert abs(f.mean()) < 0.1
    assert 0.06 < f[200:].std() < 0.25       # paper: ~0.123 N/kg filtered


def test_clean_hover_gives_zero_force_and_rotor_gains():
    log = fly("hover", P, noise_scale=0.0)
    k = true_rotor_gains(P)
    ge_1m = -G * (float(quad_ratio(1.0, GE)) - 1.0)   # the small real force at 1 m
    f = estimate_log(log, P, init="none", k_over_m=k)["f_ext_z"]
    assert np.max(np.abs(f - ge_1m)) < 2e-3
    # Eq 11 (equal thrust hover) recovers each rotor, up to the 1 m ground effect (0.09 %)
    k11 = estimate_log(log, P, init="equal_thrust")["k_over_m"]
    np.testing.assert_allclose(k11, k * (1 - ge_1m / G), rtol=3e-4)
    # Eq 10 (equal gains) gives the harmonic mean in equal-thrust hover
    k10 = estimate_log(log, P, init="equal_gain")["k_over_m"]
    np.testing.assert_allclose(k10, 4.0 / np.sum(1.0 / k) * (1 - ge_1m / G), rtol=3e-4)


def test_descent_estimate_follows_eq18_with_filter_delay(clean_descent):
    z, f = clean_descent["z"], clean_descent["f_ext_z"]
    assert z.min() <= 0.011 and z[0] == pytest.approx(1.0, abs=1e-6)
    lag = 72                       # ~140 ms of the 4th-order 3 Hz filter
    offset = G * (float(quad_ratio(1.0, GE)) - 1.0)   # force at 1 m absorbed by the hover init
    idx = np.arange(lag, z.size)
    sel = (z[idx] > 0.05) & (z[idx] < 0.3)
    err = f[idx][sel] - (f_ext_eq18(z[idx - lag][sel], GE) + offset)
    assert np.max(np.abs(err)) < 0.03


def test_per_tick_estimator_equals_whole_log(clean_descent):
    log = {c: v[:3000] for c, v in clean_descent.items()}
    ref = estimate_log(log, P)
    est = Estimator(1, P)
    fz, tau = np.empty(3000), np.empty((3000, 3))
    for i in range(3000):
        est.step({c: log[c][i:i + 1] for c in RAW})
        fz[i], tau[i] = est.f_ext_z[0], est.tau[0]
    np.testing.assert_allclose(fz, ref["f_ext_z"], atol=1e-9)
    np.testing.assert_allclose(tau[:, 2], ref["tau_z"], atol=1e-6)
    np.testing.assert_allclose(est.k[0], ref["k_over_m"], rtol=1e-12)
    np.testing.assert_allclose(clean_descent["f_ext_z"], estimate_log(clean_descent, P)["f_ext_z"], atol=1e-9)


def test_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "--params" in out and "--set" in out


def test_unknown_profile_is_refused_with_the_reason(tmp_path, capsys):
    from sim.measure import main

    assert main(["--params", "no_such_vehicle", "--out", str(tmp_path)]) == 2
    assert "no profile 'no_such_vehicle'" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
