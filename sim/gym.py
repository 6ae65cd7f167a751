"""A Gymnasium environment of the paper's task: one vehicle, one step = one decision (SMDP).

Actions: ``Discrete(3)`` in Q-column order (0 no-action, 1 save, 2 hover).
Observation: the state index ``bin(F) * 3 + prev_action`` as ``Discrete(n_states)`` (default),
or with ``observation="force"`` the noisy F_ext,z/m signal itself, ``Box((1,), float32)``.
A step applies the action on the current decision tick and simulates until the next decision
(no-action 1 tick, hover 256 ticks) or the end of the episode (save 512 ticks, crash, 10 s);
its reward is Eq 20 for the action at its decision height plus Eq 19's -2000 on a crash.
``terminated`` on a save or crash, ``truncated`` on the timeout; ``info`` holds the outcome
(codegen.protocol.Outcome), the height and the tick.

The ticks are those of the one owner of the episode protocol, ``sim.env.BatchEnv`` (one
vehicle, restarted at once): the environment runs its tick in parts (``begin_tick``, then
``signal`` and ``apply`` on a decision tick, then ``advance``) and hands each decision to the
Gymnasium caller instead of an actor. The noise of an episode is that vehicle's
``sim.noise`` stream.
Exploring start: ``z_expl ~ U[z_expl_min, z_expl_max)`` from the env's ``np_random`` unless
``reset(options={"z_expl": z})``; ``evaluation=True`` starts deciding at tick 0. The noise
seed of an episode is drawn from ``np_random`` (or ``options={"noise_seed": s}``).

Registered as ``ENV_ID`` (versioned): ``gymnasium.make("sim.gym:AirflowDescent-v0")`` imports and
builds it (keywords as the constructor's, e.g. ``params="bebop1", observation="force"``).
"""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from codegen.protocol import Column, Outcome, n_states, state_index
from codegen.schema import Params, load_params
from sim.actor import state_bin
from sim.env import BatchEnv

FORCE_BOUND = 100.0  # N/kg, |F_ext,z/m| bound of the Box observation (the signal is clipped to it)


class _Start:
    """The 'agent' of the one-vehicle BatchEnv: it only names the episode's z_expl (the
    decisions come from the Gymnasium caller through BatchEnv.apply)."""

    def __init__(self, z_expl: np.float32):
        self.z_expl = z_expl

    def begin(self, idx: np.ndarray, episodes: np.ndarray) -> np.ndarray:
        return np.full(len(idx), self.z_expl, dtype=np.float32)


class AirflowDescentEnv(gym.Env):
    """Descend onto an obstacle; detect it from the airflow force and save in time (section IV)."""

    metadata = {"render_modes": []}

    def __init__(self, params: Params | str = "bebop1", observation: str = "state",
                 sigma: float | None = None, evaluation: bool = False, variant: str | None = None):
        if observation not in ("state", "force"):
            raise ValueError(f"observation={observation!r}: use 'state' (Discrete) or 'force' (Box)")
        self.params = load_params(params) if isinstance(params, str) else params
        self.obs_kind, self.sigma, self.evaluation, self.variant = observation, sigma, evaluation, variant
        self.n_states = n_states(self.params)
        self.action_space = spaces.Discrete(len(Column))
        self.observation_space = (spaces.Discrete(self.n_states) if observation == "state" else
                                  spaces.Box(-FORCE_BOUND, FORCE_BOUND, shape=(1,), dtype=np.float32))
        self._live = False

    def _run_until_decision(self) -> bool:
        """Tick until the agent must decide (True, its signal in self.f) or the episode ended (False)."""
        env = self.env
        while True:
            dec = env.begin_tick()
            if env.n_finished:
                return False
            if dec.size:
                self.f = env.signal(dec)[0]
                return True
            env.advance()

    def _obs(self):
        if self.obs_kind == "force":
            return np.clip(np.array([self.f], dtype=np.float32), -FORCE_BOUND, FORCE_BOUND)
        return state_index(int(state_bin(self.f, self.params)), self.prev)

    def _info(self, outcome: Outcome) -> dict[str, Any]:
        return {"outcome": int(outcome), "z": float(self.env.plant.z[0]), "tick": int(self.env.tick[0]),
                "f_ext": float(self.f)}

    # --- gymnasium API ----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        ep = self.params.episode
        z = options.get("z_expl", self.np_random.uniform(ep.z_expl_min, ep.z_expl_max))
        noise_seed = int(options.get("noise_seed", self.np_random.integers(0, 2 ** 63)))
        self.env = BatchEnv(1, self.params, noise_seed=noise_seed, sigma=self.sigma, record=False,
                            vehicle_ids=np.array([int(options.get("vehicle", 0))]), variant=self.variant,
                            agent=_Start(np.float32(ep.start_height if self.evaluation else z)),
                            max_episodes=int(options.get("episode", 0)) + 1, reset_batch=1)
        self.env.episode[0] = int(options.get("episode", 0))
        self.prev = Column.NO_ACTION
        if not self._run_until_decision():
            raise RuntimeError("the episode ended before the agent became active; check "
                               "episode.z_expl_min > episode.z_term in the profile")
        self._live = True
        return self._obs(), self._info(Outcome.RUNNING)

    def step(self, action):
        if not self._live:
            raise RuntimeError("step() before reset() or after the episode ended; call reset()")
        a = int(action)
        if not self.action_space.contains(a):
            raise ValueError(f"action {action!r}: must be 0 (no-action), 1 (save) or 2 (hover)")
        env, total = self.env, float(self.env.reward[0])   # the episode's reward so far
        s = state_index(int(state_bin(self.f, self.params)), self.prev)
        env.apply(np.array([0]), np.array([self.f]), s, [a], 0)
        self.prev = a
        env.advance()
        decides = self._run_until_decision()
        reward = float(env.reward[0]) - total         # Eq 20 of this action (+ Eq 19 on a crash)
        if decides:
            return self._obs(), reward, False, False, self._info(Outcome.RUNNING)
        self._live = False
        out = Outcome(int(env.results()["outcome"][0]))
        self.f = env.signal(np.array([0]))[0]
        return self._obs(), reward, out != Outcome.TIMEOUT, out == Outcome.TIMEOUT, self._info(out)


ENV_ID = "AirflowDescent-v0"   # bump the version when the task's rules change
if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=AirflowDescentEnv)
