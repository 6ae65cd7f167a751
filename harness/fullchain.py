"""The generated C core in estimate mode (inject = 0) flying the full chain (sim.fullchain).

    fl = ChainFlight(n, params, truth, seed)      # flight start: hover at the take-off height
    fl.run_until_waiting()                        # INIT (2 s, Eq 10) -> RETURN -> WAIT_POLICY at 1 m
    fl.send_policy(i, policy, episode, evaluation=True)
    fl.tick()                                     # sense -> glue -> aoa_step -> loop + vehicle
    fl.run(ticks)                                 # as many ticks in one call

The ticks are the engine's (sim.engine, its chain world; ``loop="python"``: its reference
sim.reference, for the tests). Nothing of the state signal is given to the module: it sees only
the sensor struct the glue fills (as airflow_oa.c does) and estimates F_ext,z/m itself (Eq 12 on
its filtered signals, with the rotor gain of its own 2 s initialisation, Eq 10). Any bias in the
estimate comes from the truth/profile mismatch and from where the initialisation happened.
The core is built from ``codegen.schema.as_flown(params)``: with flight.save_as_flown (the
Bebop's default) it flies the authors' flown save, as the Bebop's module does.

Noise: vehicle i of a flight with seed s draws its sensor normals from
SeedSequence([s, i]) (N_NOISE per tick, always), so a vehicle's flight depends only on the
seeds, never on the other vehicles. The flight starts with the vehicle hovering at the
take-off height `sim.fullchain.init_height(truth)` (docs/fullchain.md: where the Eq 10 initialisation
happens sets the mean of the estimate); a ceiling task's at the start point, start_height below
the ceiling, where its flight plan hovers for Eq 10 (block "Rotor gain hover" at CLIMB).
"""
from __future__ import annotations

import numpy as np
from codegen.protocol import Phase
from codegen.schema import as_flown
from harness.module import Core, policy_payload
from sim.cfullchain import CFullChain
from sim.chain_task import ChainTask
from sim.chain_vehicle import Wobble
from sim.engine import Faults
from sim.fullchain import ChainSensors, eq10_height
from sim.reference import engine_class


class ChainFlight:
    """n vehicles, each the true vehicle with its sensors and one instance of the C core."""

    def __init__(self, n: int, params, truth, seed: int = 1, sensors: ChainSensors | None = None,
                 log: bool = False, core_seeds=None, z_init: float | None = None, ac_id: int = 1,
                 loop: str = "c", wobble: Wobble = Wobble(), defines: dict | None = None,
                 world: str = "ground"):
        """loop: "c" (the engine) or "python" (its reference); wobble: the true vehicle's hover wobble
        (sim.chain_vehicle; Wobble().off() without the disturbance); defines: the core's build
        (sim.extension.NUMERIC_DEFINES['fixed']: the integer-only core); world: "ground", or "ceiling" /
        "wall" (sim.chain_world, in either loop).
        A ceiling or wall task (params [task]) flies its distance in its world (sim.chain_task)."""
        task = params.task.obstacle
        if task != "ground" and world != task:
            raise ValueError(f"a {task} task (params [task]) flies in the {task} world: pass world={task!r}")
        cls = engine_class(loop)
        params = as_flown(params)   # the save the vehicle flies (flight.save_as_flown)
        self.n, self.params, self.truth, self.ac_id = n, params, truth, ac_id
        seeds = np.arange(1, n + 1, dtype=np.uint32) if core_seeds is None else core_seeds
        self.core = Core(n, params, seeds=seeds, ac_id=ac_id, inject=False, log=log, defines=defines)
        # on the core's extension (sim.extension: one per profile), as the engine needs
        self.chain = CFullChain(n, truth, sensors, ext=(self.core.ffi, self.core.lib), wobble=wobble, world=world)
        self.gens = [np.random.default_rng(np.random.SeedSequence([seed, i])) for i in range(n)]
        self.z_init = eq10_height(params, truth) if z_init is None else float(z_init)
        if task != "ground":  # the glue flying the task's axis (sim.chain_task), in either loop
            self.chain.task = ChainTask(self.chain, params, seed, z_fly=self.z_init)
        self.engine = cls(self.core, "chain", chain=self.chain)
        for i, g in enumerate(self.gens):
            self.engine.set_stream(i, g)
        self.chain.reset(None, self.z_init)
        self._seq = np.zeros(n, np.int64)
        self.ticks = 0

    def tick(self) -> np.ndarray:
        """One 1/512 s tick of every vehicle; returns the core's command records."""
        self.run(1)
        return self.core.cmd

    def run(self, ticks: int) -> None:
        """`ticks` ticks of every vehicle in one call of the loop."""
        self.engine.run(ticks)
        self.ticks += ticks

    def inject_faults(self) -> Faults:
        """Switch the loop's sensor faults on (sim.engine.Faults: off until called)."""
        return self.engine.inject_faults()

    @property
    def phase(self) -> np.ndarray:
        return self.core.out["phase"]

    def run_until_waiting(self, max_ticks: int = 20 * 512) -> int:
        """Tick until every vehicle waits for a policy at the start point; returns the ticks."""
        for t in range(max_ticks):
            if np.all(self.phase == Phase.WAIT_POLICY):
                return t
            self.tick()
        raise RuntimeError(f"not every vehicle reached WAIT_POLICY in {max_ticks} ticks: phases {self.phase}")

    def send_policy(self, i: int, policy, episode: int, evaluation: bool = True, explore: int = 0,
                    eps_step: float = 0.0) -> int:
        """An RL_POLICY to vehicle i through the core's parser; returns its ACK reason (0 ok)."""
        self._seq[i] += 1
        pay = policy_payload(self.ac_id, int(self._seq[i]), episode, policy, explore=explore,
                             eps_step=0.0 if evaluation else eps_step, flags=1 if evaluation else 0)
        return self.core.uplink(i, pay)

    def run_episodes(self, policy, n_episodes: int, evaluation: bool = True, on_tick=None,
                     max_ticks: int | None = None) -> list[list[dict]]:
        """Fly n_episodes episodes on every vehicle with the same policy (27 action codes);
        returns each vehicle's RL_EPISODE summaries. on_tick(self) is called after every tick."""
        done: list[list[dict]] = [[] for _ in range(self.n)]
        sent = np.zeros(self.n, np.int64)
        limit = max_ticks if max_ticks is not None else (n_episodes + 2) * 30 * 512
        out = self.core.out
        n_done = np.zeros(self.n, np.int64)
        for _ in range(limit):  # Python touches only the vehicles with an episode or a policy due
            for i in np.flatnonzero(out["summary_pending"]):
                done[i].append(self.core.episode(i))
                n_done[i] += 1
            due = (out["phase"] == Phase.WAIT_POLICY) & (out["has_pending"] == 0) & (sent < n_episodes) & \
                (n_done == sent)
            for i in np.flatnonzero(due):
                sent[i] += 1
                if self.send_policy(i, policy, int(sent[i]), evaluation) != 0:
                    raise RuntimeError(f"vehicle {i} refused the policy")
            if n_done.min() >= n_episodes:
                return done
            self.tick()
            if on_tick is not None:
                on_tick(self)
        raise RuntimeError(f"{n_episodes} episodes did not finish in {limit} ticks")
