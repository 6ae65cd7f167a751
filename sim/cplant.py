"""The closed-loop vertical plant in C (sim/cplant/plant.c): a drop-in for sim.plant.VerticalPlant.

`CVerticalPlant(n, params, variant=None, airflow=True)` has VerticalPlant's constructor,
methods (step, reset, set_hover_height, hover_state) and attributes (z, vz, acc_z, omega,
f_ext: float64 arrays of shape (n,), updated in place). The arrays are numpy's; the C
state struct points at them, so they are views on the C state. One C call steps all N
vehicles; reset is one C call over the selected indices.

Same results bit for bit: the C code performs numpy's IEEE double operations in numpy's
order (compiled with -ffp-contract=off, no FMA; -fno-math-errno and the dynamic vector cost
model only let gcc vectorise the Eq 18 loop with the same correctly rounded divpd/sqrtpd), and
every constant is computed here with
the numpy plant's own objects (VerticalLoop, ThrottleMap, VerticalDynamics, Eq18Batch).
Inputs of step: mode as int64 (other integer types are converted), vz_sp and throttle as
float64 or float32 arrays, strided views allowed (a float32 throttle is multiplied by
9600 in float32, as numpy's multiply does); anything else is converted to float64 first.

The plant is part of the one cffi extension (sim.extension: core, plant, full chain, engine);
``ext=`` takes the pair a harness.module.Core was built on, so they share it.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from sim import extension
from sim.groundeffect import Eq18Batch, GroundEffect
from sim.plant import G, VerticalPlant, reset_selection
from sim.quadrotor import VerticalDynamics
from sim.task_world import task_world
from sim.vertical_loop import (CLIMB, FF_MAX, HOVER, REF_OMEGA, REF_ZETA, THROTTLE, ThrottleMap,
                               VerticalLoop)

SRC_DIR = Path(__file__).resolve().parent / "cplant"


def build(verbose: bool = False):
    """The one extension (sim.extension) the plant is part of; (ffi, lib). The plant's constants
    are set at run time, so any profile's extension serves: this is the default profile's."""
    return extension.build(verbose=verbose)


_LOOP_ARRAYS = ("z_ref", "zd_ref", "zdd_ref", "z_sp", "sum_err", "x", "p", "cmd")
_STATE_ARRAYS = ("z", "vz", "acc_z", "f_ext", "z_ned", "w", "wd", "omega", "act_x1", "act_x2", "act_y2",
                 "spd_y", "spd_x1", "spd_x2", "spd_y2") + _LOOP_ARRAYS


class CVerticalPlant:
    """N vehicles in closed loop, vertical axis only, stepped in C (see sim.plant.VerticalPlant).

    Also `loop` (variant, adapt, z_ref, zd_ref, zdd_ref, z_sp, sum_err, x, p, cmd, mode) and
    `dyn` (k4, z_ned, w, wd, acc_z, omega) expose the internal state as shared numpy views.
    """

    CLIMB, HOVER, THROTTLE = CLIMB, HOVER, THROTTLE

    hover_state = VerticalPlant.hover_state
    f_ext_at = VerticalPlant.f_ext_at
    ceiling_contact = VerticalPlant.ceiling_contact

    def set_hover_height(self, z_sp) -> None:
        """VerticalPlant.set_hover_height, every vehicle off the descent memo first (it writes state)."""
        self.lib.cplant_memo_release(self.c_plant)
        VerticalPlant.set_hover_height(self, z_sp)

    def __init__(self, n: int, params, variant: str | None = None, airflow: bool = True, ext=None, world=None):
        if n < 1:
            raise ValueError(f"n = {n}: need at least one vehicle")
        # ext: the (ffi, lib) pair of sim.extension to share (a Core's); default build()
        self.ffi, self.lib = ffi, lib = build() if ext is None else ext
        self.n = n
        self.params = params
        self.airflow = bool(airflow)
        lp = VerticalLoop(1, params, variant)          # constants, exactly as the numpy loop has them
        dy = VerticalDynamics(1, params)
        self.variant = lp.variant
        self.map = ThrottleMap(params)
        self.ge = GroundEffect.from_params(params)
        eq = Eq18Batch(1, self.ge)
        if lp.dt != dy.dt:
            raise ValueError("loop and dynamics tick lengths differ")

        self._buf = np.zeros((len(_STATE_ARRAYS), n))
        st = {name: self._buf[k] for k, name in enumerate(_STATE_ARRAYS)}
        self._mode_state = np.full(n, CLIMB, dtype=np.int64)
        pl = self.c_plant = ffi.new("cplant_t *")
        for name, arr in st.items():
            setattr(pl, name, ffi.cast("double *", arr.ctypes.data))
        pl.mode = ffi.cast("int64_t *", self._mode_state.ctypes.data)
        pl.n = n
        pl.authors, pl.adapt, pl.airflow = int(lp.authors), int(lp.adapt), int(self.airflow)
        pl.pi, pl.ki_pos = int(bool(lp.kp or lp.ki)), int(lp.ki > 0)
        pl.dt, pl.neg_inv_tau, pl.zd_lo, pl.zd_hi = lp.dt, -lp.inv_tau, lp.zd_lo, lp.zd_hi
        pl.ref_damp, pl.ref_omega2 = -2.0 * REF_ZETA * REF_OMEGA, REF_OMEGA ** 2
        pl.neg_kd8, pl.neg_kp2, pl.neg_ki256, pl.ki256 = -lp.kd8, -lp.kp2, -lp.ki256, lp.ki256
        pl.x_nominal, pl.inv_x_nominal = lp.x_nominal, 1.0 / lp.x_nominal
        pl.ff_nominal = min(G / lp.x_nominal, FF_MAX)
        m = self.map
        pl.map_scale, pl.omega_cap = m.scale, m.omega_cap
        pl.hover_den = m.n_rotors * m.k_over_m * m.omega_max ** 2
        pl.k4, pl.neg_k4, pl.kd_z = dy.k4, -dy.k4, dy.kd_z
        pl.act.b0, pl.act.b1, pl.act.a0, pl.act.a1 = dy.actuator.sections[0]
        if lp.speed_filter is not None:
            pl.spd.b0, pl.spd.b1, pl.spd.a0, pl.spd.a1 = lp.speed_filter.sections[0]
        pl.ge_zmin, pl.ge_c1, pl.ge_g_e = self.ge.z_min, eq.c1, G + self.ge.e
        for k, (c2, coef) in enumerate(eq.terms):
            pl.ge_c2[k], pl.ge_coef[k] = c2, coef
        self.world = w = task_world(params) if world is None else world   # the task's world (sim.task_world)
        pl.world = w.kind
        for f in dataclasses.fields(w):
            if f.name != "kind":
                setattr(pl, f.name, getattr(w, f.name))

        self.z, self.vz, self.acc_z, self.omega, self.f_ext = (st[k] for k in ("z", "vz", "acc_z", "omega", "f_ext"))
        self.loop = SimpleNamespace(variant=lp.variant, authors=lp.authors, adapt=lp.adapt, mode=self._mode_state,
                                    **{k: st[k] for k in _LOOP_ARRAYS})
        self.dyn = SimpleNamespace(k4=dy.k4, z_ned=st["z_ned"], w=st["w"], wd=st["wd"], acc_z=self.acc_z,
                                   omega=self.omega)
        # step inputs: the last array seen (kept alive, so its address stays valid) and fallbacks
        self._inputs = [[None, ffi.new("cplant_in_t *"), np.zeros(n)] for _ in range(2)]
        self._mode_in, self._mode_ptr = None, None
        self._mode_buf = np.zeros(n, dtype=np.int64)
        self.reset(None, params.episode.start_height)

    # ---------------------------------------------------------------- inputs
    def _mode(self, mode) -> object:
        if mode is self._mode_in:
            return self._mode_ptr
        if (isinstance(mode, np.ndarray) and mode.dtype == np.int64 and mode.shape == (self.n,)
                and mode.flags.c_contiguous):
            self._mode_in, self._mode_ptr = mode, self.ffi.cast("int64_t *", mode.ctypes.data)
            return self._mode_ptr
        np.copyto(self._mode_buf, mode, casting="unsafe")
        return self.ffi.cast("int64_t *", self._mode_buf.ctypes.data)

    def _input(self, k: int, a) -> object:
        slot = self._inputs[k]
        if a is slot[0]:
            return slot[1]
        cin = slot[1]
        if (isinstance(a, np.ndarray) and a.dtype in (np.float64, np.float32) and a.shape == (self.n,)
                and a.flags.aligned):
            slot[0] = a
            cin.data = self.ffi.cast("char *", a.ctypes.data)
            cin.stride = a.strides[0]
            cin.is_float = int(a.dtype == np.float32)
            return cin
        slot[0] = None                       # converted each call (contents may change)
        buf = slot[2]
        np.copyto(buf, a, casting="unsafe")
        cin.data = self.ffi.cast("char *", buf.ctypes.data)
        cin.stride, cin.is_float = 8, 0
        return cin

    # ------------------------------------------------------------------ API
    def reset(self, mask: np.ndarray | None = None, z0: float | np.ndarray = 1.0) -> None:
        """Selected vehicles (all if mask is None) hover at rest at height z0 (VerticalPlant.reset)."""
        picked = reset_selection(self.n, mask, z0)
        if picked is None:
            return
        mask, z0a = picked
        idx = np.arange(self.n, dtype=np.int64) if mask is None else np.flatnonzero(mask).astype(np.int64)
        z0a = np.ascontiguousarray(z0a, dtype=np.float64)
        self.lib.cplant_reset(self.c_plant, self.ffi.from_buffer("int64_t[]", idx), idx.size,
                              self.ffi.from_buffer("double[]", z0a))

    def descent_memo(self, z0: float, vz_sp: float, ticks: int, chains: int = 4096, chain_ticks: int = 1024) -> None:
        """Step once, and from then on replay, the trajectory every vehicle reset at z0 and
        commanded CLIMB at vz_sp (up, m/s) follows, and the chains of ticks that leave it (plant.h,
        cplant_memo_build): for the engine's ticks (cplant_step_one), the same bits; ``sync()``
        before reading more than z, vz, acc_z, f_ext and the loop's mode."""
        if ticks < 1 or chains < 0 or chain_ticks < 1:
            raise ValueError(f"ticks = {ticks}, chains = {chains}, chain_ticks = {chain_ticks}: need >= 1, >= 0, >= 1")
        f, lib = self.ffi, self.lib
        self._memo = np.empty((ticks, lib.CPLANT_MEMO_FIELDS))
        self._memo_at = np.empty((self.n, 4), np.int64)
        self._chain = np.empty((chains, chain_ticks, lib.CPLANT_CHAIN_FIELDS))   # touched as recorded
        self._chain_len, self._chain_root = np.zeros(chains, np.int64), np.zeros(chains, np.int64)
        self._chain_of_row = np.empty(ticks, np.int64)

        def p(ctype, a):
            return f.cast(ctype, a.ctypes.data)
        lib.cplant_memo_build(self.c_plant, p("double *", self._memo), ticks, p("int64_t *", self._memo_at),
                              float(z0), float(vz_sp), p("double *", self._chain), chains, chain_ticks,
                              p("int64_t *", self._chain_len), p("int64_t *", self._chain_root),
                              p("int64_t *", self._chain_of_row))

    def on_memo(self) -> np.ndarray:
        """Vehicles whose state is replayed (a descent row or a chain node; none without a memo)."""
        at = getattr(self, "_memo_at", None)
        return np.zeros(self.n, bool) if at is None else (at[:, 0] >= 0) | ((at[:, 1] >= 0) & (at[:, 3] == 0))

    def sync(self) -> None:
        """Every state array up to date for vehicles on the descent memo (they stay on it)."""
        self.lib.cplant_memo_sync(self.c_plant)

    def step(self, mode: np.ndarray, vz_sp: np.ndarray, throttle: np.ndarray) -> None:
        """One 1/512 s tick for all vehicles (VerticalPlant.step), one C call."""
        self.lib.cplant_step(self.c_plant, self._mode(mode), self._input(0, vz_sp), self._input(1, throttle))


def make_plant(n: int, params, kind: str = "c", **kw):
    """The batch plant: kind "c" (CVerticalPlant, or VerticalPlant with a warning when the C
    extension cannot be built) or "numpy" (VerticalPlant). kw: variant, airflow."""
    if kind not in ("c", "numpy"):
        raise ValueError(f"plant {kind!r}: use 'c' or 'numpy'")
    if kind == "c":
        try:
            build()
        except Exception as exc:  # no compiler or cffi: the numpy plant gives the same results
            import warnings
            warnings.warn(f"C plant unavailable ({exc}); using the numpy plant", RuntimeWarning, stacklevel=2)
        else:
            return CVerticalPlant(n, params, **kw)
    return VerticalPlant(n, params, **kw)
