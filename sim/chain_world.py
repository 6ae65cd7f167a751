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
to NED (the full chain has no horizontal position otherwise). This is numpy code shared by
sim.fullchain.FullChain and sim.cfullchain.CFullChain, so the two stay bit-identical.
"""
from __future__ import annotations

import math

import numpy as np

from sim.chain_vehicle import cos_poly, sin_poly
from sim.obstacles import ceiling_wrench, wall_wrench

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
    point [m]; `dist` (n,) the distance to the obstacle the last wrench was evaluated at [m]."""

    def __init__(self, n: int, truth, world: str):
        check_world(world, truth)
        if world == "ground":
            raise ValueError("the ground world has no ChainWorld (FullChain keeps world None)")
        self.n, self.truth, self.kind = n, truth, world
        self.dt = 1.0 / float(truth.episode.freq)
        self.k = truth.vehicle.k_over_m
        self.wrench = np.zeros((n, 5))
        self.pos = np.zeros((n, 2))
        self.dist = np.zeros(n)
        if world == "wall":
            b = truth.wall.bearing
            self.normal = (math.cos(b), math.sin(b))

    def reset(self, sel) -> None:
        self.pos[sel] = 0.0
        self.wrench[sel] = 0.0

    def distance(self, z: np.ndarray, rows=slice(None)) -> np.ndarray:
        """Centre-to-obstacle distance [m] of the vehicles `rows` at true height z (ceiling) or at
        their horizontal position (wall)."""
        if self.kind == "ceiling":
            return self.truth.ceiling.height - z
        pos = self.pos[rows]
        return self.truth.wall.distance - (pos[:, 0] * self.normal[0] + pos[:, 1] * self.normal[1])

    def update(self, z: np.ndarray, veh, rows=slice(None)) -> None:
        """This step's wrench from the true state (height z, sim.chain_vehicle.ChainVehicle veh) of
        the vehicles `rows` (all, or a slice of one: the engine's Python reference steps one by one)."""
        d = self.distance(z[rows], rows)
        self.dist[rows] = d
        att = veh.att[rows]
        if self.kind == "ceiling":
            om = veh.omega4[rows]
            wr = ceiling_wrench(d, self.truth, att[:, 0], att[:, 1], om * om * self.k)
        else:
            wr = wall_wrench(d, self.truth, bearing=self.truth.wall.bearing - att[:, 2])
        out = self.wrench[rows]
        out[:, 0] = wr.fx
        out[:, 1] = wr.fy
        out[:, 2] = wr.fz
        out[:, 3] = wr.tx
        out[:, 4] = wr.ty

    def advance(self, veh, rows=slice(None)) -> None:
        """The horizontal position after the step: NED speed = R^T (u, v, w) at the new attitude."""
        att, vel = veh.att[rows], veh.vel[rows]
        sph, cph, sth, cth = sin_poly(att[:, 0]), cos_poly(att[:, 0]), sin_poly(att[:, 1]), cos_poly(att[:, 1])
        sps, cps = sin_poly(att[:, 2]), cos_poly(att[:, 2])
        u, v, w = vel[:, 0], vel[:, 1], vel[:, 2]
        # the rows of Paparazzi's NED-to-body matrix (sim.fullchain.rmat_n2b), transposed
        vn = (cth * cps) * u + (sph * sth * cps - cph * sps) * v + (cph * sth * cps + sph * sps) * w
        ve = (cth * sps) * u + (sph * sth * sps + cph * cps) * v + (cph * sth * sps - sph * cps) * w
        pos = self.pos[rows]
        pos[:, 0] += vn * self.dt
        pos[:, 1] += ve * self.dt
