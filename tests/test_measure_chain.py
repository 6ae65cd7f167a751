"""Item 7: the paper's Fig 4 procedure end to end through the full chain.

`python -m sim measure --chain full` flies descents of the true vehicle (no bias in its Eq 18),
the module's estimate (sim.estimator, equal to the C core) is logged with the INS height, and
`python -m codegen fit ground-effect --delay-samples <filter delay>` fits Eq 18 to the log. The
fitted curve must be the truth's over 0.05..1 m within 0.05 N/kg RMS, about the bias e it finds,
and that bias must have arisen in the chain (the truth has e = 0; the paper fitted -0.150)."""
from __future__ import annotations

import json

import numpy as np

from codegen.fits.cli import main as fit_main
from codegen.schema import load_params
from sim.groundeffect import GroundEffect, f_ext_eq18
from sim.measure import main as measure_main
from sim.measure_chain import filter_delay_samples


def test_fig4_through_the_full_chain(tmp_path, capsys):
    assert measure_main(["--chain", "full", "--out", str(tmp_path), "--descents", "6", "--seed", "2"]) == 0
    truth = json.loads((tmp_path / "truth_full.json").read_text())
    assert truth["ground_effect"]["e"] == 0.0
    assert filter_delay_samples(load_params("bebop1")) == 74                              # ~145 ms
    assert truth["delay_samples"] == 74 - truth["ins_latency_samples"] == 58              # INS height lags too
    out = tmp_path / "fit.toml"
    assert fit_main(["ground-effect", str(tmp_path / "descent_full.csv"), "--delay-samples",
                     str(truth["delay_samples"]), "--zmin", "0.03", "--zmax", "1.15", "--out", str(out)]) == 0
    fit = load_params(out)
    z = np.linspace(0.05, 1.0, 400)
    ge_fit = GroundEffect.from_params(fit)
    f_true = f_ext_eq18(z, GroundEffect.from_params(load_params("bebop1_truth")))
    shape_rms = np.sqrt(np.mean((f_ext_eq18(z, ge_fit) - ge_fit.e - f_true) ** 2))
    assert shape_rms < 0.05
    assert -0.25 < ge_fit.e < -0.02           # the chain's bias, of the paper's sign (truth: e = 0)
