"""The batch trainer: many agents in one process, the generated C core against the plant.

Batch mode of the paper's simulation study (van Dam & van Kampen 2020, section V.A/V.B):
``n_slots`` instances of the generated C core (``harness.module.Core``, paper mode: the
state signal is injected as ``f_ext_inject = float32(plant.f_ext + noise)``, Eq 18 plus the
filtered noise of section V.A.1) step against ``sim.plant.VerticalPlant`` and are taught by
the ground-station critic (``harness.critic``, Watkins's Q(lambda), Eq 3, 4, 21), vectorised
over agents. Nothing of the on-board side is re-implemented here: decisions, exploring
starts, eps-greedy draws, safety controller and episode ends are the C core's; the policy
reaches it through its real RL_POLICY parser (``aoa_uplink``).

Per tick (the ticks between two rounds run in one C call of the engine, ``sim/engine/engine.c``
(harness.batch.cloop); ``loop="python"``: its Python reference sim.reference, the same bits)::

    sensors z, vz, f_ext_inject  <- plant (+ noise)      aoa_step of the slot's core
    decisions (state, action, explore flag, z) -> in-memory decision log per slot
    AOA_CMD_CLIMB / HOVER / THROTTLE -> plant modes        one plant tick of the slot

An episode ends when the core enters RETURN. The slot's plant is then teleported back to
the start point hovering (``plant.reset``); the core settles there (RETURN) and waits in
WAIT_POLICY. Every ``round_ticks`` ticks one learning round takes every slot whose episode
ended: its semi-Markov steps and rewards (Eq 19, 20, exactly the rules of
``harness/episode_log.py``; ``episode_steps`` works on the decision arrays and is tested
against ``load_episode`` on the core's own CSV log), one update of the learner
(``harness.learner.Learner``: the critic, vectorised over agents) for all of them, then each gets
its next policy from the learner through ``core.uplink``: in training the greedy policy with the
episode-long exploratory table (eps_episode decreasing linearly to 0 over the first half,
section IV.D) and eps_step; in evaluation the greedy policy with flags bit 0 (no exploring
start, no exploration, no learning). When the
core is about to start the episode (WAIT_POLICY with a policy pending), the plant and the
noise of the slot are reset, so tick 0 always starts from the same state however long the
slot waited.

Reproducibility: an agent's run depends only on its own numbers, never on the slot, the
batch size, the number of workers or the scheduler: actor seed ``agent_seed(seed, gid)``,
policy-building stream ``agent_seed(seed, gid | 2**31)``, noise
``SeedSequence([seed, gid, episode])`` (sim.noise), with ``gid`` the agent's global id.
Slots are refilled from a queue of agents, so agents of different lengths share one batch.
Hyper-parameters (lambda, eps_step, alpha0, K of Eq 21, eps_episode0, episodes) and the
noise sigma are per agent, so a whole grid runs in one batch.

The full chain (``chain="full"``, issue 9; docs/fullchain.md; the core of ``codegen.schema.as_flown(params)``,
the save the vehicle flies): each slot flies the *true*
vehicle (``truth``, a second profile) through Paparazzi's loop with its sensors
(sim.cfullchain.CFullChain), and the core runs in estimate mode (inject 0): nothing of the
state signal is given, the core estimates it (Eq 12) with the rotor gain of its own 2 s
initialisation (Eq 10), flown when the agent takes its slot, at ``sim.fullchain.init_height``.
Between episodes the vehicle flies back to the start point (RETURN, no teleport). Noise: one
stream per agent for its whole flight, ``SeedSequence([seed, gid])``, ``N_NOISE`` normals per
tick drawn always (as harness.fullchain.ChainFlight's vehicle ``gid``), times the agent's
``noise_scale`` (harness.batch.agents.Agents: the full chain's name of the noise level; paper
mode's ``sigma`` is an absolute std) scales the white noise of every sensor (IMU,
gyros, motion capture). A slot waiting for its policy is frozen, as in paper mode, so an agent's
run still depends only on its seeds.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from codegen.protocol import INDEX_TO_CODE, Action, Column, Outcome, Phase, decision_parts, n_states
from codegen.schema import as_flown
from harness.batch import cloop
from harness.batch.agents import Agents
from harness.batch.episode_steps import episode_steps
from harness.critic import QLambdaCritic, Steps
from harness.learner import Learner
from harness.module import Core
from sim.cplant import CVerticalPlant
from sim.noise import StateNoise
from sim.reference import LOOPS
from sim.rng import agent_seed


@dataclass
class AgentResult:
    """Everything kept of one agent (arrays; see BatchTrainer.results)."""
    gid: int
    q: np.ndarray                  # (n_states, 3) final Q
    greedy: np.ndarray             # (n_states,) greedy action codes after training
    train_reward: np.ndarray       # (n_train,)
    train_outcome: np.ndarray      # (n_train,) codegen.protocol.Outcome
    eval_reward: np.ndarray        # (n_eval,)
    eval_outcome: np.ndarray       # (n_eval,)
    eval_visits: np.ndarray        # (n_states,) evaluation episodes in which each state was visited
    eval_save_state: np.ndarray    # (n_states,) evaluation saves decided in each state
    last_change: int               # training episode after which the greedy policy last changed (-1 never)
    mean_q: np.ndarray             # (n_train,) mean Q after each training episode
    policy_changes: np.ndarray     # (n_train,) states whose greedy action changed in each episode
    ticks: int = 0                 # ticks the agent's episodes lasted (agent-steps)


#: the core as the batch builds it: no on-board log and no RL_STEPS buffer (the steps come from the
#: decision log): a one-record ring and no step records keep each instance small (cache; 1.4 KB, not 60)
BATCH_DEFINES = {"AOA_LOG_RING": 1, "AOA_STEPS_MAX": 0}

class BatchTrainer:
    """n_slots agents at a time; slots are refilled from the queue of ``agents``.

    ``run()`` returns {gid: AgentResult}. ``keep_logs`` (a folder) writes each episode's
    log as CSV (codegen.logio.write_log, codegen.columns names: tick, episode, z, f_ext_z (the
    core's state signal), state, action, explore; one row per episode tick, as the core logs on
    board, so harness.episode_log reads it) to ``<keep_logs>/agent<gid>/ep<k>.csv``.
    """

    def __init__(self, params, agents: Agents, seed: int = 0, n_slots: int | None = None,
                 round_ticks: int | None = None, keep_logs: str | Path | None = None,
                 progress: Callable[[int], None] | None = None, check_summary: bool = False,
                 loop: str = "c", chain: str = "paper", truth=None, sensors=None, numeric: str = "float"):
        """chain "paper" (Eq 18 + noise injected) or "full" (the full chain of ``truth``, default
        the profile itself, with ``sensors``, default the truth's [sensors]: sim.fullchain.ChainSensors.from_params);
        loop "c" (the engine) or "python" (its reference, sim.reference: the tests' oracle); numeric
        "float" (the core as the Bebop flies it) or "fixed" (the integer-only core, docs/fixed_point.md)."""
        if chain == "full":   # the save the vehicle flies (flight.save_as_flown; paper mode keeps [episode]'s)
            params = as_flown(params)
        self.params = params
        self.agents = agents
        self.seed = int(seed)
        if not 0 <= self.seed < 1 << 32:
            raise ValueError(f"seed {seed}: must be in 0 .. 2**32-1")
        n = len(agents) if n_slots is None else min(int(n_slots), len(agents))
        if n < 1:
            raise ValueError("no agents to run")
        self.n = n
        # a round's Python costs about as much as a few hundred ticks of 1000 slots in C, and a slot
        # that waits for its policy costs nothing in the C loop: rare rounds, rarer with fewer slots
        self.round_ticks = int(round_ticks) if round_ticks else max(1024, min(4096, 1024000 // n // 32 * 32))
        if self.round_ticks < 1:
            raise ValueError(f"round_ticks = {round_ticks}: at least 1")
        self.keep_logs = None if keep_logs is None else Path(keep_logs)
        self.progress = progress
        self.check_summary = check_summary
        ep = params.episode
        self.start = float(ep.start_height)
        self.cap = int(round(ep.timeout * ep.freq)) + 2
        self.z_ge32 = np.float32(ep.z_ge)
        if loop not in LOOPS:
            raise ValueError(f"loop {loop!r}: 'c' (the engine) or 'python' (its reference, for tests)")
        self.loop = loop
        if chain not in ("paper", "full"):
            raise ValueError(f"chain {chain!r}: 'paper' or 'full'")
        from sim.task_world import check_chain
        check_chain(params, chain)
        from sim.extension import NUMERIC_DEFINES
        if numeric not in NUMERIC_DEFINES:
            raise ValueError(f"numeric {numeric!r}: one of {', '.join(NUMERIC_DEFINES)}")
        defines = {**BATCH_DEFINES, **NUMERIC_DEFINES[numeric]}
        ext = cloop.build(params, defines)          # the one extension: core, plant, chain, engine
        self.inject = chain == "paper"
        self.core = Core(n, params, seeds=np.ones(n, np.uint32), inject=self.inject, log=False, defines=defines,
                         ext=ext)
        ffi = self.core.ffi
        size = ffi.sizeof("aoa_t")
        off = ffi.offsetof("aoa_t", "summary") + ffi.offsetof("aoa_episode_t", "outcome")
        buf = np.frombuffer(ffi.buffer(self.core.c_cores), np.uint8)
        self._summary_outcome = np.lib.stride_tricks.as_strided(buf[off:], (n,), (size,))
        # the paper world's C plant (sim.cplant); the full chain: its true vehicles
        self.chain = None
        if chain == "full":
            from sim.cfullchain import CFullChain
            from sim.fullchain import eq10_height
            truth = params if truth is None else truth
            task = params.task.obstacle        # a ceiling or wall task: its world and glue (sim.chain_task)
            self.chain = CFullChain(n, truth, sensors, ext=ext, world=task)
            self.z_init = eq10_height(params, truth)   # a ceiling task's at its start point, as ChainFlight's
            if task != "ground":
                from sim.chain_task import ChainTask
                self.chain.task = ChainTask(self.chain, params, self.seed, z_fly=self.z_init)
            self.plant = self.chain.plant
        else:
            self.plant = CVerticalPlant(n, params, ext=ext)
        self.chain_scale = np.ones(n)                    # full chain: factor on each slot's sensor normals
        self._gens: list = [None] * n                    # full chain: each slot's sensor-noise generator
        # the episode streams of sim.noise (StateNoise.start; the loop draws, so a one-sample chunk)
        self.noise = StateNoise(n, params, self.seed, np.zeros(n), vehicle_ids=np.zeros(n, np.int64), chunk=1)
        self.n_states = n_states(params)
        # runs of greedy self-transitions merge into one step only with gamma = 1 (harness.critic)
        self.compress = params.learning.gamma == 1.0
        # the critic, the policy streams and schedules of each slot's agent (harness.learner)
        self.learner = Learner.slots(params, n, self.n_states)
        if loop == "c" and isinstance(self.learner.critic, QLambdaCritic):   # Eq 3, 4 in C as well
            self.learner.critic.c = (self.core.ffi, self.core.lib)
        # per-slot bookkeeping
        self.slot_agent = np.full(n, -1, np.int64)      # index into agents, -1 free
        self.episode = np.zeros(n, np.int64)             # episodes finished by the slot's agent
        self.live = np.zeros(n, bool)
        self.need_policy = np.zeros(n, bool)             # waiting for its next policy
        self.ready = np.zeros(n, bool)                   # episode over, waiting for a round
        self.crashed = np.zeros(n, bool)
        self.ndec = np.zeros(n, np.int64)
        self.codes = np.zeros((n, self.cap), np.int16)
        self.decision_z = np.zeros((n, self.cap), np.float32)
        # with keep_logs: the episode tick of each decision, the height and the state signal of every episode tick
        self.decision_tick = np.zeros((n, self.cap), np.int32) if keep_logs is not None else None
        self.tick_z = np.zeros((n, self.cap), np.float32) if keep_logs is not None else None
        self.tick_fext = np.zeros((n, self.cap), np.float32) if keep_logs is not None else None
        self.fext_end = np.zeros(n, np.float32)
        self.ep_ticks = np.zeros(n, np.int64)
        self.z_end = np.zeros(n, np.float32)             # sensor height at the episode's last tick
        self._queue = 0
        self._phase = self.core.out["phase"]
        self.results: dict[int, AgentResult] = {}
        self._cur: dict[int, dict] = {}
        self.cloop = cloop.CLoop(self)
        self.ticks = 0
        self.agent_ticks = 0   # ticks of agents inside episodes
        self._flown = 0        # full chain: ticks flown by the agents that left their slots
        self.wall = 0.0
        #: process CPU seconds per phase of run(): the C ticks, the episodes' steps and outcomes, the
        #: critic, the per-agent results, the next policies (bench/bench_paper.py reads them)
        self.cpu = dict.fromkeys(("ticks", "steps", "critic", "results", "send"), 0.0)

    @property
    def critic(self):
        """The slots' critic (the learner's)."""
        return self.learner.critic

    # --- assignment -----------------------------------------------------------------
    def _assign(self, slots: np.ndarray) -> None:
        """Give free slots the next agents of the queue (or leave them idle)."""
        ag = self.agents
        lib = self.core.lib
        take = []
        for s in slots.tolist():
            if self._queue >= len(ag):
                self.slot_agent[s] = -1
                continue
            j = self._queue
            self._queue += 1
            gid = int(ag.gid[j])
            self.slot_agent[s] = j
            lib.aoa_init(self.core.instance(s), self.core.ac_id, agent_seed(self.seed, gid), int(self.inject))
            self.core.c_cores[s].log_on = 0
            self.noise.vehicle_ids[s] = gid
            self.noise.sigma[s] = ag.sigma[j]
            self.learner.start(s, ag, j, self.seed)
            self.episode[s] = 0
            nt, ne = int(ag.n_train[j]), int(ag.n_eval[j])
            self._cur[s] = dict(gid=gid, train_reward=np.zeros(nt), train_outcome=np.zeros(nt, np.int8),
                                eval_reward=np.zeros(ne), eval_outcome=np.zeros(ne, np.int8),
                                eval_visits=np.zeros(self.n_states, np.int64),
                                eval_save=np.zeros(self.n_states, np.int64),
                                last_change=-1, mean_q=np.zeros(nt), changes=np.zeros(nt, np.int16), ticks=0)
            if self.chain is not None:   # its own stream for its whole flight (harness.fullchain.ChainFlight)
                self._gens[s] = np.random.default_rng(np.random.SeedSequence([self.seed, gid]))
                self.cloop.set_stream(s, self._gens[s])
                if self.chain.task is not None:   # the task glue's own stream (harness.fullchain.ChainFlight's)
                    self.chain.task.restart(s, np.random.default_rng(np.random.SeedSequence([self.seed, gid, 21])))
                self.chain_scale[s] = ag.noise_scale[j]
            take.append(s)
        if take:
            self.need_policy[np.array(take, np.int64)] = True
            if self.chain is not None:   # take-off hover, where the core's Eq 10 initialisation runs
                mask = np.zeros(self.n, bool)
                mask[take] = True
                self._flown += int(self.chain.tick[mask].sum())
                self.chain.reset(mask, self.z_init)

    # --- policies -------------------------------------------------------------------
    def _send(self, slots: np.ndarray) -> None:
        """Uplink the next episode's policy to each slot (training or evaluation; harness.learner)."""
        pays = self.learner.policies(slots, self.episode[slots]).payloads(self.core.ac_id)
        up = self.core.uplink
        for s, pay in zip(slots.tolist(), pays):
            r = up(s, pay)
            if r != 0:
                raise RuntimeError(f"slot {s}: the C core rejected the RL_POLICY (ACK reason {r}); "
                                   "the payload layout no longer matches codegen/messages.py")
        self._start(slots)

    def _start(self, slots: np.ndarray) -> None:
        """The next step starts these slots' episodes: paper mode, plant at the start point and fresh
        noise (tick 0); the full chain, where the vehicle is."""
        self.need_policy[slots] = False
        self.live[slots] = True
        self.ndec[slots] = 0
        if self.chain is not None:      # the vehicle is there (it flew back); its stream goes on
            return
        mask = np.zeros(self.n, bool)
        mask[slots] = True
        self.plant.reset(mask, self.start)
        self.cloop.start_noise(slots, self.episode[slots])

    # --- learning round -------------------------------------------------------------
    def _round(self) -> None:
        """Learn every finished episode, then send the next policies to the slots that wait for one."""
        self._learn()
        send = np.flatnonzero(self.need_policy & (self._phase == Phase.WAIT_POLICY))
        if send.size:
            t0 = time.process_time()
            self._send(send)
            self._spent("send", t0)

    def _learn(self) -> None:
        slots = np.flatnonzero(self.ready)
        if not slots.size:
            return
        t0 = time.process_time()
        self.ready[slots] = False
        ag = self.agents
        j = self.slot_agent[slots]
        k = self.episode[slots]
        n = self.ndec[slots]
        last_i = np.maximum(n - 1, 0)
        last, last_z = self.codes[slots, last_i], self.decision_z[slots, last_i]   # each episode's last decision
        if self.loop == "c" and self.compress:
            steps, total = self.cloop.steps(slots)
        else:   # the numpy reference (harness.batch.episode_steps), on the whole decision logs
            w = max(int(n.max()), 1)
            steps, total = episode_steps(self.codes[slots, :w], self.decision_z[slots, :w], n, self.crashed[slots],
                                         self.params, self.compress)
        outcome = self._outcome(slots, last, last_z, n)
        if self.keep_logs is not None:
            self._write_logs(slots, self.codes[slots, :max(int(n.max()), 1)], n, outcome, total)
        t0 = self._spent("steps", t0)
        ntr = ag.n_train[j]
        train = self.learner.training(slots, k)
        if train.any():
            ts = slots[train]
            st = Steps(steps.states[train], steps.actions[train], steps.rewards[train], steps.n_steps[train],
                       steps.repeat[train], steps.explore[train])
            changes = self.learner.learn(ts, st)
            meanq = self.learner.q[ts].mean(axis=(1, 2))
        t0 = self._spent("critic", t0)
        ti = 0
        for idx, s in enumerate(slots.tolist()):
            c = self._cur[s]
            e = int(k[idx])
            c["ticks"] += int(self.ep_ticks[s])
            if train[idx]:
                c["train_reward"][e] = total[idx]
                c["train_outcome"][e] = outcome[idx]
                c["mean_q"][e] = meanq[ti]
                c["changes"][e] = changes[ti]
                if changes[ti]:
                    c["last_change"] = e
                ti += 1
            else:
                m = e - int(ntr[idx])
                c["eval_reward"][m] = total[idx]
                c["eval_outcome"][m] = outcome[idx]
                vs = np.unique(steps.states[idx, :steps.n_steps[idx]])
                c["eval_visits"][vs] += 1
                if outcome[idx] in (int(Outcome.CORRECT_SAVE), int(Outcome.FALSE_SAVE)):
                    c["eval_save"][decision_parts(int(last[idx]))[0]] += 1
        self.episode[slots] += 1
        done = self.episode[slots] >= ntr + ag.n_eval[j]
        if done.any():
            for s in slots[done].tolist():
                self._close(s)
            self._assign(slots[done])
        self.need_policy[slots[~done]] = True
        self._spent("results", t0)

    def _spent(self, phase: str, t0: float) -> float:
        """Add the process CPU time since t0 to phase (self.cpu); returns now."""
        now = time.process_time()
        self.cpu[phase] += now - t0
        return now

    def _outcome(self, slots, last, last_z, n) -> np.ndarray:
        """Outcome of each episode: the core's own RL_EPISODE summary (checked against the log:
        each episode's last decision code and height)."""
        out = self._summary_outcome[slots].astype(np.int64)
        if self.check_summary:
            saved = (n > 0) & (decision_parts(last)[1] == Column.SAVE)
            want = np.where(self.crashed[slots], int(Outcome.CRASH),
                            np.where(saved, np.where(last_z <= self.z_ge32, int(Outcome.CORRECT_SAVE),
                                                     int(Outcome.FALSE_SAVE)), int(Outcome.TIMEOUT)))
            if np.any(want != out):
                raise AssertionError(f"core summaries {out.tolist()} differ from the decision logs {want.tolist()}")
        return out

    def _close(self, s: int) -> None:
        c = self._cur.pop(s)
        q = self.learner.q[s].copy()
        self.results[c["gid"]] = AgentResult(
            gid=c["gid"], q=q, greedy=self.learner.greedy_codes(np.array([s]))[0], train_reward=c["train_reward"],
            train_outcome=c["train_outcome"], eval_reward=c["eval_reward"], eval_outcome=c["eval_outcome"],
            eval_visits=c["eval_visits"], eval_save_state=c["eval_save"], last_change=c["last_change"],
            mean_q=c["mean_q"], policy_changes=c["changes"], ticks=c["ticks"])
        if self.progress is not None:
            self.progress(1)

    def _write_logs(self, slots, codes, n, outcome, total) -> None:
        from codegen.logio import write_log
        from harness.episode_log import trailer_line

        for idx, s in enumerate(slots.tolist()):
            gid = self._cur[s]["gid"]
            m, t_end = int(n[idx]), int(self.ep_ticks[s])
            c = codes[idx, :m].astype(np.int64)
            # one row per tick as on board: frozen / not-yet-active ticks have state -1, action 0;
            # the last row is the tick that ended the episode (action 4 after a crash)
            state = np.full(t_end + 1, -1)
            action, explore = np.zeros(t_end + 1, np.int64), np.zeros(t_end + 1, np.int64)
            at = self.decision_tick[s, :m]
            s_, a_, flag = decision_parts(c)
            state[at], action[at], explore[at] = s_, INDEX_TO_CODE[a_], flag
            action[t_end] = int(Action.ABORTED) if outcome[idx] == int(Outcome.CRASH) else int(Action.NONE)
            d = self.keep_logs / f"agent{gid}"
            d.mkdir(parents=True, exist_ok=True)
            ep, out, r = int(self.episode[s]), int(outcome[idx]), float(total[idx])
            write_log(d / f"ep{ep}.csv", {
                "tick": np.arange(t_end + 1), "episode": np.full(t_end + 1, ep, np.int64),
                "z": np.append(self.tick_z[s, :t_end], self.z_end[s]).astype(np.float64),
                "f_ext_z": np.append(self.tick_fext[s, :t_end], self.fext_end[s]).astype(np.float64),
                "state": state, "action": action, "explore": explore},
                trailer=lambda body, ep=ep, out=out, r=r: trailer_line(ep, ep, body, out, r))

    # --- the ticks ------------------------------------------------------------------
    def run_ticks(self, ticks: int) -> None:
        """``ticks`` ticks of every slot with an agent, no round falling inside them: one call of the loop."""
        t0 = time.process_time()
        self.agent_ticks += self.cloop.run(ticks)
        self.ticks += ticks
        self._spent("ticks", t0)

    def run(self, max_ticks: int | None = None) -> dict[int, AgentResult]:
        """Run every agent of the queue to the end; return {gid: AgentResult}."""
        t0 = time.perf_counter()
        self._assign(np.arange(self.n))
        limit = np.iinfo(np.int64).max if max_ticks is None else int(max_ticks)
        while (self.slot_agent >= 0).any():
            if self.ticks >= limit:
                raise RuntimeError(f"batch did not finish within {limit} ticks")
            self.run_ticks(self.round_ticks - self.ticks % self.round_ticks)   # up to the next round
            self._round()
        self.wall += time.perf_counter() - t0
        return self.results

    @property
    def flown_ticks(self) -> int:
        """The full chain: every tick flown (Eq 10 initialisations, episodes, flights back); the
        chain counts each vehicle's ticks since its take-off."""
        return self._flown + (0 if self.chain is None else int(self.chain.tick.sum()))
