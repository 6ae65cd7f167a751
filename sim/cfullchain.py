"""The full chain in C (sim/cplant/fullchain.c): a drop-in for sim.fullchain.FullChain.

`CFullChain(n, truth, sensors, wobble=...)` has FullChain's constructor, methods (reset, sense, glue, step)
and arrays; the arrays are numpy's and the C structs point at them. Its true vehicle is a
sim.cplant.CVerticalPlant of the truth profile in the same extension (sim.extension: core, plant,
chain, engine), so the chain calls the plant's halves directly. Reset stays in numpy (the same
operations on the same arrays). Same results bit for bit as FullChain (tested tick for tick).
"""
from __future__ import annotations

import math

import numpy as np

from sim import cplant
from sim.chain_vehicle import Wobble
from sim.fullchain import ACC_FRAC, N_NOISE, RADS2RPM, RATE_FRAC, ChainSensors, FullChain

_ARRAYS = ("acc_bfp", "rate_bfp", "rpm_obs", "ins_z", "ins_vz", "vib_phase", "acc_nf", "ins_vn", "ins_att", "ins_rmat",
           "z_hist", "vz_hist", "body_hist")
#: the true vehicle's arrays (sim.chain_vehicle.ChainVehicle)
_VEH_ARRAYS = ("att", "att_sp", "rates", "vel", "dist", "spec", "omega4", "act_x1", "act_x2", "act_y2")


def fill_struct(fc, ffi, chain: FullChain) -> None:
    """Point a cfull_t at a FullChain's arrays and give it the sensor constants."""
    s = chain.s
    fc.n = chain.n
    fc.dt_cycles = chain.dt / (2.0 * math.pi)
    fc.vib_amp = s.vib_amp
    fc.acc_sigma, fc.acc_lsb, fc.acc_lsb_bfp = chain.acc_sigma, s.acc_lsb, s.acc_lsb * ACC_FRAC
    fc.acc_shaped = int(chain.acc_shape is not None)
    fc.nf_b0, fc.nf_b1, fc.nf_a0, fc.nf_a1 = chain.acc_shape or (0.0, 0.0, 0.0, 0.0)
    fc.gyro_sigma, fc.gyro_lsb, fc.gyro_lsb_bfp = s.gyro_sigma, s.gyro_lsb, s.gyro_lsb * RATE_FRAC
    for j in range(3):
        fc.acc_bias[j], fc.gyro_bias[j] = s.acc_bias[j], s.gyro_bias[j]
    fc.pos_sigma, fc.speed_sigma, fc.rads2rpm = s.pos_sigma, s.speed_sigma, RADS2RPM
    fc.rpm_period, fc.mocap_period, fc.hist_len = s.rpm_period, s.mocap_period, chain.hist_len
    veh = chain.veh
    fc.dt, fc.dist_a, fc.neg_k_g = veh.dt, veh.dist_a, veh.neg_k_g
    for j in range(3):
        fc.dist_b[j], fc.kp[j], fc.kd[j], fc.mix[j] = veh.dist_b[j], veh.kp[j], veh.kd[j], veh.mix[j]
    fc.k, fc.l, fc.arm_x_ixx, fc.arm_y_iyy = veh.k, veh.l, veh.arm_x_ixx, veh.arm_y_iyy
    fc.c_p, fc.c_q, fc.kd_x, fc.kd_y, fc.neg_mu = veh.c_p, veh.c_q, veh.kd_x, veh.kd_y, veh.neg_mu
    for owner, names in ((chain, _ARRAYS), (veh, _VEH_ARRAYS)):
        for name in names:
            a = getattr(owner, name)
            if not a.flags.c_contiguous or a.dtype != np.float64:
                raise ValueError(f"{name} must be a contiguous float64 array")
            setattr(fc, name, ffi.cast("double *", a.ctypes.data))
    fc.tick = ffi.cast("int64_t *", chain.tick.ctypes.data)
    # C's own trig cache (fullchain.h cfull_t.trig): NaN keys, so each vehicle's first step evaluates the polynomials
    chain.trig_cache = np.full((chain.n, 9), np.nan)
    fc.trig = ffi.cast("double *", chain.trig_cache.ctypes.data)
    # the obstacle world (sim.chain_world: its wrench computed in cfull_step_one); NULL: the ground world
    fc.wrench = ffi.NULL if chain.world is None else ffi.cast("double *", chain.world.wrench.ctypes.data)
    fc.world = ffi.NULL if chain.world is None else chain.world.c
    # the horizontal loop's speed set-point (sim.chain_task: a wall task); NULL: the hover's zero speed
    fc.vn_sp = ffi.NULL if chain.vn_sp is None else ffi.cast("double *", chain.vn_sp.ctypes.data)


class CFullChain(FullChain):
    """n true vehicles with their sensors, sensed and stepped in C (see sim.fullchain.FullChain)."""

    def __init__(self, n: int, truth, sensors: ChainSensors | None = None, ext=None, inflow: float | None = None,
                 wobble: Wobble = Wobble(), world: str = "ground"):
        self.ffi, self.lib = cplant.build() if ext is None else ext
        super().__init__(n, truth, sensors, plant=cplant.CVerticalPlant(n, truth, ext=(self.ffi, self.lib)),
                         inflow=inflow, wobble=wobble, world=world, ext=(self.ffi, self.lib))
        self.plant.c_plant.inflow = self.inflow
        self.c_chain = self.ffi.new("cfull_t *")
        fill_struct(self.c_chain, self.ffi, self)
        self._in = [self.ffi.new("cplant_in_t *") for _ in range(3)]
        self._keep: list = [None, None, None]
        self._mode = np.zeros(n, np.int64)

    def speed_setpoints(self) -> np.ndarray:
        super().speed_setpoints()
        self.c_chain.vn_sp = self.ffi.cast("double *", self.vn_sp.ctypes.data)
        return self.vn_sp

    def _input(self, k: int, a) -> object:
        """cplant_in_t over a float64 or float32 array of n (strided views too; a float32 throttle
        is multiplied by 9600 in float32, as numpy does); anything else becomes float64."""
        a = np.asarray(a)
        if a.dtype not in (np.float64, np.float32) or a.shape != (self.n,) or not a.flags.aligned:
            a = np.ascontiguousarray(np.broadcast_to(a, (self.n,)), dtype=np.float64)
        self._keep[k] = a
        c = self._in[k]
        c.data = self.ffi.cast("char *", a.ctypes.data)
        c.stride, c.is_float = a.strides[0], int(a.dtype == np.float32)
        return c

    def sense(self, noise: np.ndarray) -> None:
        nz = np.ascontiguousarray(noise, dtype=np.float64)
        if nz.shape != (self.n, N_NOISE):
            raise ValueError(f"noise has shape {nz.shape}; expected ({self.n}, {N_NOISE})")
        self.lib.cfull_sense(self.c_chain, self.plant.c_plant, self.ffi.cast("double *", nz.ctypes.data))

    def step(self, mode, vz_sp, throttle, z_sp=None) -> None:
        np.copyto(self._mode, mode, casting="unsafe")
        zsp = self.ffi.NULL if z_sp is None else self._input(2, z_sp)
        # a ceiling or wall world: cfull_step_one evaluates its wrench and advances its position
        self.lib.cfull_step(self.c_chain, self.plant.c_plant, self.ffi.cast("int64_t *", self._mode.ctypes.data),
                            self._input(0, vz_sp), self._input(1, throttle), zsp)
