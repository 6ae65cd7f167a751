"""The closed loop in Python: sim/engine/engine.c line for line, the oracle of its tests.

    ref = Reference(core, "paper", plant=plant)   # the arguments, options and arrays of
    ref = Reference(core, "chain", chain=chain)   # sim.engine.Engine, ticked from Python
    ref.run(ticks)

The same two worlds, vehicle after vehicle, tick after tick (engine.h):
  paper: one standard normal from the vehicle's numpy Generator through the noise filter (the
    lfilter recursion written out, sim.noise), the sensors z (the start height outside an
    episode), vz, acc_z, f_ext_inject = float32(f_ext + noise), aoa_step, the plant's tick;
  chain: N_NOISE standard normals (times scale[i]), the true vehicle's sensors, the sensor struct
    filled by sim.fullchain.FullChain.glue (airflow_oa.c's glue; a ceiling or wall task's distance
    and commands by chain.task, sim.chain_task), the faults, aoa_step, the loop on the INS and the
    true vehicle, the faults' accounting (a task's true distance for the height).
Options as the engine's: ``set_episodes`` (sim.engine.Episodes: decision logs and episode ends;
a vehicle waiting for its next policy stands still), ``inject_faults`` (sim.engine.Faults),
``set("active" | "scale", ...)``, ``hover_z``, the caller's actor (``hook``, ``waiting``, ``act``). The vehicle models are the ones the engine steps
(sim/cplant: one vehicle's tick, cplant_step_one, cfull_sense_one, cfull_step_one; their numpy
twins sim.plant and sim.fullchain are tested against them), the core is the generated C core;
what is Python here is the loop: noise, sensors, glue, faults, logs, episode ends, their order.
``engine_class(loop)``: Engine for loop "c", Reference for "python".
"""
from __future__ import annotations

import math

import numpy as np

from codegen.protocol import CommandMode, decision_code
from codegen.protocol import Action
from sim.engine import FAULTS, WORLDS, Engine, Episodes, Faults, act_error
from sim.fullchain import N_NOISE
from sim.plant import MODE_OF_COMMAND

LOOPS = ("c", "python")


def engine_class(loop: str):
    """The engine of loop "c" (sim.engine.Engine) or "python" (Reference)."""
    if loop not in LOOPS:
        raise ValueError(f"loop {loop!r}: 'c' (the engine) or 'python' (the reference, for tests)")
    return Engine if loop == "c" else Reference


class Reference:
    """sim.engine.Engine's loop in Python (see the module docstring)."""

    def __init__(self, core, world: str, plant=None, chain=None):
        if world not in WORLDS or (world == "chain") != (chain is not None) or (world == "paper" and plant is None):
            raise ValueError(f"world {world!r}: 'paper' with plant=, or 'chain' with chain=")
        if chain is not None and not hasattr(chain, "c_chain"):
            raise ValueError("the chain world needs a sim.cfullchain.CFullChain (its one-vehicle C steps)")
        self.ffi, self.lib = ffi, lib = core.ffi, core.lib
        self.core, self.world, self.n = core, world, core.n
        self.chain = chain
        self.plant = plant if chain is None else chain.plant
        self.fc = ffi.NULL if chain is None else chain.c_chain
        self.pl = self.plant.c_plant
        self.gen: list = [None] * self.n
        self.scale = self.active = self.nz = self.sigma = None
        self.episodes: Episodes | None = None
        self.faults: Faults | None = None
        self.hover_z = False
        # vehicle i's throttle is element i of this strided input (plant.h cplant_in_t), as engine.c's
        thr = self._thr = ffi.new("cplant_in_t *")
        thr.data = ffi.cast("char *", core.c_commands) + ffi.offsetof("aoa_command_t", "throttle")
        thr.stride, thr.is_float = ffi.sizeof("aoa_command_t"), 1
        self._nzbuf = np.zeros(N_NOISE)
        self._nzptr = ffi.cast("double *", self._nzbuf.ctypes.data)

    def set_task(self, task) -> None:
        """As Engine.set_task (the loop reads chain.task; this sets it)."""
        self.chain.task = task

    def set_stream(self, i: int, gen) -> None:
        """Vehicle i's noise generator (a numpy Generator)."""
        self.gen[i] = gen

    def set_noise(self, coeffs, mean: float, sigma: np.ndarray, start: float) -> np.ndarray:
        """As Engine.set_noise: returns the (n, 2) filter state array."""
        self.nb = tuple(float(x) for x in coeffs[:3])
        self.na = (1.0,) + tuple(float(x) for x in coeffs[3:])
        self.mean, self.start, self.sigma = float(mean), float(start), sigma
        self.nz = np.zeros((self.n, 2))
        return self.nz

    def set(self, field: str, ctype: str, a: np.ndarray | None) -> None:
        if field not in ("scale", "active"):
            raise ValueError(f"no option {field!r}")
        setattr(self, field, a)

    def set_episodes(self, episodes: Episodes) -> None:
        self.episodes = episodes

    def inject_faults(self) -> Faults:
        self.faults = Faults(self.ffi, self.n)
        return self.faults

    hook, waiting = Engine.hook, Engine.waiting

    def act(self, i: int, action: int) -> None:
        """engine.c aoa_engine_act: the caller's action at vehicle i's decision, then the tick's end."""
        if not 0 <= i < self.n or not self.waiting(i) or not Action.NO_ACTION <= int(action) <= Action.HOVER:
            raise ValueError(f"vehicle {i}, action {action}: " + act_error(self, i))
        core = self.core
        self.lib.aoa_step_act(core.c_cores + i, int(action), core.c_sensors + i, core.c_commands + i)
        self._tick_end(i)

    def run(self, ticks: int) -> None:
        if ticks < 1:
            raise ValueError(f"ticks = {ticks}: at least 1")
        for i in range(self.n):
            if self.active is not None and not self.active[i]:
                continue
            self._run_vehicle(i, ticks)

    # --- one vehicle (engine.c run_vehicle) ---------------------------------------------------
    def _run_vehicle(self, i: int, ticks: int) -> None:
        core, lib, ep, paper = self.core, self.lib, self.episodes, self.world == "paper"
        out, s = core.out, core.sensors
        m, si, ci = core.c_cores + i, core.c_sensors + i, core.c_commands + i
        g, pl = self.gen[i], self.plant
        for _ in range(ticks):
            if m.hook.wait:
                break                  # waits for the caller's action (act)
            if ep is not None and not ep.live[i] and out["phase"][i] == ep.c.phase_wait and not out["has_pending"][i]:
                break                  # waits for the next round
            if paper:
                away = self._away(i)
                noise = 0.0 if away else self._noise(i, g.standard_normal())
                s["z"][i] = self.start if away else pl.z[i]
                s["vz"][i] = pl.vz[i]
                s["acc_z"][i] = pl.acc_z[i]
                s["f_ext_inject"][i] = pl.f_ext[i] + noise
            else:
                x = g.standard_normal(N_NOISE)
                self._nzbuf[:] = x if self.scale is None else x * self.scale[i]
                lib.cfull_sense_one(self.fc, self.pl, i, self._nzptr)
                for k, v in self.chain.glue(slice(i, i + 1)).items():
                    s[k][i] = v[0]
                if self.chain.task is not None:   # a ceiling or wall task: its distance (sim.chain_task)
                    self.chain.task.sense(i, si)
                s["z_valid"][i] = 1
                s["f_ext_inject"][i] = 0.0
                if self.faults is not None:
                    self._inject(i)
            lib.aoa_step(m, si, ci)
            if m.hook.wait:
                break                  # stopped at a decision: act() ends the tick
            self._tick_end(i)

    def _tick_end(self, i: int) -> None:
        """engine.c tick_end: the decision log, the command to the world's vehicle."""
        lib, cmd, pl = self.lib, self.core.cmd, self.plant
        if self.episodes is not None:
            self._log_tick(i)
        mode = int(MODE_OF_COMMAND[cmd["mode"][i]])
        if self.world == "paper":
            if self._away(i):
                return                 # between episodes: its world stands still
            lib.cplant_step_one(self.pl, i, mode, float(cmd["vz_sp"][i]), self._thr)
            if self.hover_z and pl.loop.mode[i] == MODE_OF_COMMAND[CommandMode.HOVER]:
                pl.loop.z_sp[i] = lib.cplant_hover_sp(self.pl, float(cmd["z_sp"][i]))
        else:
            vz_sp, z_sp = float(cmd["vz_sp"][i]), float(cmd["z_sp"][i])
            if self.chain.task is not None:      # the command on the task's axis (sim.chain_task)
                mode, vz_sp, z_sp = self.chain.task.command(i, int(cmd["mode"][i]), mode, vz_sp, z_sp)
            # a ceiling or wall world: cfull_step_one evaluates its wrench and advances its position
            lib.cfull_step_one(self.fc, self.pl, i, mode, vz_sp, self._thr, z_sp, 1)
            if self.faults is not None:
                self._account(i)

    def _away(self, i: int) -> bool:
        """engine.c away: the paper world's vehicle i between its episodes (no plant tick, no noise)."""
        return self.episodes is not None and not self.episodes.live[i]

    def _noise(self, i: int, x: float) -> float:
        """One sample of the paper's noise: lfilter's direct form II transposed, then * sigma + mean."""
        (b0, b1, b2), (_, a1, a2), z = self.nb, self.na, self.nz[i]
        y = float(z[0]) + b0 * x
        z[0], z[1] = float(z[1]) + x * b1 - y * a1, x * b2 - y * a2
        return y * float(self.sigma[i]) + self.mean

    def _log_tick(self, i: int) -> None:
        """engine.c log_tick: the decision into the log, the tick's height and signal, the episode's end."""
        b, c, out, s = self.episodes, self.episodes.c, self.core.out, self.core.sensors
        state, action, ep_tick = int(out["state"][i]), int(out["action"][i]), int(out["ep_tick"][i])
        if state >= 0:
            k = int(b.ndec[i])
            if action < 0 or action > 4 or b.code_to_index[action] < 0:
                c.bad_action += 1
            elif k < b.cap:
                b.codes[i, k] = decision_code(state, int(b.code_to_index[action]), int(out["explore"][i]))
                b.decision_z[i, k] = s["z"][i]
                if b.decision_tick is not None:
                    b.decision_tick[i, k] = ep_tick - 1
                b.ndec[i] = k + 1
            else:
                c.overflow += 1
        phase = int(out["phase"][i])
        if b.tick_z is not None and b.live[i] and phase != c.phase_end and ep_tick > 0:
            b.tick_z[i, ep_tick - 1] = s["z"][i]
            if b.tick_fext is not None:
                b.tick_fext[i, ep_tick - 1] = out["state_sig"][i]
        if b.live[i] and phase == c.phase_end:
            b.live[i], b.ready[i] = 0, 1
            b.crashed[i] = action == c.action_aborted
            b.ep_ticks[i] = ep_tick
            b.z_end[i] = s["z"][i]
            if b.fext_end is not None:
                b.fext_end[i] = out["state_sig"][i]
            c.agent_ticks += ep_tick

    def _inject(self, i: int) -> None:
        """engine.c inject: the fault active on vehicle i, applied to what the glue filled."""
        f, s = self.faults, self.core.sensors
        kind, v = FAULTS[int(f.kind[i])], f.value[i]
        if kind == "nan_accel":
            for k in ("acc_x", "acc_y", "acc_z"):
                s[k][i] = np.nan
        elif kind == "frozen":                 # the height and speed of its first tick
            if math.isnan(v[0]):
                v[0], v[1] = s["z"][i], s["vz"][i]
            s["z"][i], s["vz"][i] = v[0], v[1]
        elif kind == "jump":
            s["z"][i] = float(s["z"][i]) + float(v[0])
        elif kind == "huge_jump":
            s["z"][i] = v[0]
        elif kind == "rpm_zero":
            s["rpm"][i] = 0.0
        elif kind == "no_fix":
            s["z_valid"][i] = 0
        elif kind == "drift":                  # the offset grows by value[0] every tick
            v[1] = float(v[1]) + float(v[0])
            s["z"][i] = float(s["z"][i]) + float(v[1])
        elif kind == "bias":
            s["z"][i] = float(s["z"][i]) + float(v[0])
        elif kind == "one_rotor_double":
            k = int(v[0]) & 3
            s["rpm"][i, k] = s["rpm"][i, k] * np.float32(2.0)

    def _account(self, i: int) -> None:
        """engine.c account: the true height seen under the active fault, then the fault counted down."""
        f = self.faults
        z = float(self.plant.z[i]) if self.chain.task is None else self.chain.task.distance(i)
        k = int(f.kind[i])
        if z < f.z_min[i, k]:
            f.z_min[i, k] = z
        if z <= 0.0:
            f.contacts[i] += 1
        if f.left[i] > 0:
            f.left[i] -= 1
            if f.left[i] == 0:
                f.kind[i] = 0
