"""The closed-loop vertical plant the RL environment steps: N vehicles at 512 Hz.

Per tick: Paparazzi vertical loop (sim.vertical_loop, variant "paparazzi" or
"authors") -> throttle-to-rotor-speed map -> actuator dynamics (2nd-order
Butterworth, 15 Hz) -> level-flight dynamics (sim.quadrotor.VerticalDynamics,
Eq 5) with the Eq 18 airflow force applied to the body -> ground contact
(height never below 0; a vehicle on the ground stops descending).

The airflow force is Eq 18 as fitted (bias e included), evaluated at the
height at the start of the tick; `f_ext` always holds Eq 18 at the current
height (0 when airflow=False). The constant part e is absorbed by the
adaptive hover throttle / integrator like any other constant load.

The loop sees the true height, speed and NED acceleration (the paper's flight
used an external positioning system); measurement noise belongs to the state
signal (sim.noise) and the full-chain sensors (sim.sensors).
"""
from __future__ import annotations

import numpy as np

from codegen.protocol import Column, CommandMode, save_command
from sim.groundeffect import Eq18Batch, GroundEffect
from sim.quadrotor import VerticalDynamics
from sim.task_world import CEILING, GROUND, WALL, task_world
from sim.vertical_loop import CLIMB, HOVER, THROTTLE, ThrottleMap, VerticalLoop

G = 9.81

#: plant mode of each core command mode (codegen.protocol.CommandMode); a passive module
#: (NONE) leaves the vehicle in the flight plan's hover
MODE_OF_COMMAND = np.zeros(len(CommandMode), dtype=np.int64)
MODE_OF_COMMAND[[CommandMode.NONE, CommandMode.CLIMB, CommandMode.HOVER, CommandMode.THROTTLE]] = (
    HOVER, CLIMB, HOVER, THROTTLE)


def decision_commands(params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant command of each decision action of the reference sims, by Q column
    (codegen.protocol.Column): (mode, vz_sp [m/s, up], throttle) arrays.

    no-action: the flight plan's descent (CLIMB at -descent_speed); hover: CLIMB at 0 m/s;
    save: episode.save_form (full_thrust: THROTTLE 1.0, throttle: THROTTLE save_throttle,
    climb: CLIMB at save_climb_speed), as the C core's AOA_SAVE_MODE.
    """
    save_mode, save_vz, save_thr = save_command(params.episode)
    save = (int(MODE_OF_COMMAND[save_mode]), save_vz, save_thr)
    cmd = {Column.NO_ACTION: (CLIMB, -params.guidance.descent_speed, 0.0), Column.SAVE: save,
           Column.HOVER: (CLIMB, 0.0, 0.0)}
    mode, vz, thr = zip(*(cmd[c] for c in Column))
    return np.array(mode, dtype=np.int64), np.array(vz, dtype=np.float64), np.array(thr, dtype=np.float64)


def reset_selection(n: int, mask: np.ndarray | None, z0: float | np.ndarray):
    """Check a reset request: (mask as booleans or None for all, z0 of the selected vehicles),
    or None when the mask selects nobody."""
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"mask has shape {mask.shape}; expected ({n},) booleans")
        if not mask.any():
            return None
    sel = slice(None) if mask is None else mask
    n_sel = n if mask is None else int(mask.sum())
    z0a = np.broadcast_to(np.asarray(z0, dtype=np.float64), (n,))[sel] if np.ndim(z0) else \
        np.full(n_sel, float(z0))
    if np.any(z0a < 0):
        raise ValueError("z0 must be >= 0 (height above the ground)")
    return mask, z0a


class VerticalPlant:
    """N vehicles in closed loop, vertical axis only (level flight).

    Attributes (float64, shape (n,), updated in place by `step`/`reset`):
    z height above ground [m, up], vz [m/s, up], acc_z accelerometer specific
    force body z [m/s^2, about -9.81 at hover], omega mean rotor speed [rad/s],
    f_ext Eq 18 F_ext,z/m at z [N/kg] (0 without airflow).
    """

    CLIMB, HOVER, THROTTLE = CLIMB, HOVER, THROTTLE

    def __init__(self, n: int, params, variant: str | None = None, airflow: bool = True, world=None):
        if n < 1:
            raise ValueError(f"n = {n}: need at least one vehicle")
        self.n = n
        self.params = params
        self.airflow = bool(airflow)
        # the task's world (sim.task_world): z, vz the distance to the obstacle and its rate
        self.world = task_world(params) if world is None else world
        self.loop = VerticalLoop(n, params, variant)
        self.variant = self.loop.variant
        self.map = ThrottleMap(params)
        self.dyn = VerticalDynamics(n, params)
        self.ge = GroundEffect.from_params(params)
        self._eq18 = Eq18Batch(n, self.ge)
        self.z = np.ones(n)
        self.vz = np.zeros(n)
        self.acc_z = self.dyn.acc_z
        self.omega = self.dyn.omega
        self.f_ext = np.zeros(n)
        self._omega_cmd = np.zeros(n)
        self._zd_sp = np.zeros(n)
        self.reset(None, params.episode.start_height)

    def hover_state(self, z0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotor speed [rad/s], throttle command [1/9600]) of steady hover at heights z0."""
        f = self.f_ext_at(z0) if self.airflow else np.zeros_like(z0)
        thrust = G + f                                   # wd = g - thrust + F_ext = 0
        omega = np.sqrt(thrust / self.dyn.k4)
        return omega, self.map.cmd_for_accel(thrust)

    def f_ext_at(self, z: np.ndarray) -> np.ndarray:
        if self.world.kind != GROUND:
            return self.world.force(z)
        out = np.empty(z.shape)
        Eq18Batch(z.size, self.ge).evaluate(z.ravel(), out.ravel())
        return out

    def reset(self, mask: np.ndarray | None = None, z0: float | np.ndarray = 1.0) -> None:
        """Selected vehicles (all if mask is None) hover at rest at height z0, with
        loop, filter and integrator state at the hover steady state."""
        picked = reset_selection(self.n, mask, z0)
        if picked is None:
            return
        mask, z0a = picked
        sel = slice(None) if mask is None else mask
        omega, cmd = self.hover_state(z0a)
        zn = self.world.ned_of(z0a)                      # the NED height (ground: -z0)
        self.loop.reset(mask, zn if mask is None else self._full(zn, mask), cmd if mask is None
                        else self._full(cmd, mask))
        self.dyn.reset(mask, zn if mask is None else self._full(zn, mask),
                       omega if mask is None else self._full(omega, mask))
        if self.world.kind == WALL:                      # the wall's speed loop holds the distance; level
            self.loop.z_sp[sel] = z0a
            self.dyn.acc_z[sel] = -G
        self.z[sel] = z0a
        self.vz[sel] = 0.0
        self.f_ext[sel] = self.f_ext_at(z0a) if self.airflow else 0.0

    def _full(self, vals: np.ndarray, mask: np.ndarray) -> np.ndarray:
        out = np.zeros(self.n)
        out[mask] = vals
        return out

    def step(self, mode: np.ndarray, vz_sp: np.ndarray, throttle: np.ndarray) -> None:
        """One 1/512 s tick for all vehicles.

        mode: per vehicle CLIMB (0), HOVER (1) or THROTTLE (2); vz_sp: climb
        speed set-point, up positive [m/s] (CLIMB); throttle: direct throttle in
        [0, 1] (THROTTLE). HOVER holds the height at which HOVER was entered.
        """
        dyn, kind = self.dyn, self.world.kind
        if kind == WALL:
            self._wall_step(np.asarray(mode), np.asarray(vz_sp, dtype=np.float64))
            return
        if kind == CEILING:
            np.copyto(self._zd_sp, vz_sp)                # away from the ceiling is down, NED +
        else:
            np.negative(vz_sp, out=self._zd_sp)
        cmd = self.loop.run(mode, self._zd_sp, throttle, dyn.z_ned, dyn.w, dyn.wd)
        self.map.omega(cmd, self._omega_cmd)
        dyn.step(self._omega_cmd, self.f_ext if self.airflow else None)
        if dyn.z_ned.max() >= 0.0:
            self.ground_contact()
        if kind == CEILING:
            self.ceiling_contact()
            np.add(dyn.z_ned, self.world.ceil_z, out=self.z)   # the distance below the ceiling
            np.copyto(self.vz, dyn.w)
            if self.airflow:
                self.f_ext[:] = self.world.force(self.z)
            return
        np.negative(dyn.z_ned, out=self.z)
        np.negative(dyn.w, out=self.vz)
        if self.airflow:
            self._eq18.evaluate(self.z, self.f_ext)

    def ceiling_contact(self) -> None:
        """Ceiling contact (the ceiling world): height clamped at the ceiling; upward motion stopped."""
        dyn, top = self.dyn, -self.world.ceil_z
        on = dyn.z_ned <= top
        dyn.z_ned[on] = top
        up = on & (dyn.w < 0.0)
        dyn.w[up] = 0.0
        dyn.wd[up] = 0.0

    def _wall_step(self, mode: np.ndarray, vz_sp: np.ndarray) -> None:
        """The wall world's tick (sim.task_world; plant.c wall_step): the distance z and its rate vz
        under a first-order speed loop, CLIMB at vz_sp, HOVER a P loop on the distance held since it was
        entered; the wall's push on the speed, semi-implicit Euler; a contact stops at the wall."""
        w, loop = self.world, self.loop
        d, v = self.z.copy(), self.vz.copy()
        new = mode != loop.mode
        loop.mode[new] = mode[new]
        loop.z_sp[new] = d[new]
        v_sp = np.where(mode == CLIMB, vz_sp, np.where(mode == HOVER, (loop.z_sp - d) * w.wl_kp, 0.0))
        a = (v_sp - v) * w.wl_inv_tau
        a = a + self.f_ext * w.wl_push
        v = v + a * loop.dt
        d = d + v * loop.dt
        hit = d <= 0.0
        d[hit] = 0.0
        v[hit & (v < 0.0)] = 0.0
        self.dyn.wd[:] = a
        self.z[:] = d
        self.vz[:] = v
        if self.airflow:
            self.f_ext[:] = w.force(d)

    def set_hover_height(self, z_sp: np.ndarray) -> None:
        """Height set-point [m, up] of the vehicles in HOVER (Paparazzi's guidance_v_set_z);
        a vehicle entering HOVER otherwise holds the height it entered at."""
        hov = self.loop.mode == HOVER
        zs = np.broadcast_to(np.asarray(z_sp, dtype=np.float64), (self.n,))[hov]
        self.loop.z_sp[hov] = zs if self.world.kind == WALL else self.world.ned_of(zs)   # plant.c cplant_hover_sp

    def ground_contact(self) -> None:
        """Ground contact: height clamped at 0; downward motion stopped."""
        dyn = self.dyn
        on = dyn.z_ned >= 0.0
        dyn.z_ned[on] = 0.0
        down = on & (dyn.w > 0.0)
        dyn.w[down] = 0.0
        dyn.wd[down] = 0.0
        dyn.acc_z[on] = np.minimum(dyn.acc_z[on], -G)
