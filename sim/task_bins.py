"""State bins fitted to a task's signal (issue 21; docs/task_bins.md).

One rule for every task: the profile's n_bins bin centres, and the far state one step above the last
of them, are n + 1 evenly spaced values from the mean state at the crash distance up to the mean
state far from the obstacle:

    crash = far_state + signal(z_term)        (sim.task_snr: the noiseless mean state)
    bin_width = (far_state - crash) / n_bins
    bin_first_centre = crash

So the first bin is centred on the state at the crash, and the far state sits 1.5 steps above the
lower edge of the open last bin (F >= edge), where the mean state leaves it once the signal has
changed by a sixth of its change at the crash (n = 9). On the ground's Eq 18 (Bebop 1: far state
-0.095 N/kg, -1.013 N/kg at z_term = 0.05 m) the rule gives a first centre of -1.013 N/kg and a
width of 0.102 N/kg: the paper's bins (-1.0 N/kg, 0.1 N/kg, 9) to within their rounding.
"""
from __future__ import annotations

from codegen.schema import ParamError
from sim.task_snr import far_state, signal

#: decimals of the fitted values written into an overlay (1e-4 N/kg: far below the state noise)
DIGITS = 4


def fit_bins(params) -> dict:
    """The [state] bins of the rule for the profile's task: bin_first_centre, bin_width [N/kg], n_bins
    (the profile's), unrounded. A ParamError when the task's signal does not fall toward the obstacle."""
    n = int(params.state.n_bins)
    far = far_state(params)
    crash = far + float(signal(params, params.episode.z_term)[0])
    if not crash < far:
        raise ParamError(f"task {params.task.obstacle!r}, signal {params.task.signal!r}: the mean state at the crash "
                         f"distance ({crash:.4f}) is not below its far value ({far:.4f}); the bins rise from the crash "
                         f"state, so pick a signal that falls toward the obstacle (e.g. f_ext_x, tau_y for a wall)")
    return {"bin_first_centre": crash, "bin_width": (far - crash) / n, "n_bins": n}


def within_paper_rounding(bins: dict, fit: dict) -> bool:
    """Whether ``bins`` are ``fit`` to within the paper's rounding: its centres in 0.1 N/kg (half: 0.05)
    and its width to two decimals (half: 0.005), the same count."""
    return (abs(bins["bin_first_centre"] - fit["bin_first_centre"]) <= 0.05
            and abs(bins["bin_width"] - fit["bin_width"]) <= 0.005 and bins["n_bins"] == fit["n_bins"])


def rounded(bins: dict, digits: int = DIGITS) -> dict:
    """The fitted bins as an overlay holds them."""
    return {"bin_first_centre": round(bins["bin_first_centre"], digits),
            "bin_width": round(bins["bin_width"], digits), "n_bins": bins["n_bins"]}


def state_toml(params) -> str:
    """The [state] section of the rule's bins for the profile's task (what tasks/<task>.toml holds)."""
    b = rounded(fit_bins(params))
    return (f"[state]  # generated: python -m harness experiments task-bins --task {params.task.obstacle} --write "
            f"(docs/task_bins.md)\n"
            f"bin_first_centre = {b['bin_first_centre']}  # N/kg, the mean state at the crash distance\n"
            f"bin_width = {b['bin_width']}  # N/kg, (far state - crash state) / n_bins\n"
            f"n_bins = {b['n_bins']}\n")
