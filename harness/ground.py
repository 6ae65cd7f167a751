"""The ground-station critic: `python -m harness ground`.

It knows only the Ivy bus, the aircraft id and where the drone's episode logs
are (an FTP server, as on a Bebop, or a folder), so it works against a real
Paparazzi setup as well as against `python -m harness drone`.

Per episode i (0-based; on the wire and in the logs episodes count from 1):
  1. send RL_POLICY for episode i + 1 (seq = i + 1) and retransmit until the drone
     acknowledges it (a NACK is reported with its reason);
  2. wait for RL_EPISODE i + 1, fetch its log, check it (harness.episode_log) and,
     in a training episode, update Q (Watkins's Q(lambda), harness.critic);
  3. build the policy for episode i + 1 (greedy, plus the episode-long
     exploratory table and eps-greedy in training; fully greedy in
     evaluation) and checkpoint everything atomically.
A restarted ground station resumes from its checkpoint: an episode already
learned is never learned again, and one that finished while the station was
down is learned from the drone's repeated RL_EPISODE announcement.
"""
from __future__ import annotations

import ftplib
import logging
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import numpy as np

from codegen.protocol import INDEX_ACTION, Outcome, log_file_name
from harness.checkpoint import read_json, write_json
from harness.codec import ack_reason_name
from harness.critic import CriticConfig, QLambdaCritic, Steps
from harness.episode_log import EpisodeLogError, load_episode
from harness.ivylink import IvyLink

from sim.actor import build_episode_policy
from sim.rng import XorShift32, agent_seed

log = logging.getLogger("airflow_oa.ground")
INDEX_TO_CODE = np.array([int(a) for a in INDEX_ACTION])


class GroundError(RuntimeError):
    """The ground station cannot go on (drone silent, policy refused, ...)."""


def fetch_log(source: str, name: str, dest: Path, timeout: float = 10.0) -> Path:
    """Copy one episode log from an FTP URL (ftp://host:port/dir) or a folder into dest."""
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / name
    if source.startswith("ftp://"):
        u = urlparse(source)
        with ftplib.FTP() as ftp:
            ftp.connect(u.hostname or "127.0.0.1", u.port or 21, timeout=timeout)
            ftp.login(u.username or "anonymous", u.password or "")
            if u.path.strip("/"):
                ftp.cwd(u.path)
            tmp = out.with_name(out.name + ".part")
            with open(tmp, "wb") as fh:
                ftp.retrbinary(f"RETR {name}", fh.write)
            tmp.replace(out)
    else:
        shutil.copyfile(Path(source) / name, out)
    return out


@dataclass
class GroundConfig:
    ac_id: int = 1
    n_train: int = 50
    n_eval: int = 20
    seed: int = 1
    policy_timeout: float = 30.0     # s without an ACK -> give up
    episode_timeout: float = 300.0   # s without RL_EPISODE -> give up
    retransmit: float = 0.5          # s between RL_POLICY retransmissions
    critic: dict[str, Any] = field(default_factory=dict)  # CriticConfig overrides


class GroundStation:
    def __init__(self, link: IvyLink, logs: str, run_dir: Path, params, cfg: GroundConfig):
        self.link, self.logs, self.params, self.cfg = link, logs, params, cfg
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.ckpt_path = self.run_dir / "ground_checkpoint.json"
        link.subscribe("RL_POLICY_ACK", str(cfg.ac_id))
        link.subscribe("RL_EPISODE", str(cfg.ac_id))
        crit_cfg = CriticConfig.from_params(params, cfg.n_train, **cfg.critic)
        if self.ckpt_path.exists():
            self._load(read_json(self.ckpt_path))
        else:
            self.critic = QLambdaCritic(1, crit_cfg, params.state.n_bins * 3)
            self.stream = XorShift32([agent_seed(cfg.seed, 0x6C)])
            self.done = 0
            self.results: list[dict[str, Any]] = []
            self.history: list[dict[str, Any]] = []
            self.policy = self._build_policy(0)
            self._checkpoint()

    # -- state ----------------------------------------------------------------
    def _checkpoint(self) -> None:
        write_json(self.ckpt_path, {"critic": self.critic.state_dict(), "stream": self.stream.state,
                                    "done": self.done, "results": self.results, "policy": self.policy,
                                    "history": self.history})

    def _load(self, st: dict[str, Any]) -> None:
        c = st["critic"]
        c["q"] = np.asarray(c["q"], dtype=np.float64)
        c["episode"] = np.asarray(c["episode"], dtype=np.int64)
        self.critic = QLambdaCritic.from_state(c)
        self.stream = XorShift32(np.asarray(st["stream"], dtype=np.uint64))
        self.done, self.results, self.policy = int(st["done"]), st["results"], st["policy"]
        self.history = st["history"]
        log.info("resumed from %s at episode %d", self.ckpt_path, self.done)

    def _build_policy(self, i: int) -> dict[str, Any]:
        """RL_POLICY fields for episode i."""
        greedy = INDEX_TO_CODE[self.critic.greedy()[0]]
        training = i < self.cfg.n_train
        if training:
            eps_ep = float(self.critic.config.eps_episode(i))
            pol, expl = build_episode_policy(greedy[None, :], eps_ep, self.stream)
            pol, expl = pol[0], expl[0]
        else:
            pol, expl = greedy, np.zeros_like(greedy)
        mask = int(sum(1 << s for s in np.flatnonzero(expl)))
        return {"ac_id": self.cfg.ac_id, "seq": (i + 1) & 0xFFFF, "episode": (i + 1) & 0xFFFF,
                "flags": 0 if training else 1,
                "eps_step": float(self.critic.config.eps_step) if training else 0.0,
                "explore": mask, "policy": [int(x) for x in pol]}

    # -- one episode ------------------------------------------------------------
    def _send_policy(self) -> None:
        seq = self.policy["seq"]
        pol_dir = self.run_dir / "policies"
        pol_dir.mkdir(exist_ok=True)
        write_json(pol_dir / f"ep{self.policy['episode']}.json", self.policy)
        deadline = time.monotonic() + self.cfg.policy_timeout
        while time.monotonic() < deadline:
            self.link.send("RL_POLICY", self.policy)
            end = time.monotonic() + self.cfg.retransmit
            while time.monotonic() < end:
                m = self.link.receive(max(end - time.monotonic(), 0.01))
                if m is None:
                    continue
                _, name, f = m
                if name == "RL_POLICY_ACK" and f["seq"] == seq:
                    if f["reason"] == 0:
                        return
                    raise GroundError(f"drone refused policy seq {seq}: {ack_reason_name(f['reason'])}")
                if name == "RL_EPISODE":
                    self._pending_episode = f
        raise GroundError(f"no RL_POLICY_ACK for seq {seq} within {self.cfg.policy_timeout} s: "
                          f"is the drone (ac_id {self.cfg.ac_id}) on bus {self.link.bus}?")

    def _wait_episode(self, i: int) -> dict[str, Any]:
        pending = getattr(self, "_pending_episode", None)
        self._pending_episode = None
        if pending is not None and pending["episode"] == ((i + 1) & 0xFFFF):
            return pending
        deadline = time.monotonic() + self.cfg.episode_timeout
        while time.monotonic() < deadline:
            m = self.link.receive(0.2)
            if m and m[1] == "RL_EPISODE" and m[2]["episode"] == ((i + 1) & 0xFFFF):
                return m[2]
        raise GroundError(f"no RL_EPISODE {i} within {self.cfg.episode_timeout} s")

    def step(self) -> dict[str, Any]:
        i = self.done
        self._send_policy()
        ann = self._wait_episode(i)
        path = fetch_log(self.logs, log_file_name(ann["log_index"]), self.run_dir / "logs")
        training = i < self.cfg.n_train
        res: dict[str, Any] = {"episode": i, "training": training, "log": str(path)}
        try:
            ep = load_episode(path, self.params)
        except EpisodeLogError as exc:
            log.error("episode %d: %s — Q unchanged", i, exc)
            res.update(outcome="REJECTED", reason=str(exc), total_reward=None)
        else:
            if training:
                old = self.critic.greedy()[0].copy()
                self.critic.update(np.array([0]), Steps.from_lists([(ep.states, ep.actions, ep.rewards, ep.explore)]))
                changed = int(np.count_nonzero(old != self.critic.greedy()[0]))
            else:
                changed = 0
            res.update(outcome=ep.outcome.name, total_reward=ep.total_reward, policy_changes=changed)
            self.history.append({"episode": i, "mean_q": float(self.critic.q.mean()), "changes": changed})
        self.results.append(res)
        self.done += 1
        self.policy = self._build_policy(self.done)
        self._checkpoint()
        return res

    def run(self, progress=None) -> list[dict[str, Any]]:
        total = self.cfg.n_train + self.cfg.n_eval
        while self.done < total:
            res = self.step()
            if progress:
                progress(res)
        return self.results

    def summary(self) -> dict[str, Any]:
        ev = [r for r in self.results if not r["training"] and r["total_reward"] is not None]
        saves = [r for r in ev if r["outcome"] == Outcome.CORRECT_SAVE.name]
        return {"episodes": len(self.results), "train": self.cfg.n_train, "eval": self.cfg.n_eval,
                "eval_mean_reward": float(np.mean([r["total_reward"] for r in ev])) if ev else None,
                "eval_correct_saves": len(saves) / len(ev) if ev else None,
                "rejected": sum(r["outcome"] == "REJECTED" for r in self.results),
                "greedy_policy": [int(x) for x in INDEX_TO_CODE[self.critic.greedy()[0]]]}


def main(argv: list[str] | None = None) -> int:
    import argparse
    import json
    import sys

    from codegen.schema import load_params_or_exit
    from harness.ivylink import DEFAULT_BUS

    ap = argparse.ArgumentParser(prog="python -m harness ground", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bus", default=DEFAULT_BUS, help=f"Ivy bus (default {DEFAULT_BUS})")
    ap.add_argument("--ac-id", type=int, default=1, help="aircraft id (default 1)")
    ap.add_argument("--ftp", required=True, help="where the logs are: ftp://HOST:PORT/DIR or a folder")
    ap.add_argument("--run-dir", default="runs/ground", help="checkpoint, fetched logs, results")
    ap.add_argument("--params", default="bebop1", help="vehicle profile (default bebop1)")
    ap.add_argument("--train", type=int, default=50, help="training episodes (default 50)")
    ap.add_argument("--eval", type=int, default=20, help="greedy evaluation episodes (default 20)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the exploration stream")
    ap.add_argument("--alpha-k", choices=("n_episodes", "half"), default=None,
                    help="K of Eq 21: N (paper) or N/2 (authors' critic); default from the profile")
    ap.add_argument("--episode-timeout", type=float, default=300.0, help="seconds to wait for an episode")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="ground: %(message)s")
    params = load_params_or_exit(args.params)
    critic = {"alpha_k": args.alpha_k} if args.alpha_k else {}
    cfg = GroundConfig(ac_id=args.ac_id, n_train=args.train, n_eval=args.eval, seed=args.seed,
                       episode_timeout=args.episode_timeout, critic=critic)
    with IvyLink(f"airflow_oa_ground_{args.ac_id}", args.bus) as link:
        station = GroundStation(link, args.ftp, Path(args.run_dir), params, cfg)
        try:
            station.run(progress=lambda r: print(json.dumps(r), flush=True))
        except GroundError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        write_json(Path(args.run_dir) / "ground_summary.json", station.summary())
    return 0
