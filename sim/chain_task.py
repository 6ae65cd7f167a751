"""The glue of a ceiling or wall task in the full chain: the core's distance from the INS, its
commands on the task's axis (airflow_oa.c's task glue, docs/flight_plans.md, in numpy).

The ground task's glue is sim.fullchain.FullChain.glue (the height above the ground). A ceiling
or wall task flies the same core in distances (docs/task_worlds.md); this turns the chain's INS
into the distance and the core's commands into set-points on the task's axis:

  ceiling  distance = ceiling.height - INS height, its rate = -INS vertical speed; a climb at vz
           (away) is a vertical speed of -vz, a hover at distance d holds the height ceiling - d.
  wall     the motion capture's horizontal position (the true position of mocap_delay ticks ago,
           a fix every mocap_period ticks, pos_sigma of white noise from this glue's own stream:
           the chain's N_NOISE normals are the ground's) gives distance = wall.distance -
           position . n, n the wall's NED direction (wall.bearing); its rate = -INS NED speed . n.
           A climb at vz is the speed set-point -vz n (guidance_h_set_vel), a hover at distance d
           the speed set-point SPEED_GAIN/2 (distance - d) n (guidance_h_set_pos, damping 0.71);
           the chain's horizontal loop (-K v, K = 3 1/s, the hover's speed hold) is given
           v_sp + (v_sp - v) (SPEED_GAIN / K - 1), so the speed loop's gain is SPEED_GAIN; the
           vertical loop holds the take-off height. A throttle command holds the position (the
           glue has none for a wall: the core's blind climb flies a climb command there).

The true distance (`distance`) is the one the world's wrench is evaluated at (sim.chain_world).
The glue is C (sim/engine/chain_task.c, one copy): the engine's C loop calls it per tick through
aoa_engine_t.task, its Python reference through `sense` and `command`, so both fly the same bits.
"""
from __future__ import annotations

import math

import numpy as np

from codegen.module_config import WALL_AXIS
from sim.plant import G

TASKS = ("ceiling", "wall")
#: m/s, the wall glue's horizontal speed limit (Paparazzi's guidance_h reference speed bound): a
#: return at episode.return_speed (1 m/s) could not stop within return_tol of the start point
SPEED_MAX = 0.5


class ChainTask:
    """The task glue of chain (a sim.cfullchain.CFullChain with the task's world) for params' [task];
    ``c`` is its C struct (chain_task.h aoa_task_t) over this object's arrays, on the chain's extension."""

    def __init__(self, chain, params, seed: int = 1, z_fly: float = 1.0):
        kind = params.task.obstacle
        if kind not in TASKS:
            raise ValueError(f"task.obstacle = {kind!r}: the chain's task glue is for {', '.join(TASKS)} "
                             f"(the ground's is FullChain.glue)")
        if chain.world is None or chain.world.kind != kind:
            have = "ground" if chain.world is None else chain.world.kind
            raise ValueError(f"a {kind} task flies in the {kind} world (world={kind!r}); the chain has the {have} world")
        if not hasattr(chain, "c_chain"):
            raise ValueError("the task glue is C: it needs a sim.cfullchain.CFullChain (the numpy FullChain has no cfull_t)")
        self.kind, self.chain, self.truth = kind, chain, chain.truth
        self.n = n = chain.n
        self.z_fly = float(z_fly)
        self.ffi, self.lib = ffi, lib = chain.ffi, chain.lib
        c = self.c = ffi.new("aoa_task_t *")
        c.n, c.z_fly = n, self.z_fly
        if kind == "ceiling":
            c.kind, c.ceil_h = lib.CWORLD_CEILING, self.truth.ceiling.height
            return
        b = self.truth.wall.bearing
        side = math.pi / 2 if WALL_AXIS[params.task.signal] == 2 else 0.0   # the body axis the core reads
        if abs(math.remainder(b - side, 2 * math.pi)) > math.radians(5.0):  # the chain flies at heading 0
            raise ValueError(f"task.signal = {params.task.signal!r} reads the wall along body "
                             f"{'y' if side else 'x'}, but the truth's wall.bearing = {b:g} rad puts it "
                             f"elsewhere (the chain flies at heading 0): set wall.bearing = {side:g}")
        self.normal = np.array([math.cos(b), math.sin(b)])
        s = chain.s
        self.period, self.hist_len, self.pos_sigma = s.mocap_period, chain.hist_len, s.pos_sigma
        self.hist = np.zeros((n, self.hist_len, 2))
        self.ins_pos = np.zeros((n, 2))
        self.meas = np.full(n, float(self.truth.wall.distance))
        self.gens: list = [None] * n
        self._gen_ptrs = ffi.new("void *[]", n)
        for i in range(n):
            self.restart(i, np.random.default_rng(np.random.SeedSequence([seed, i, 21])))
        k = -chain.veh.neg_k_g * G                      # the chain's horizontal speed gain K
        gain = 1.0 / params.guidance.ref_tau             # guidance's speed loop gain
        self.boost = gain / k - 1.0                      # K (1 + boost) = gain
        self.kp = gain / 4.0                             # the hover's distance gain: critically damped
        self.vmax = SPEED_MAX
        self.vn_sp = chain.speed_setpoints()
        c.kind, c.wall_d, (c.nx, c.ny) = lib.CWORLD_WALL, self.truth.wall.distance, self.normal
        c.pos_sigma, c.boost, c.kp, c.vmax = self.pos_sigma, self.boost, self.kp, self.vmax
        c.period, c.hist_len = self.period, self.hist_len
        for name in ("hist", "ins_pos", "meas"):
            setattr(c, name, ffi.cast("double *", getattr(self, name).ctypes.data))
        c.gen = self._gen_ptrs

    def restart(self, i: int, gen) -> None:
        """Vehicle i's glue afresh (a vehicle reset at the take-off point): an empty position history,
        the fix at the take-off point, and ``gen`` (a numpy Generator) for its motion-capture noise."""
        if self.kind != "wall":
            return
        from sim.cffi_build import bitgen_address
        self.hist[i] = 0.0
        self.ins_pos[i] = 0.0
        self.meas[i] = float(self.truth.wall.distance)
        self.gens[i] = gen
        self._gen_ptrs[i] = self.ffi.cast("void *", bitgen_address(gen))

    def distance(self, i: int) -> float:
        """Vehicle i's true distance to the obstacle now [m]."""
        ch = self.chain
        return float(self.lib.aoa_task_distance(self.c, ch.c_chain, ch.plant.c_plant, i))

    def sense(self, i: int, si) -> None:
        """After cfull_sense_one of vehicle i and the glue: its distance and rate into the core's sensor
        struct si (an aoa_sensors_t * of vehicle i)."""
        self.lib.aoa_task_sense(self.c, self.chain.c_chain, i, si)

    def command(self, i: int, cmd_mode: int, mode: int, vz_sp: float, z_sp: float) -> tuple[int, float, float]:
        """The vertical loop's (mode, vz_sp up, z_sp height) for vehicle i from the core's command
        (cmd_mode a CommandMode, mode its loop mode, vz_sp and z_sp in distances); a wall task
        also writes the horizontal speed set-point."""
        m, v, z = self.ffi.new("int64_t *", mode), self.ffi.new("double *", vz_sp), self.ffi.new("double *", z_sp)
        self.lib.aoa_task_command(self.c, self.chain.c_chain, i, int(cmd_mode), m, v, z)
        return int(m[0]), float(v[0]), float(z[0])
