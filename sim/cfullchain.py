"""The full chain in C (sim/cplant/fullchain.c): a drop-in for sim.fullchain.FullChain.

`CFullChain(n, truth, sensors)` has FullChain's constructor, methods (reset, sense, glue, step)
and arrays; the arrays are numpy's and the C structs point at them. Its true vehicle is a
sim.cplant.CVerticalPlant of the truth profile built into the same extension (plant.c +
fullchain.c), so the loop calls the plant's halves directly. Reset stays in numpy (the same
operations on the same arrays). Same results bit for bit as FullChain (tested tick for tick).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from sim import cplant
from sim.cffi_build import digest, load_or_build
from sim.fullchain import ACC_FRAC, INFLOW, N_NOISE, RADS2RPM, RATE_FRAC, ChainSensors, FullChain

SOURCES = ("plant.h", "plant.c", "fullchain.h", "fullchain.c")


def cdef() -> str:
    """cffi declarations of fullchain.h (after plant.h's)."""
    text = (cplant.SRC_DIR / "fullchain.h").read_text()
    return "\n".join(ln for ln in text.splitlines() if not ln.lstrip().startswith("#"))


def build(verbose: bool = False):
    """Build the plant + full chain extension if needed and import it; (ffi, lib)."""
    tag = digest([cplant.SRC_DIR / n for n in SOURCES] + [Path(__file__), Path(cplant.__file__)], cplant.CFLAGS)
    return load_or_build(f"_cfull_{tag}", cplant._cdef() + "\n" + cdef(),
                         '#include "plant.h"\n#include "fullchain.h"\n',
                         [str(cplant.SRC_DIR / "plant.c"), str(cplant.SRC_DIR / "fullchain.c")],
                         [str(cplant.SRC_DIR)], cplant.CFLAGS, verbose=verbose)


_ARRAYS = ("acc_bfp", "rate_bfp", "rpm_obs", "ins_z", "ins_vz", "vib_phase", "spec_z", "z_hist", "vz_hist")


def fill_struct(fc, ffi, chain: FullChain) -> None:
    """Point a cfull_t at a FullChain's arrays and give it the sensor constants."""
    s = chain.s
    fc.n = chain.n
    fc.dt_cycles = chain.dt / (2.0 * math.pi)
    fc.vib_amp = s.vib_amp
    fc.acc_sigma, fc.acc_lsb, fc.acc_lsb_bfp = chain.acc_sigma, s.acc_lsb, s.acc_lsb * ACC_FRAC
    fc.gyro_sigma, fc.gyro_lsb, fc.gyro_lsb_bfp = s.gyro_sigma, s.gyro_lsb, s.gyro_lsb * RATE_FRAC
    for j in range(3):
        fc.acc_bias[j], fc.gyro_bias[j] = s.acc_bias[j], s.gyro_bias[j]
    fc.pos_sigma, fc.speed_sigma, fc.rads2rpm = s.pos_sigma, s.speed_sigma, RADS2RPM
    fc.rpm_period, fc.mocap_period, fc.hist_len = s.rpm_period, s.mocap_period, chain.hist_len
    for name in _ARRAYS:
        a = getattr(chain, name)
        if not a.flags.c_contiguous or a.dtype != np.float64:
            raise ValueError(f"{name} must be a contiguous float64 array")
        setattr(fc, name, ffi.cast("double *", a.ctypes.data))
    fc.tick = ffi.cast("int64_t *", chain.tick.ctypes.data)


class CFullChain(FullChain):
    """n true vehicles with their sensors, sensed and stepped in C (see sim.fullchain.FullChain)."""

    def __init__(self, n: int, truth, sensors: ChainSensors = ChainSensors(), ext=None, inflow: float = INFLOW):
        self.ffi, self.lib = build() if ext is None else ext
        super().__init__(n, truth, sensors, plant=cplant.CVerticalPlant(n, truth, ext=(self.ffi, self.lib)),
                         inflow=inflow)
        self.plant._pl.inflow = self.inflow
        self._fc = self.ffi.new("cfull_t *")
        fill_struct(self._fc, self.ffi, self)
        self._zsp = self.ffi.new("cplant_in_t *")
        self._zsp_buf = np.zeros(n)

    def sense(self, noise: np.ndarray) -> None:
        nz = np.ascontiguousarray(noise, dtype=np.float64)
        if nz.shape != (self.n, N_NOISE):
            raise ValueError(f"noise has shape {nz.shape}; expected ({self.n}, {N_NOISE})")
        self.lib.cfull_sense(self._fc, self.plant._pl, self.ffi.cast("double *", nz.ctypes.data))

    def step(self, mode, vz_sp, throttle, z_sp=None) -> None:
        pl = self.plant
        zsp = self.ffi.NULL
        if z_sp is not None:
            np.copyto(self._zsp_buf, np.broadcast_to(np.asarray(z_sp, dtype=np.float64), (self.n,)))
            self._zsp.data = self.ffi.cast("char *", self._zsp_buf.ctypes.data)
            self._zsp.stride, self._zsp.is_float = 8, 0
            zsp = self._zsp
        self.lib.cfull_step(self._fc, pl._pl, pl._mode(mode), pl._input(0, vz_sp), pl._input(1, throttle), zsp)
