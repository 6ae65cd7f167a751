"""A Gymnasium environment of the paper's task: one vehicle, one step = one decision (SMDP).

Actions: ``Discrete(3)`` in Q-column order (0 no-action, 1 save, 2 hover).
Observation: the state index ``bin(F) * 3 + prev_action`` as ``Discrete(n_states)`` (default),
or with ``observation="force"`` the noisy F_ext,z/m signal itself, ``Box((1,), float32)``.
A step applies the action on the current decision tick and simulates until the next decision
(no-action 1 tick, hover 256 ticks) or the end of the episode (save 512 ticks, crash, 10 s);
its reward is Eq 20 for the action at its decision height plus Eq 19's -2000 on a crash.
``terminated`` on a save or crash, ``truncated`` on the timeout; ``info`` holds the outcome
(codegen.protocol.Outcome), the height and the tick.

The tick loop here is a plain scalar implementation of the episode protocol of ``sim.env``
(same order of checks, float32 height tests), on ``sim.plant.VerticalPlant(1)`` and the
noise of ``sim.noise.episode_noise``; the tests check both give the same episodes.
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
from sim.noise import episode_noise
from sim.plant import VerticalPlant, decision_commands
from sim.rewards import action_reward, crash_penalty

FORCE_BOUND = 100.0  # N/kg, |F_ext,z/m| bound of the Box observation (the signal is clipped to it)


class AirflowDescentEnv(gym.Env):
    """Descend onto an obstacle; detect it from the airflow force and save in time (section IV)."""

    metadata = {"render_modes": []}

    def __init__(self, params: Params | str = "bebop1", observation: str = "state",
                 sigma: float | None = None, evaluation: bool = False, variant: str | None = None):
        if observation not in ("state", "force"):
            raise ValueError(f"observation={observation!r}: use 'state' (Discrete) or 'force' (Box)")
        self.params = load_params(params) if isinstance(params, str) else params
        p, ep = self.params, self.params.episode
        self.obs_kind, self.sigma, self.evaluation = observation, sigma, evaluation
        self.n_states = n_states(p)
        self.action_space = spaces.Discrete(len(Column))
        self.observation_space = (spaces.Discrete(self.n_states) if observation == "state" else
                                  spaces.Box(-FORCE_BOUND, FORCE_BOUND, shape=(1,), dtype=np.float32))
        self.plant = VerticalPlant(1, p, variant=variant)
        self.T = int(round(ep.timeout * ep.freq))
        self.z_term32, self.z_ge32 = np.float32(ep.z_term), np.float32(ep.z_ge)
        self._cmd = list(zip(*decision_commands(p)))
        self._dur = {Column.NO_ACTION: 1, Column.SAVE: None, Column.HOVER: ep.hover_ticks}
        self._mode, self._vz, self._thr = np.zeros(1, np.int64), np.zeros(1), np.zeros(1)
        self._live = False

    # --- the tick loop ----------------------------------------------------------------
    def _set_cmd(self, a: int) -> None:
        self._mode[0], self._vz[0], self._thr[0] = self._cmd[a]

    def _tick(self) -> None:
        self.plant.step(self._mode, self._vz, self._thr)
        self.tick += 1

    def _run_until_decision(self) -> str:
        """Tick until the agent must decide ('decide') or the episode ends ('crash'/'save'/'timeout')."""
        while True:
            z32 = np.float32(self.plant.z[0])
            if z32 <= self.z_term32:
                return "crash"
            if self.save_end is not None and self.tick >= self.save_end:
                return "save"
            if self.tick >= self.T:
                return "save" if self.save_end is not None else "timeout"
            if not self.active and z32 <= self.z_expl:
                self.active, self.next_dec = True, self.tick
            if self.active and self.save_end is None and self.tick >= self.next_dec:
                return "decide"
            self._tick()

    def _signal(self) -> np.float32:
        return np.float32(self.plant.f_ext[0] + self.noise[self.tick])

    def _obs(self):
        self.f = self._signal()
        if self.obs_kind == "force":
            return np.clip(np.array([self.f], dtype=np.float32), -FORCE_BOUND, FORCE_BOUND)
        return state_index(int(state_bin(self.f, self.params)), self.prev)

    # --- gymnasium API ----------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        ep = self.params.episode
        z = options.get("z_expl", self.np_random.uniform(ep.z_expl_min, ep.z_expl_max))
        self.z_expl = np.float32(ep.start_height if self.evaluation else z)
        noise_seed = int(options.get("noise_seed", self.np_random.integers(0, 2 ** 63)))
        self.noise = episode_noise(noise_seed, int(options.get("vehicle", 0)), int(options.get("episode", 0)),
                                   self.T + 1, self.params, self.sigma)
        self.plant.reset(None, ep.start_height)
        self.tick, self.next_dec, self.save_end = 0, 0, None
        self.active, self.prev, self.z_save = False, Column.NO_ACTION, None
        self._set_cmd(Column.NO_ACTION)
        ev = self._run_until_decision()
        if ev != "decide":
            raise RuntimeError(f"the episode ended ({ev}) before the agent became active; check "
                               "episode.z_expl_min > episode.z_term in the profile")
        self._live = True
        return self._obs(), self._info(Outcome.RUNNING)

    def _info(self, outcome: Outcome) -> dict[str, Any]:
        return {"outcome": int(outcome), "z": float(self.plant.z[0]), "tick": self.tick,
                "f_ext": float(self._signal())}

    def step(self, action):
        if not self._live:
            raise RuntimeError("step() before reset() or after the episode ended; call reset()")
        a = int(action)
        if not self.action_space.contains(a):
            raise ValueError(f"action {action!r}: must be 0 (no-action), 1 (save) or 2 (hover)")
        z32 = np.float32(self.plant.z[0])
        reward = float(action_reward(float(z32), a, self.params))
        self._set_cmd(a)
        self.prev = a
        if a == Column.SAVE:
            self.save_end, self.z_save = self.tick + self.params.episode.save_ticks, z32
        else:
            self.next_dec = self.tick + self._dur[a]
        self._tick()
        ev = self._run_until_decision()
        if ev == "decide":
            return self._obs(), reward, False, False, self._info(Outcome.RUNNING)
        self._live = False
        if ev == "crash":
            reward += float(crash_penalty(True, self.params))
            out = Outcome.CRASH
        elif ev == "save":
            out = Outcome.CORRECT_SAVE if self.z_save <= self.z_ge32 else Outcome.FALSE_SAVE
        else:
            out = Outcome.TIMEOUT
        obs = self._obs()
        return obs, reward, out != Outcome.TIMEOUT, out == Outcome.TIMEOUT, self._info(out)


ENV_ID = "AirflowDescent-v0"   # bump the version when the task's rules change
if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=AirflowDescentEnv)
