"""The full chain's obstacle worlds: a ceiling or a wall acting on the true vehicle (sim.obstacles).

The ground world is the full chain as it was (Eq 18 through the vertical plant, no wrench). A
ceiling world adds the ceiling's wrench (Eq 2 per rotor, sim.obstacles.ceiling_wrench) at the
true vehicle's distance below it, truth ceiling.height - z, at its true roll, pitch and rotor
thrusts k omega_i^2; a wall world adds the wall's wrench (sim.obstacles.wall_wrench) at the true
horizontal distance to a vertical wall, truth wall.distance ahead of the take-off point in NED
azimuth wall.bearing, seen in the body frame at bearing wall.bearing - psi.

Each step the wrench is evaluated from the true state before the step (as the plant's Eq 18
force is), the true vehicle (numpy or its C twin) adds it to its specific force and to Eq 6's
angular accelerations, and the horizontal position is advanced with the new body speed turned
to NED (the full chain has no horizontal position otherwise). The laws are computed in C, one copy
(sim/cplant/chainworld.c, sim.obstacles' operations in its order): sim.fullchain.FullChain calls it
through `update` and `advance`, the C chain and the engine's C loop inside cfull_step_one, so every
loop flies the same bits; tests/test_chain_world.py compares it with sim.obstacles.
"""
from __future__ import annotations

import math

import numpy as np

from sim.quadrotor import PITCH_SIGN, ROLL_SIGN

WORLDS = ("ground", "ceiling", "wall")


def check_world(world: str, truth) -> None:
    """A clear error for an unknown world, or one the truth profile has no [ceiling] / [wall] for."""
    if world not in WORLDS:
        raise ValueError(f"world={world!r}: use one of {', '.join(WORLDS)}")
    if world != "ground" and getattr(truth, world, None) is None:
        raise ValueError(f"world={world!r} needs a [{world}] section in the true vehicle's profile "
                         f"({truth.vehicle.name}); add it (params/bebop1_truth.toml has one)")


class ChainWorld:
    """The obstacle of a ceiling or wall world for n true vehicles: `wrench` (n, 5) F_ext x y z / m
    [N/kg] and tau x y per inertia [rad/s^2], body frame; `pos` (n, 2) NED x y from the take-off
    point [m]; `dist` (n,) the distance to the obstacle the last wrench was evaluated at [m]; `c` the
    C struct (chainworld.h cworld_t) over them, on extension ``ext`` ((ffi, lib); default sim.cplant's)."""

    def __init__(self, n: int, truth, world: str, ext=None):
        check_world(world, truth)
        if world == "ground":
            raise ValueError("the ground world has no ChainWorld (FullChain keeps world None)")
        if ext is None:
            from sim import cplant
            ext = cplant.build()
        self.ffi, self.lib = ffi, lib = ext
        self.n, self.truth, self.kind = n, truth, world
        self.dt = 1.0 / float(truth.episode.freq)
        self.k = truth.vehicle.k_over_m
        self.wrench = np.zeros((n, 5))
        self.pos = np.zeros((n, 2))
        self.dist = np.zeros(n)
        c = self.c = ffi.new("cworld_t *")
        v = truth.vehicle
        c.n, c.dt, c.k = n, self.dt, self.k
        c.arm_x, c.arm_y, c.ixx, c.iyy = v.arm_x, v.arm_y, v.ixx_over_m, v.iyy_over_m
        for j in range(4):   # sim.obstacles: hub x = ROT_X arm_y, y = ROT_Y arm_x
            c.hub_x[j], c.hub_y[j] = float(PITCH_SIGN[j]) * v.arm_y, float(-ROLL_SIGN[j]) * v.arm_x
            c.roll_sign[j], c.pitch_sign[j] = float(ROLL_SIGN[j]), float(PITCH_SIGN[j])
        if world == "ceiling":
            ce, R = truth.ceiling, v.rotor_radius
            c.kind = lib.CWORLD_CEILING
            c.ceil_h, c.cl_R, c.cl_inv_k1, c.cl_k2 = ce.height, R, 1.0 / ce.K1, ce.K2_over_R * R
            c.cl_gain, c.cl_cmin = ce.quad_gain, ce.c_min
        else:
            w = truth.wall
            b = w.bearing
            self.normal = (math.cos(b), math.sin(b))
            c.kind = lib.CWORLD_WALL
            c.wall_d, c.wall_bearing, (c.nx, c.ny) = w.distance, b, self.normal
            c.wl_dref, c.wl_lam = w.d_ref, (w.onset - w.d_ref) / math.log(1.0 / w.onset_fraction)
            c.wl_dmin, c.wl_away, c.wl_down = w.d_min, w.force_away, w.force_down
        for name in ("wrench", "pos", "dist"):
            setattr(c, name, ffi.cast("double *", getattr(self, name).ctypes.data))

    def reset(self, sel) -> None:
        self.pos[sel] = 0.0
        self.wrench[sel] = 0.0

    def distance(self, z: np.ndarray, rows=slice(None)) -> np.ndarray:
        """Centre-to-obstacle distance [m] of the vehicles `rows` at true height z (ceiling) or at
        their horizontal position (wall)."""
        i0, i1 = self._span(rows)
        z = np.broadcast_to(np.asarray(z, dtype=np.float64), (i1 - i0,))
        return np.array([self.lib.cworld_distance(self.c, i, float(z[i - i0])) for i in range(i0, i1)])

    def _span(self, rows) -> tuple[int, int]:
        i0, i1, step = rows.indices(self.n)
        if step != 1:
            raise ValueError(f"rows {rows}: a contiguous slice")
        return i0, i1

    def _ptr(self, a: np.ndarray):
        if not a.flags.c_contiguous or a.dtype != np.float64 or a.shape[0] != self.n:
            raise ValueError("the world reads contiguous float64 arrays of all n vehicles")
        return self.ffi.cast("double *", a.ctypes.data)

    def update(self, z: np.ndarray, veh, rows=slice(None)) -> None:
        """This step's wrench from the true state (height z, sim.chain_vehicle.ChainVehicle veh) of
        the vehicles `rows` (a slice: all, or one), in C (chainworld.c cworld_update)."""
        i0, i1 = self._span(rows)
        self.lib.cworld_update(self.c, i0, i1, self._ptr(z), self._ptr(veh.att), self._ptr(veh.omega4))

    def advance(self, veh, rows=slice(None)) -> None:
        """The horizontal position after the step: NED speed = R^T (u, v, w) at the new attitude (C)."""
        i0, i1 = self._span(rows)
        self.lib.cworld_advance(self.c, i0, i1, self._ptr(veh.att), self._ptr(veh.vel))
