"""A Gymnasium environment of the paper's task: the engine with one vehicle, one step = one decision (SMDP).

Actions: ``Discrete(3)`` in Q-column order (0 no-action, 1 save, 2 hover).
Observation: the core's state index ``bin(F) * 3 + prev_action`` as ``Discrete(n_states)`` (default),
or with ``observation="force"`` the core's state signal F_ext,z/m itself, ``Box((1,), float32)``.

The episode is the engine's (sim/engine/engine.c, paper world: Eq 18 plus the injected state noise
of section V.A), its rules the generated C core's state machine, its actor the core's with the
caller's action in place of the policy table's: the core's hook of simulation builds
(``Engine.hook``; aoa_core.h ``aoa_step_act``). The engine runs ticks until the core needs a
decision, returns its state, takes the action. The step is semi-Markov as the core defines it:
no-action holds for ``episode.decision_ticks`` ticks, hover freezes the agent for ``hover_ticks``, a
save until the episode's end; its reward is the core's own (Eq 20 of the decision at its height, in
float32, plus Eq 19's crash penalty when the episode crashes during the step).
``terminated`` on a save's end or a crash, ``truncated`` on the timeout; ``info`` holds the outcome
(codegen.protocol.Outcome), the sensor height and the episode tick of the decision (at the end: of
the last tick) and the state signal.

Seeds: an episode is episode ``k`` of agent ``gid`` of a study seed ``S``, as the batch trainer
numbers them (harness/batch/trainer.py): the core's actor seed ``agent_seed(S, gid)`` (its exploring
start, docs/contracts.md draws), the noise ``SeedSequence([S, gid, k])`` (sim.noise). ``reset(seed)``
seeds ``np_random``, which draws S (gid 0, k 0) unless ``options={"seed": S, "vehicle": gid,
"episode": k}`` names them. ``evaluation=True``: the core decides from tick 0 (the policy's
evaluation flag). Each reset starts a fresh core (aoa_init) that flies to the start point, waits
there and takes the episode's policy (flags only: the agent's actions replace its table) as its
uplink would leave it.

Registered as ``ENV_ID`` (versioned): ``gymnasium.make("sim.gym:AirflowDescent-v1")`` imports and
builds it (keywords as the constructor's, e.g. ``params="bebop1", observation="force"``).
"""
from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from codegen.protocol import INDEX_TO_CODE, Column, Outcome, Phase, n_states
from codegen.schema import Params, load_params
from sim import extension
from sim.cplant import CVerticalPlant
from sim.engine import Engine, Episodes
from sim.noise import StateNoise
from sim.rng import agent_seed

FORCE_BOUND = 100.0  # N/kg, |F_ext,z/m| bound of the Box observation (the signal is clipped to it)
#: the batch trainer's build (no on-board log: a one-record ring), so both share one extension
DEFINES = {"AOA_LOG_RING": 1}
AC_ID = 1


class AirflowDescentEnv(gym.Env):
    """Descend onto an obstacle; detect it from the airflow force and save in time (section IV)."""

    metadata = {"render_modes": []}

    def __init__(self, params: Params | str = "bebop1", observation: str = "state",
                 sigma: float | None = None, evaluation: bool = False, variant: str | None = None):
        if observation not in ("state", "force"):
            raise ValueError(f"observation={observation!r}: use 'state' (Discrete) or 'force' (Box)")
        self.params = p = load_params(params) if isinstance(params, str) else params
        self.obs_kind, self.evaluation = observation, bool(evaluation)
        self.n_states = n_states(p)
        self.action_space = spaces.Discrete(len(Column))
        self.observation_space = (spaces.Discrete(self.n_states) if observation == "state" else
                                  spaces.Box(-FORCE_BOUND, FORCE_BOUND, shape=(1,), dtype=np.float32))
        ep = p.episode
        self.start = float(ep.start_height)
        self.timeout_ticks = int(round(ep.timeout * ep.freq))
        # the engine with one vehicle: the core, the C plant, the episode noise, the episodes option
        self.ffi, self.lib = ffi, lib = extension.build(p, DEFINES)
        self.core = SimpleNamespace(ffi=ffi, lib=lib, n=1, c_cores=ffi.new("aoa_t[]", 1),
                                    c_sensors=ffi.new("aoa_sensors_t[]", 1), c_commands=ffi.new("aoa_command_t[]", 1))
        self.m = self.core.c_cores[0]
        self.core.c_sensors[0].z_valid = 1
        self.plant = CVerticalPlant(1, p, variant=variant, ext=(ffi, lib))
        self.noise = StateNoise(1, p, 0, sigma, chunk=1)
        self.engine = eng = Engine(self.core, "paper", plant=self.plant)
        self.nz = eng.set_noise(self.noise.coeffs, self.noise.mean, self.noise.sigma, self.start)
        vz = float(ffi.cast("aoa_real", -p.guidance.descent_speed))   # the descent as the core commands it
        self.plant.descent_memo(self.start, vz, self.timeout_ticks + 1024)
        cap = self.timeout_ticks + 2
        self.ep = Episodes(ffi, cap, live=np.zeros(1, np.uint8), ready=np.zeros(1, np.uint8),
                           crashed=np.zeros(1, np.uint8), ndec=np.zeros(1, np.int64), ep_ticks=np.zeros(1, np.int64),
                           z_end=np.zeros(1, np.float32), codes=np.zeros((1, cap), np.int16),
                           decision_z=np.zeros((1, cap), np.float32), tick_z=np.zeros((1, cap), np.float32),
                           tick_fext=np.zeros((1, cap), np.float32), fext_end=np.zeros(1, np.float32))
        eng.set_episodes(self.ep)
        self._live = False

    # --- the engine -------------------------------------------------------------------
    def _run(self) -> bool:
        """Run until the core needs a decision (True) or the episode ended (False)."""
        eng, ep = self.engine, self.ep
        while True:
            eng.run(self.timeout_ticks + 2)
            if eng.waiting(0):
                return True
            if ep.ready[0]:
                return False

    def _obs(self, f: float, state: int):
        if self.obs_kind == "force":
            return np.clip(np.array([f], dtype=np.float32), -FORCE_BOUND, FORCE_BOUND)
        return int(state)

    def _decision(self, outcome: Outcome = Outcome.RUNNING):
        m = self.m
        info = {"outcome": int(outcome), "z": float(m.hook.z), "tick": int(m.ep_tick), "f_ext": float(m.state_sig)}
        return self._obs(m.state_sig, m.state), info    # the task's state signal (AOA_STATE_SIGNAL)

    def _end(self):
        """The episode's end: the state of its last tick (the core's bin of the signal there)."""
        m, ep = self.m, self.ep
        f = float(ep.fext_end[0])
        out = Outcome(int(m.summary.outcome))
        info = {"outcome": int(out), "z": float(ep.z_end[0]), "tick": int(ep.ep_ticks[0]), "f_ext": f}
        return self._obs(f, self.lib.aoa_bin(f) * 3 + m.prev_index), info, out

    # --- gymnasium API ----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        study = int(options.get("seed", self.np_random.integers(0, 2 ** 32)))
        gid, k = int(options.get("vehicle", 0)), int(options.get("episode", 0))
        lib, m, ep = self.lib, self.m, self.ep
        lib.aoa_init(self.core.c_cores, AC_ID, agent_seed(study, gid), 1)
        m.log_on = 0
        ep.live[0] = ep.ready[0] = 0
        self.noise.noise_seed, self.noise.vehicle_ids[0] = study, gid
        self.engine.set_stream(0, self.noise.start(np.array([0]), np.array([0]))[0])
        self.engine.run(self.timeout_ticks)       # to the start point, waiting for a policy
        if m.phase != Phase.WAIT_POLICY:
            raise RuntimeError(f"the core did not reach WAIT_POLICY (phase {m.phase}); check the profile's episode section")
        # the episode: plant at the start point, its noise, its policy (the evaluation flag; no table)
        self.plant.reset(np.ones(1, bool), self.start)
        self._gen = self.noise.start(np.array([0]), np.array([k]))[0]
        self.engine.set_stream(0, self._gen)
        self.nz[0] = self.noise.zi[0]
        pol = m.pending
        pol.seq, pol.episode, pol.flags = k + 1, k, int(self.evaluation)
        pol.explore, pol.eps_step, pol.eps_thr = 0, 0.0, 0
        for s in range(self.n_states):
            pol.action[s] = int(INDEX_TO_CODE[Column.NO_ACTION])
        m.has_pending = 1
        m.hook.on = 1
        ep.live[0], ep.ndec[0] = 1, 0
        if not self._run():
            raise RuntimeError("the episode ended before the agent became active; check "
                               "episode.z_expl_min > episode.z_term in the profile")
        self._live = True
        return self._decision()

    def step(self, action):
        if not self._live:
            raise RuntimeError("step() before reset() or after the episode ended; call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r}: must be 0 (no-action), 1 (save) or 2 (hover)")
        self.engine.act(0, int(INDEX_TO_CODE[int(action)]))
        decides = self._run()
        reward = float(self.m.hook.reward)    # the core's: Eq 20 of this decision (+ Eq 19 on a crash)
        if decides:
            obs, info = self._decision()
            return obs, reward, False, False, info
        self._live = False
        obs, info, out = self._end()
        return obs, reward, out != Outcome.TIMEOUT, out == Outcome.TIMEOUT, info


ENV_ID = "AirflowDescent-v1"   # bump the version when the task's rules change
if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=AirflowDescentEnv)
