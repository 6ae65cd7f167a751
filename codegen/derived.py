"""The module's derived numbers: one double-precision computation from the profile, shared by
the tunables (codegen.module_config, aoa_config.h) and the templates (codegen.context).

Derived numbers are computed here once in double precision and written to C as float literals
(``flit``: 9 significant digits of the float32 value, so every compiler reads the same float32).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from codegen.butterworth import Q_BUTTER4, butter_section
from codegen.protocol import N_ACTIONS, N_PREV, SIGNAL_MAX, save_command


#: records of the core's log ring by default (AOA_LOG_RING; the airframe's AIRFLOW_OA_LOG_RING)
LOG_RING = 1024

def flit(x: float) -> str:
    """A C float literal that the compiler reads as float32(x), exactly."""
    v = float(np.float32(x))
    if not math.isfinite(v):
        raise ValueError(f"flit({x!r}): not finite in float32")
    s = f"{v:.9g}"
    if not any(ch in s for ch in ".en"):
        s += ".0"
    return s + "f"


def derived(params) -> dict[str, Any]:
    """The numbers the module's tunables and templates take from the profile (doubles)."""
    ep, st, fl = params.episode, params.state, params.filters
    freq = ep.freq
    e0 = st.bin_first_centre + st.bin_width / 2.0
    inv_w = 1.0 / st.bin_width
    lp4 = [butter_section(fl.imu_cutoff, freq, q) for q in Q_BUTTER4]
    save_mode, save_climb_speed, save_throttle = save_command(ep)
    return {
        "freq": freq,
        "n_bins": st.n_bins,
        "n_states": st.n_bins * N_PREV,
        "n_actions": N_ACTIONS,
        "hover_ticks": ep.hover_ticks,
        "save_ticks": ep.save_ticks,
        "decision_ticks": ep.decision_ticks,
        "exec_delay_ticks": ep.exec_delay_ticks,
        "exec_at_period": int(ep.exec_at == "period"),
        "timeout_ticks": int(round(ep.timeout * freq)),
        # RL_STEPS records a core keeps by default (AOA_STEPS_MAX): the longest episode's decisions
        "steps_max": int(round(ep.timeout * freq)) // ep.decision_ticks + 2,
        "init_ticks": int(round(ep.init_hover_time * freq)),
        "init_settle_ticks": int(round(ep.init_settle_time * freq)),
        # no fresh height for this many ticks (0.25 s) aborts an episode
        # RETURN: within return_tol of the start height for settle_ticks -> WAIT_POLICY
        "return_tol": ep.return_tol,
        "settle_ticks": int(round(ep.settle_time * freq)),
        "return_speed": ep.return_speed,
        "e0": e0, "inv_w": inv_w,
        "lp4": lp4,
        "rpm_to_rad": 2.0 * math.pi / 60.0,
        "signal_max": SIGNAL_MAX,
        "save_mode": "AOA_CMD_" + save_mode.name,
        "eps_on_change": int(params.learning.eps_draw == "state_change"),
        "save_throttle": save_throttle,
        "save_climb_speed": save_climb_speed,
        "log_ring": LOG_RING,
    }
