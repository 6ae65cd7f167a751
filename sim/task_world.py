"""The paper-mode world of a task ([task], docs/task_worlds.md): where the obstacle is and the force
the vehicle feels from it, as constants for the plant (sim.plant, sim/cplant/plant.c).

Every world hands the core the distance to the obstacle as its height (``z``, sensor z) and its
rate (``vz``: away from the obstacle positive), and takes the core's commands in the same
coordinates: a climb at vz_sp moves away from the obstacle, a hover holds a distance. Only the
plant knows the task's axis and sign:
  ground (0): the vertical plant, z the height above the ground, Eq 18 (the paper; unchanged);
  ceiling (1): the vertical plant, the ceiling at ceil_z (ceiling.height, codegen.obstacle_law)
    above the ground: distance = ceil_z - height, an approach climbs, a save descends; the force
    sim.obstacles' ceiling law for a level hover, F_ext,z/m = -g quad_gain (Eq 2 - 1), on the
    body as Eq 18 is (no ground effect up there; a contact stops at the ceiling);
  wall (2): the approach axis horizontal, a first-order speed loop along it (time constant
    guidance.ref_tau, a hover a P loop on the distance with gain 1/(4 tau): critically damped),
    the state signal sim.obstacles' wall law (the component named by task.signal), the push away
    from the wall force_away w(d) on the speed; no vertical motion.
The laws' constants and the ceiling's height come from the [ceiling] / [wall] sections of the
profile, or, when it has none (a vehicle's profile), of its true world's profile
(params/<name>_truth.toml): codegen.obstacle_law, shared with the NPS glue.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from codegen.obstacle_law import law_params, world_constants

G = 9.81
GROUND, CEILING, WALL = 0, 1, 2
KINDS = {"ground": GROUND, "ceiling": CEILING, "wall": WALL}


@dataclass(frozen=True)
class TaskWorld:
    """A task's world constants (plant.h cplant_t's world fields)."""

    kind: int = GROUND
    ceil_z: float = 0.0           # ceiling: its height above the ground [m]
    cl_r2_k1: float = 0.0         # ceiling: R^2 / K1
    cl_k2: float = 0.0            # ceiling: K2 [m]
    cl_neg_g_gain: float = 0.0    # ceiling: -g quad_gain
    cl_cmin: float = 0.0          # ceiling: distance clamp [m]
    wl_dref: float = 0.0          # wall: d_ref [m]
    wl_neg_inv_lam: float = 0.0   # wall: -1 / lam [1/m]
    wl_dmin: float = 0.0          # wall: distance clamp [m]
    wl_amp: float = 0.0           # wall: the state signal at d_ref (signed, in its unit)
    wl_push: float = 0.0          # wall: the push away from the wall per unit of signal
    wl_inv_tau: float = 0.0       # wall: 1 / speed-loop time constant [1/s]
    wl_kp: float = 0.0            # wall: hover's distance gain [1/s]

    # ---- the laws, as plant.c computes them (same operations, same order: the same bits) ----
    def force(self, d) -> np.ndarray:
        """The plant's f_ext at distance d (the ceiling's and wall's; the ground's is Eq18Batch)."""
        d = np.asarray(d, dtype=np.float64)
        if self.kind == CEILING:
            c = np.where(d < self.cl_cmin, self.cl_cmin, d)
            t = c + self.cl_k2
            t = t * t
            ratio = 1.0 / (1.0 - self.cl_r2_k1 / t)
            return (ratio - 1.0) * self.cl_neg_g_gain
        if self.kind == WALL:
            c = np.where(d < self.wl_dmin, self.wl_dmin, d)
            e = (c - self.wl_dref) * self.wl_neg_inv_lam
            return np.array([math.exp(x) for x in np.ravel(e)]).reshape(e.shape) * self.wl_amp  # libm's exp, as C
        raise ValueError("the ground's force is Eq 18 (sim.groundeffect.Eq18Batch)")

    def ned_of(self, d):
        """The vertical plant's NED height of distance d (ground: -d; ceiling: d - ceil_z)."""
        return d - self.ceil_z if self.kind == CEILING else -d


def with_law(params):
    """The profile with its task's law section copied in from its true world's profile when it has
    none (a study's cache key then holds the law it was computed with); the profile itself else."""
    ob = params.task.obstacle
    if ob == "ground" or ob in params.to_dict():
        return params
    from codegen.schema import Params
    data = params.to_dict()
    data[ob] = law_params(params, ob).to_dict()[ob]
    return Params(data, params.source)


def task_world(params) -> TaskWorld:
    """The world of the profile's [task] (ground: the paper's, the plant as it was); its constants
    are codegen.obstacle_law's, the ones the NPS glue is built with."""
    return TaskWorld(**world_constants(params))


def law(params, d) -> np.ndarray:
    """The task's state signal at true distance d by sim.obstacles (the independent owner of the laws):
    what the core must see with the noise off (tests)."""
    from sim import obstacles
    tk = params.task
    d = np.atleast_1d(np.asarray(d, dtype=np.float64))
    if tk.obstacle == "ceiling":
        return obstacles.ceiling_fz(d, law_params(params, "ceiling"))
    src = law_params(params, "wall")
    wr = obstacles.wall_wrench(d, src, bearing=math.pi / 2 if tk.signal in ("f_ext_y", "tau_x") else 0.0)
    return {"f_ext_x": wr.fx, "f_ext_y": wr.fy, "tau_x": wr.tx, "tau_y": wr.ty}[tk.signal]


#: the tasks each chain has a world for: the full chain's ceiling and wall fly in both of the engine's
#: loops (sim/cplant/chainworld.c, sim/engine/chain_task.c: the batch and the drone process)
CHAIN_TASKS = {"paper": ("ground", "ceiling", "wall"), "full": ("ground", "ceiling", "wall")}
C_LOOP_TASKS = CHAIN_TASKS


def check_chain(params, chain: str, loop: str = "c", numeric: str = "float") -> None:
    """A UsageError when ``chain`` on ``loop`` ("c": the batch engine, "python": the drone process)
    has no world for the profile's task, or the fixed core cannot estimate its signal; a ParamError
    naming the missing section when its law's profile lacks it (all before any work starts)."""
    from codegen.schema import UsageError
    ob = params.task.obstacle
    if ob not in CHAIN_TASKS.get(chain, ()):
        raise UsageError(f"--task {ob}: the {chain} chain has no {ob} world; fly it with --chain paper "
                         f"(sim.task_world)")
    if loop == "c" and ob not in C_LOOP_TASKS[chain]:
        raise UsageError(f"--task {ob} --chain full: the batch engine's C loop flies the ground world only (it "
                         f"has no {ob} wrench nor the task's axis); fly it in the drone process (make episodes "
                         f"TASK={ob}) or with --chain paper")
    if numeric == "fixed" and chain == "full" and params.task.signal != "f_ext_z":
        raise UsageError(f"--numeric fixed: the fixed core estimates F_ext,z/m only (Eq 12), not task.signal = "
                         f"{params.task.signal!r}; use --numeric float")
    task_world(params)
