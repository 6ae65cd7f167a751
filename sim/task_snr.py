"""A task's signal strength for its study (docs/task_study.md): Eq 22's A_signal at the task's
reference distance, and the distances its paper-mode signal can be detected from.

Reference distance: the middle of the task's correct-save band, (z_term + z_ge) / 2. For the
ground that is the paper's 0.15 m (z_term 0.05, z_ge 0.25), and the ground keeps Eq 22 exactly
(sim.noise.signal_amplitude at SNR_HEIGHT), so its noise levels are the ground study's to the
bit. The ceiling keeps the ground's distances (0.15 m); the wall's overlay moves them (0.17,
0.3 m: 0.235 m). A = the task's state signal there minus its far value (sim.task_world.law:
sim.obstacles' laws, the ones the paper-mode plant flies).

Detection distance: the largest distance, down to the crash distance z_term, where |A(d)|
reaches the filtered state noise sigma_f (0 dB) or one state bin (as docs/obstacles.md); None
when not even at z_term (the signal never beats the noise before the crash). And where the
noiseless mean state (the far value, the noise mean and the signal) leaves the last state bin,
the bin of "far away": before it the agent's state cannot tell the obstacle is near.
"""
from __future__ import annotations

import math

import numpy as np

from sim.noise import SNR_HEIGHT, eq18, signal_amplitude
from sim.obstacle_snr import FAR, reach_of, sigma_f



def reference_distance(params) -> float:
    """The task's Eq 22 distance [m]: the ground's 0.15 m, else the middle of [z_term, z_ge]."""
    if params.task.obstacle == "ground":
        return SNR_HEIGHT
    return 0.5 * (params.episode.z_term + params.episode.z_ge)


def signal(params, d) -> np.ndarray:
    """The task's paper-mode state signal at distance d minus its far value [N/kg], (n,)."""
    d = np.atleast_1d(np.asarray(d, dtype=np.float64))
    if params.task.obstacle == "ground":
        return np.atleast_1d(eq18(d, params) - params.ground_effect.e)
    from sim.task_world import law
    return law(params, d) - law(params, FAR)[0]


def amplitude(params) -> float:
    """Eq 22's A_signal of the task (the ground's: sim.noise.signal_amplitude, unchanged)."""
    if params.task.obstacle == "ground":
        return signal_amplitude(params)
    return float(signal(params, reference_distance(params))[0])




def snr_db(a: float, sf: float) -> float:
    """Eq 22 in dB for amplitude a and filtered noise std sf."""
    return 10.0 * math.log10(a * a / (sf * sf)) if sf > 0 else math.inf


def reach(params, level: float) -> float | None:
    """Largest distance in [z_term, FAR] where |signal| >= level (bisection to 0.1 mm)."""
    return reach_of(lambda d: abs(float(signal(params, d)[0])), level, params.episode.z_term, FAR)


def far_state(params) -> float:
    """The state signal's mean far from the obstacle [N/kg]: the signal's far value plus the noise mean
    (ground: Eq 18's bias e)."""
    if params.task.obstacle == "ground":
        far = params.ground_effect.e
    else:
        from sim.task_world import law
        far = float(law(params, FAR)[0])
    return far + params.filters.noise_mean


def far_bin_edge(params) -> float:
    """The lower edge of the last state bin (F >= edge: the bin of "far away") [N/kg]."""
    st = params.state
    return st.bin_first_centre + (st.n_bins - 1.5) * st.bin_width


def leaves_far_bin(params) -> float | None:
    """Largest distance in [z_term, FAR] where the mean state (far_state + signal) is below the far bin's
    edge, i.e. where the state first tells the obstacle is near; None if not even at z_term."""
    edge, far = far_bin_edge(params), far_state(params)
    if far < edge:
        return FAR
    return reach(params, far - edge)


def summary(params) -> dict:
    """The task's signal table (JSON-able): amplitude and SNR at the reference distance, at the
    crash distance and at the reward edge; the detection distances."""
    sf, ep = sigma_f(params), params.episode
    at = {"reference": reference_distance(params), "z_term": ep.z_term, "z_ge": ep.z_ge}
    rows = {}
    for k, d in at.items():
        a = amplitude(params) if k == "reference" else float(signal(params, d)[0])
        rows[k] = {"distance_m": d, "amplitude": a, "snr_db": snr_db(a, sf)}
    return {"task": params.task.obstacle, "signal": params.task.signal, "sigma_f": sf,
            "bin_width": params.state.bin_width, "at": rows,
            "detect_0db_m": reach(params, sf), "detect_bin_m": reach(params, params.state.bin_width),
            "far_state": far_state(params), "far_bin_edge": far_bin_edge(params),
            "leaves_far_bin_m": leaves_far_bin(params), "approach_speed": params.guidance.descent_speed}
