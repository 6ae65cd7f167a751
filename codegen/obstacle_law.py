"""A ceiling's or wall's law as constants (docs/task_worlds.md): the one derivation shared by the
paper-mode plant (sim.task_world.TaskWorld, sim/cplant/plant.c) and the NPS rehearsal's glue
(airflow_oa_nps.c, codegen.module_config.nps_defines); both evaluate them with the C of
aoa_obstacle_law.h.

The constants come from the profile's [ceiling] / [wall], or, when it has none (a vehicle's
profile), from its true world's profile (params/<name>_truth.toml). That profile also owns where
the ceiling is, ``ceiling.height`` (``ceiling_height``): the paper-mode world, the full chain's
world, the module's default (AIRFLOW_OA_CEILING_HEIGHT, the GCS setting) and the flight plan's
waypoints all read it.
"""
from __future__ import annotations

import math
from pathlib import Path

from codegen.schema import ParamError, load_truth

G = 9.81


def law_params(params, section: str):
    """The profile holding the obstacle's law: ``params`` if it has [section], else its true world's
    profile (codegen.schema.load_truth); a ParamError naming the missing section otherwise."""
    if section in params.to_dict():
        return params
    stem = Path(params.source.split(" + ")[0].split(" (modified)")[0]).stem
    try:
        truth = load_truth(stem)
    except ParamError as exc:
        raise ParamError(f"task.obstacle = {section!r} needs the [{section}] law ({section}.*, docs/obstacles.md) "
                         f"in the profile or its true world's profile: {exc}") from None
    if section not in truth.to_dict():
        raise ParamError(f"task.obstacle = {section!r}: {truth.source} has no [{section}] section; add its keys "
                         f"(codegen/schema.py, e.g. params/bebop1_truth.toml)")
    return truth


def ceiling_height(params) -> float:
    """Where the ceiling is: its height above the floor [m], ``ceiling.height`` of the law's profile."""
    return float(law_params(params, "ceiling").ceiling.height)


def world_constants(params) -> dict[str, float | int]:
    """The task's world as plant.h's cplant_t world fields (sim.task_world.TaskWorld): kind 0 ground
    (no constants: Eq 18), 1 ceiling, 2 wall."""
    tk = params.task
    if tk.obstacle == "ground":
        return {"kind": 0}
    src = law_params(params, tk.obstacle)
    if tk.obstacle == "ceiling":
        ce, R = src.ceiling, src.vehicle.rotor_radius
        # Eq 2 per rotor for a level hover: F_ext,z/m = -g quad_gain (1 / (1 - R^2/K1 / (c + K2)^2) - 1)
        return {"kind": 1, "ceil_z": float(ce.height), "cl_r2_k1": R * R / ce.K1, "cl_k2": ce.K2_over_R * R,
                "cl_neg_g_gain": -G * ce.quad_gain, "cl_cmin": ce.c_min}
    w, v = src.wall, src.vehicle
    lam = (w.onset - w.d_ref) / math.log(1.0 / w.onset_fraction)
    # sim.obstacles.wall_wrench at bearing 0 (ahead: f_ext_x, tau_y) or pi/2 (right: f_ext_y, tau_x)
    amp = {"f_ext_x": -w.force_away, "f_ext_y": -w.force_away,
           "tau_x": w.force_down * v.arm_x / v.ixx_over_m, "tau_y": -w.force_down * v.arm_y / v.iyy_over_m}[tk.signal]
    tau = params.guidance.ref_tau
    return {"kind": 2, "wl_dref": w.d_ref, "wl_neg_inv_lam": -1.0 / lam, "wl_dmin": w.d_min, "wl_amp": amp,
            "wl_push": w.force_away / amp if amp else 0.0, "wl_inv_tau": 1.0 / tau, "wl_kp": 1.0 / (4.0 * tau)}
