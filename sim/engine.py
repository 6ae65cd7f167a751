"""The closed-loop engine (sim/engine/engine.c): n core instances flying a world, many ticks per C call.

    eng = Engine(core, "paper", plant=plant)          # Eq 18 + injected state noise (section V.A)
    eng = Engine(core, "chain", chain=chain)          # the full chain: true vehicle + sensors + glue
                                                      # (chain.world, chain.task: a ceiling or wall task)
    eng.set_stream(i, generator)                      # vehicle i's noise: a numpy Generator's bit generator
    eng.run(ticks)

``core`` is a harness.module.Core, ``plant`` a sim.cplant.CVerticalPlant, ``chain`` a
sim.cfullchain.CFullChain, all on the one extension of sim.extension (their (ffi, lib) pair), so
the engine works on their own arrays and structs (shared, never copied). Options of the one loop
(engine.h): ``set_episodes(Episodes(...))`` (the batch trainer's decision logs and episode ends),
``inject_faults()`` (sensor faults after the glue), ``active`` (a uint8 array: vehicles to tick).
The paper world's noise filter: ``set_noise``; ``hover_z = True``: a HOVER command holds the core's
z_sp (the drone, whose vehicle flies back; the trainer teleports). The caller's actor (the core's
hook, simulation builds): ``hook(i)`` switches it on for vehicle i; ``run`` then stops that vehicle at
each decision of its core (``waiting(i)``: its state in ``core.c_cores[i].state``) and ``act(i, code)``
hands the core the action (codegen.protocol.Action) and ends that tick. The Python reference loop is
sim.reference.Reference, the same interface and the same bits (tests/test_reference.py).
"""
from __future__ import annotations

import numpy as np

from sim.cffi_build import bitgen_address
from sim.plant import MODE_OF_COMMAND

WORLDS = ("paper", "chain")
#: sensor faults the engine can inject (engine.h AOA_FAULT_*, in this order)
FAULTS = ("none", "nan_accel", "frozen", "jump", "huge_jump", "rpm_zero", "no_fix", "drift", "bias",
          "one_rotor_double")


def pointer(ffi, ctype: str, a: np.ndarray):
    """A C pointer to a contiguous numpy array (kept alive by its owner)."""
    if not a.flags.c_contiguous:
        raise ValueError("the engine needs contiguous arrays")
    return ffi.cast(ctype, a.ctypes.data)


class Engine:
    """The engine over ``core``'s instances and a world (see the module docstring)."""

    def __init__(self, core, world: str, plant=None, chain=None):
        if world not in WORLDS or (world == "chain") != (chain is not None) or (world == "paper" and plant is None):
            raise ValueError(f"world {world!r}: 'paper' with plant=, or 'chain' with chain=")
        if chain is not None and not hasattr(chain, "c_chain"):
            raise ValueError("the chain world needs a sim.cfullchain.CFullChain (the engine steps its C struct)")
        self.ffi, self.lib = ffi, lib = core.ffi, core.lib
        self.core, self.world = core, world
        n = self.n = core.n
        e = self.e = ffi.new("aoa_engine_t *")
        e.n, e.world = n, (lib.AOA_WORLD_PAPER if world == "paper" else lib.AOA_WORLD_CHAIN)
        for k, v in enumerate(MODE_OF_COMMAND):
            e.mode_of_command[k] = int(v)
        self.gen = ffi.new("void *[]", n)
        e.gen = self.gen
        self.fc = ffi.NULL if chain is None else chain.c_chain
        self.pl = (plant if chain is None else chain.plant).c_plant
        self._keep: dict = {}
        self.faults: Faults | None = None
        if chain is not None:
            self.set_task(chain.task)

    def set_task(self, task) -> None:
        """The glue of a ceiling or wall task (a sim.chain_task.ChainTask on this extension; None: the
        ground's height). Its world's wrench is the chain's (cfull_t.world, stepped in cfull_step_one)."""
        self._keep["task"] = task
        self.e.task = self.ffi.NULL if task is None else task.c

    def set_stream(self, i: int, gen) -> None:
        """Vehicle i's noise generator (a numpy Generator, kept alive by the caller)."""
        self.gen[i] = self.ffi.cast("void *", bitgen_address(gen))

    def set_noise(self, coeffs, mean: float, sigma: np.ndarray, start: float) -> np.ndarray:
        """The paper world: the noise filter (b0, b1, b2, a1, a2), mean, each vehicle's sigma (an
        array read at every tick) and the start height; returns the (n, 2) filter state array."""
        e = self.e
        for k, (bk, ak) in enumerate(zip(coeffs[:3], (1.0,) + tuple(coeffs[3:]))):
            e.nb[k], e.na[k] = bk, ak
        e.noise_mean, e.start = mean, start
        nz = self._keep["nz"] = np.zeros((self.n, 2))
        self._keep["sigma"] = sigma
        e.nz, e.sigma = pointer(self.ffi, "double *", nz), pointer(self.ffi, "double *", sigma)
        return nz

    @property
    def hover_z(self) -> bool:
        return bool(self.e.hover_z)

    @hover_z.setter
    def hover_z(self, on: bool) -> None:
        self.e.hover_z = int(bool(on))

    def set_episodes(self, episodes: "Episodes") -> None:
        """Switch the episodes option on (off until called) over the arrays of ``episodes``."""
        self._keep["episodes"] = episodes
        self.e.episodes = episodes.c

    def set(self, field: str, ctype: str, a: np.ndarray | None) -> None:
        """Point an optional array field of aoa_engine_t (scale, active) at ``a`` (None: off)."""
        self._keep[field] = a
        setattr(self.e, field, self.ffi.NULL if a is None else pointer(self.ffi, ctype, a))

    def inject_faults(self) -> "Faults":
        """Switch fault injection on (off until called): returns the arrays the engine reads and fills."""
        self.faults = Faults(self.ffi, self.n)
        self.e.faults = self.faults.c
        return self.faults

    def run(self, ticks: int) -> None:
        if ticks < 1:
            raise ValueError(f"ticks = {ticks}: at least 1")
        c = self.core
        self.lib.aoa_engine_run(c.c_cores, c.c_sensors, c.c_commands, self.fc, self.pl, self.e, ticks)

    def hook(self, i: int, on: bool = True) -> None:
        """The caller's actor for vehicle i (aoa_core.h aoa_step_act): its decisions wait for ``act``."""
        self.core.c_cores[i].hook.on = int(bool(on))

    def waiting(self, i: int) -> bool:
        """Vehicle i stopped at a decision, waiting for ``act``."""
        return bool(self.core.c_cores[i].hook.wait)

    def act(self, i: int, action: int) -> None:
        """Vehicle i's action code (codegen.protocol.Action: no-action, save, hover) at the decision it
        waits at; ends that tick (engine.h aoa_engine_act)."""
        c = self.core
        if self.lib.aoa_engine_act(c.c_cores, c.c_sensors, c.c_commands, self.fc, self.pl, self.e, i, int(action)):
            raise ValueError(f"vehicle {i}, action {action}: " + act_error(self, i))


def act_error(eng, i: int) -> str:
    """Why act(i, ...) was refused: the fix for its caller."""
    if not 0 <= i < eng.n or not eng.waiting(i):
        return "the vehicle waits for no action (switch hook(i) on and run until waiting(i))"
    return "an action code is 1 (no-action), 2 (save) or 3 (hover) (codegen.protocol.Action)"


class Faults:
    """The fault state of n vehicles (engine.h aoa_faults_t), numpy arrays shared with C:
    set ``kind[i]`` (an index of FAULTS) and ``left[i]`` (ticks) to start one; ``value[i]`` is the
    height step of "jump", the height of "huge_jump" ("frozen" holds the values of its first tick),
    the height change per tick of "drift" (m/tick: rate / freq; value[i, 1] is its offset so far,
    0 at the start), the offset of "bias" (m), the rotor 0..3 of "one_rotor_double".
    The engine fills ``z_min[i, k]`` (lowest true height with fault k active) and ``contacts[i]``."""

    def __init__(self, ffi, n: int):
        self.kind = np.zeros(n, np.int64)
        self.left = np.zeros(n, np.int64)
        self.value = np.zeros((n, 2))
        self.z_min = np.full((n, len(FAULTS)), np.inf)
        self.contacts = np.zeros(n, np.int64)
        self.c = ffi.new("aoa_faults_t *")
        for name, kind in (("kind", "int64_t"), ("left", "int64_t"), ("value", "double"), ("z_min", "double"),
                           ("contacts", "int64_t")):
            setattr(self.c, name, ffi.cast(f"{kind} *", getattr(self, name).ctypes.data))

    def start(self, i, kind: str, ticks, value=0.0) -> None:
        """Fault `kind` on vehicles i for `ticks` ticks."""
        self.kind[i] = FAULTS.index(kind)
        self.left[i] = ticks
        self.value[i, 0] = np.nan if kind == "frozen" else value
        self.value[i, 1] = 0.0


class Episodes:
    """The episodes option (engine.h aoa_episodes_t) over the caller's numpy arrays (shared, never
    copied): per vehicle live, ready, crashed (bool), ndec, ep_ticks (int64), z_end (float32); n x cap
    codes (int16), decision_z (float32); optional (None: off) decision_tick (int32, n x cap), tick_z,
    tick_fext (float32, n x cap) and with tick_fext fext_end (float32, n). ``c`` is the C struct; its
    counters agent_ticks, overflow and bad_action are the engine's (and the reference's)."""

    ARRAYS = (("live", "uint8_t"), ("ready", "uint8_t"), ("crashed", "uint8_t"), ("ndec", "int64_t"),
              ("ep_ticks", "int64_t"), ("z_end", "float"), ("codes", "int16_t"), ("decision_z", "float"),
              ("decision_tick", "int32_t"), ("tick_z", "float"), ("tick_fext", "float"), ("fext_end", "float"))

    def __init__(self, ffi, cap: int, **arrays):
        from codegen.protocol import CODE_TO_INDEX, Action, Phase
        if arrays.get("tick_fext") is None:
            arrays["fext_end"] = None
        self.cap = int(cap)
        b = self.c = ffi.new("aoa_episodes_t *")
        b.cap = self.cap
        b.phase_end, b.phase_wait, b.action_aborted = int(Phase.RETURN), int(Phase.WAIT_POLICY), int(Action.ABORTED)
        self.code_to_index = np.asarray(CODE_TO_INDEX, np.int64)
        for k, v in enumerate(CODE_TO_INDEX):
            b.code_to_index[k] = int(v)
        for name, ctype in self.ARRAYS:
            a = arrays.get(name)
            setattr(self, name, a)
            setattr(b, name, ffi.NULL if a is None else pointer(ffi, f"{ctype} *", a))
