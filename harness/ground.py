"""The ground-station critic: `python -m harness ground`.

It knows only the Ivy bus, the aircraft id and where the drone's episode logs
are (an FTP server, as on a Bebop, or a folder), so it works against a real
Paparazzi setup as well as against `python -m harness drone`.

Per episode i (0-based; on the wire and in the logs episodes count from 1):
  1. send RL_POLICY for episode i + 1 (seq = i + 1) and retransmit until the drone
     acknowledges it (a NACK is reported with its reason);
  2. wait for RL_EPISODE i + 1, fetch its log (or, `--transport telemetry`, gather its RL_STEPS
     parts: harness.telemetry_steps), check it (harness.episode_log) and,
     in a training episode, update Q (the profile's learner, harness.learner: the
     paper's Watkins's Q(lambda), harness.critic, or the planning critic);
  3. have the learner build the policy for episode i + 1 (greedy, plus the episode-long
     exploratory table and eps-greedy in training; fully greedy in
     evaluation) and checkpoint everything atomically.
A restarted ground station resumes from its checkpoint: an episode already
learned is never learned again, and one that finished while the station was
down is learned from the drone's repeated RL_EPISODE announcement.

Before its first policy it waits for the drone's RL_STATUS and compares its config_hash with
the hash of its own profile (codegen.config_hash): a drone whose module was compiled from
another profile, or with an airframe define overriding a default, is refused (exit 2, one
line naming both hashes): no policy sent, nothing learned. Every later RL_STATUS is checked too.

It goes on where it can (issue 11):
- BUSY (the glue answers it until the flight plan reaches the episodes block)
  is retried with back-off, for as long as the drone keeps answering;
- a drone that restarted (RL_STATUS: waiting for a policy, another episode)
  gets the policy again within seconds; a drone already past the checkpoint
  (STALE_SEQUENCE, e.g. after a rollback) has its episode's log learned as
  announced by the log's own trailer;
- an episode without a usable log (announced with log_index LOG_INDEX_NONE, FTP 550, a folder
  without the file, or a log refused by harness.episode_log) is LOST or
  REJECTED: Q unchanged, listed in the summary, and the next episode flown; --max-rejected
  (default 10) episodes rejected in a row stop the session (exit 1) with the causes seen;
- a full or read-only disk: one line naming the file and the cause, the last
  good checkpoint kept, no partial file, and the same write retried until
  it succeeds (the run resumes by itself);
- every checkpoint keeps the one before it (ground_checkpoint.prev.json):
  `--rollback` resumes from it when the latest is corrupt.
"""
from __future__ import annotations

import ftplib
import gzip
import hmac
import logging
import re
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

import numpy as np

from codegen.config_hash import config_hash, hash_text
from codegen.messages import DOWNLINK_SIGN_LINK, GROUND_SIGN_LINK, LOG_SIGN_LINK
from codegen.schema import as_flown
from codegen.protocol import LOG_INDEX_NONE, Outcome, Phase, StatusFlag, log_file_name, n_states
from harness.checkpoint import DISK_ERRNOS, DiskWriteError, previous_path, read_json, write_json
from harness import signing
from harness.codec import ack_reason_name
from harness.signed_fields import SIGN_NAMES, frame_of, sign_fields, unsigned
from harness.critic import CriticConfig, Steps
from harness.episode_log import (EpisodeLogError, check_announcement, check_policy, check_signature, load_episode,
                                 max_log_bytes)
from harness.ivylink import IvyLink
from harness.learner import Learner, critic_from_state, make_critic, policy_stream_seed
from harness.telemetry_steps import StepsCollector, episode_of_parts
from sim.rng import XorShift32

log = logging.getLogger("airflow_oa.ground")


class GroundError(RuntimeError):
    """The ground station cannot go on (drone silent, policy refused, ...)."""


class ConfigMismatch(GroundError):
    """The drone's module was compiled with another configuration than the ground's profile."""


class SecondGround(GroundError):
    """Another ground station flies this aircraft on the bus: two critics would split its flights."""


class LogMissing(Exception):
    """The drone has no log for this episode (FTP 550, no such file)."""


class LogRefused(LogMissing):
    """The drone's log is larger than any episode's can be, or did not arrive within the deadline:
    not downloaded (and not retried), the episode is lost."""


def fetch_log(source: str, name: str, dest: Path, timeout: float = 10.0, max_bytes: int | None = None,
              deadline: float | None = None) -> Path:
    """Copy one episode log from an FTP URL (ftp://host:port/dir) or a folder into dest.

    Written to `<name>.part` then renamed: on any failure no partial file is left. The download
    stops as soon as it exceeds max_bytes or lasts longer than deadline seconds (LogRefused): an
    endless or trickling stream never fills the disk or holds the ground. LogMissing if the drone
    has no such file; OSError / ftplib errors otherwise (socket timeout: `timeout` per read)."""
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / name
    tmp = out.with_name(out.name + ".part")
    t_end = None if deadline is None else time.monotonic() + deadline
    try:
        if source.startswith("ftp://"):
            u = urlparse(source)
            with ftplib.FTP() as ftp:
                ftp.connect(u.hostname or "127.0.0.1", u.port or 21, timeout=timeout)
                ftp.login(u.username or "anonymous", u.password or "")
                if u.path.strip("/"):
                    ftp.cwd(u.path)
                with open(tmp, "wb") as fh:
                    got = 0

                    def write(block: bytes) -> None:
                        nonlocal got
                        got += len(block)
                        if max_bytes is not None and got > max_bytes:
                            raise LogRefused(f"{source}{name}: more than {max_bytes} bytes, longer than any "
                                             "episode's log: not downloaded")
                        if t_end is not None and time.monotonic() > t_end:
                            raise LogRefused(f"{source}{name}: not downloaded within {deadline:g} s "
                                             f"({got} bytes arrived)")
                        fh.write(block)
                    try:
                        ftp.retrbinary(f"RETR {name}", write)
                    except LogRefused:   # the server may answer the abort (426): drop the connection
                        ftp.close()
                        raise
                    except ftplib.error_perm as exc:
                        if str(exc).startswith("550"):
                            raise LogMissing(f"{source}{name}: {exc}") from None
                        raise
        else:
            src = Path(source) / name
            if not src.is_file():
                raise LogMissing(f"{src}: no such file")
            if max_bytes is not None and src.stat().st_size > max_bytes:
                raise LogRefused(f"{src}: more than {max_bytes} bytes, longer than any episode's log: not copied")
            shutil.copyfile(src, tmp)
        tmp.replace(out)
    except BaseException as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        if isinstance(exc, OSError) and exc.errno in DISK_ERRNOS:
            raise DiskWriteError(exc.errno, f"could not write {out}: {exc.strerror}; no partial file kept "
                                            "(free disk space or make it writable)") from exc
        raise
    return out




def compress_log(path: Path) -> Path:
    """path gzip-compressed beside it (<name>.gz, via .part and rename), the plain copy removed:
    the ground keeps every log it learned from or refused at a fraction of its size
    (harness.episode_log reads .gz alike). An already compressed path is returned as it is."""
    if path.suffix == ".gz":
        return path
    out = path.with_name(path.name + ".gz")
    tmp = out.with_name(out.name + ".part")
    try:
        with open(path, "rb") as src, gzip.open(tmp, "wb", compresslevel=6) as dst:
            shutil.copyfileobj(src, dst)
        tmp.replace(out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    path.unlink()
    return out


@dataclass
class GroundConfig:
    ac_id: int = 1
    n_train: int = 50
    n_eval: int = 20
    seed: int = 1
    policy_timeout: float = 30.0     # s without an answer to a policy -> say so, retry with back-off
    give_up_after: float | None = None  # s without an answer -> GroundError (None: retry for ever)
    episode_timeout: float = 300.0   # s without RL_EPISODE -> send the policy again
    retransmit: float = 0.5          # s between RL_POLICY retransmissions
    busy_backoff: float = 8.0        # s, the longest wait between retransmissions while BUSY
    resync_after: float = 2.0        # s of RL_STATUS "waiting for a policy" (not ours) -> send it again
    fetch_tries: int = 5             # attempts to fetch a log over a failing link before it is LOST
    fetch_deadline: float = 30.0     # s, a log download that takes longer is refused (LOST)
    fetch_timeout: float = 10.0      # s, the FTP connection's timeout for each read (a silent server)
    disk_retry: float = 5.0          # s between retries of a write refused by a full / read-only disk
    rollback: bool = False           # start from the previous checkpoint (the latest is corrupt)
    profile: str = ""                # how the profile was given (--params P --set ...), for messages
    max_rejected: int = 10           # this many episodes rejected in a row stop the session (0: never)
    transport: str = "ftp"           # "ftp": the logs; "telemetry": RL_STEPS only (harness.telemetry_steps)


class GroundStation:
    def __init__(self, link: IvyLink, logs: str, run_dir: Path, params, cfg: GroundConfig,
                 sign_key: bytes | None = None):
        self.link, self.logs, self.params, self.cfg = link, logs, params, cfg
        # RL_POLICY signed with the vehicle's key (docs/signing.md); None: unsigned, as before
        self.signer = signing.Signer(sign_key, GROUND_SIGN_LINK) if sign_key is not None else None
        # the drone's answers and log trailers must be signed with the same key (docs/signing.md):
        # anything else is counted (self.sign_refused) and ignored, never acted on
        self.down_verifier = signing.Verifier(sign_key) if sign_key is not None else None
        self.log_verifier = signing.Verifier(sign_key) if sign_key is not None else None
        self.sign_refused: dict[str, int] = {}
        self._unsigned_senders: set[str] = set()
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.ckpt_path = self.run_dir / "ground_checkpoint.json"
        self._pending_episode: dict[str, Any] | None = None
        self._status: tuple[float, dict[str, Any]] | None = None  # (since, RL_STATUS) while it stays the same
        self._disk_trouble: str | None = None
        # what a module compiled from this profile reports: as the paper-mode simulator flies it, or
        # with the save as flown (codegen.schema.as_flown: the Bebop's module, the full-chain drone);
        # the critic learns the same from either (a save's reward and outcome are fixed at its decision);
        # and of either numeric variant (the integer-only core of the STM32 boards hashes its tunables in
        # their Q-formats: codegen.config_hash; its steps and logs read as the float core's)
        self.config_hash = config_hash(params)
        self.config_hashes = {config_hash(p, n) for p in (params, as_flown(params)) for n in ("float", "fixed")}
        self.drone_hash: int | None = None       # RL_STATUS.config_hash once heard (equal to it)
        self._flags_seen = 0          # RL_STATUS.flags (StatusFlag) seen during the current episode
        link.subscribe("RL_POLICY_ACK", str(cfg.ac_id))
        link.subscribe("RL_EPISODE", str(cfg.ac_id))
        link.subscribe("RL_STATUS", str(cfg.ac_id))
        self._steps = StepsCollector()   # RL_STEPS parts heard (--transport telemetry)
        if cfg.transport == "telemetry":
            link.subscribe("RL_STEPS", str(cfg.ac_id))
        link.subscribe("RL_POLICY", "ground_dl")   # another ground station's policies (_foreign_policy)
        crit_cfg = CriticConfig.from_params(params, cfg.n_train)     # the profile's [learning], --set applied
        start = previous_path(self.ckpt_path) if cfg.rollback else self.ckpt_path
        if start.exists():
            self._load(start)
            if cfg.rollback:  # the corrupt one is replaced, the good previous one kept as it is
                self._checkpoint(keep_previous=False)
        elif cfg.rollback:
            raise GroundError(f"--rollback: no previous checkpoint {start}")
        else:
            # agent 0's policy stream, as in batch
            self._learn_with(make_critic(params.learning.learner, 1, crit_cfg, n_states(params)),
                             XorShift32([policy_stream_seed(cfg.seed, 0)]))
            self.done = 0
            self.results: list[dict[str, Any]] = []
            self.history: list[dict[str, Any]] = []
            self.policy = self._build_policy(0)
            self._checkpoint()

    # -- state ----------------------------------------------------------------
    def _learn_with(self, critic, stream: XorShift32) -> None:
        """The station's learner (harness.learner): one agent, its critic and policy stream."""
        self.learner = Learner.station(critic, stream, self.cfg.n_train, self.params.learning.ties)

    @property
    def critic(self):
        return self.learner.critic

    @property
    def stream(self) -> XorShift32:
        return self.learner.stream

    def _checkpoint(self, keep_previous: bool = True) -> None:
        state = {"critic": self.critic.state_dict(), "stream": self.stream.state, "done": self.done,
                 "results": self.results, "policy": self.policy, "history": self.history}
        if self.down_verifier is not None:  # a restarted ground refuses what it accepted before (replays)
            state["sign_last"] = {"downlink": self.down_verifier.last.get(DOWNLINK_SIGN_LINK, 0),
                                  "log": self.log_verifier.last.get(LOG_SIGN_LINK, 0)}
        self.durably(lambda: write_json(self.ckpt_path, state, keep_previous=keep_previous))

    def durably(self, write):
        """Run a write; while the disk is full or read-only say so once, keep the last good
        files, and retry every disk_retry seconds until it succeeds."""
        while True:
            try:
                out = write()
            except OSError as exc:
                if exc.errno not in DISK_ERRNOS:
                    raise
                if self._disk_trouble != str(exc):
                    self._disk_trouble = str(exc)
                    print(f"ground: {exc}; retrying every {self.cfg.disk_retry:g} s", file=sys.stderr, flush=True)
                time.sleep(self.cfg.disk_retry)
                continue
            if self._disk_trouble is not None:
                print("ground: the disk takes writes again; resuming", file=sys.stderr, flush=True)
                self._disk_trouble = None
            return out

    def _load(self, path: Path) -> None:
        try:
            st = read_json(path)
            c = st["critic"]
            c["q"] = np.asarray(c["q"], dtype=np.float64)
            c["episode"] = np.asarray(c["episode"], dtype=np.int64)
            self._learn_with(critic_from_state(c), XorShift32(np.asarray(st["stream"], dtype=np.uint64)))
            self.done, self.results, self.policy = int(st["done"]), list(st["results"]), dict(st["policy"])
            self.history = list(st["history"])
            if self.signer is not None:   # its timestamps go on after the policy kept (ours, replayed or not)
                self.signer.last = max(self.signer.last, _policy_ts(self.policy))
            last = st.get("sign_last", {})
            if self.down_verifier is not None:
                self.down_verifier.floor = int(last.get("downlink", 0))
                self.log_verifier.floor = int(last.get("log", 0))
        except (ValueError, KeyError, TypeError) as exc:
            prev = previous_path(self.ckpt_path)
            hint = (f"; restart with --rollback to resume from {prev}" if path != prev and prev.exists()
                    else "; remove it to start afresh")
            raise GroundError(f"{path} is corrupt ({exc}){hint}") from None
        if self.critic.learner != self.params.learning.learner:
            raise GroundError(f"{path} was learned by the {self.critic.learner!r} learner and the profile asks for "
                              f"{self.params.learning.learner!r}: resume with --set "
                              f"learning__learner={self.critic.learner}, or use a new run folder")
        log.info("resumed from %s at episode %d", path, self.done)

    def _build_policy(self, i: int) -> dict[str, Any]:
        """RL_POLICY fields for episode i (0-based), the learner's."""
        fields = self.learner.policies(np.zeros(1, np.int64), np.array([i])).fields(0, self.cfg.ac_id)
        # signed once: its retransmissions are the same bytes (the drone answers them again)
        return sign_fields("RL_POLICY", fields, self.signer) if self.signer is not None else unsigned(fields)

    # -- one episode ------------------------------------------------------------
    def _receive(self, timeout: float):
        """The next message from the drone; with a key only genuine, fresh ones signed on the drone's
        downlink link id (docs/signing.md): the rest is counted in self.sign_refused and dropped."""
        m = self.link.receive(timeout)
        if m is not None and m[1] == "RL_POLICY":
            self._foreign_policy(*m)
            return None
        if m is None or self.down_verifier is None:
            return m
        _, name, f = m
        if f.get("sign_link", 0) != DOWNLINK_SIGN_LINK:
            why = "unsigned" if not any(f.get(k, 0) for k in SIGN_NAMES) else "other_link"
        else:
            why = self.down_verifier.check(frame_of(name, f))
        if why == "ok":
            return m
        self.sign_refused[why] = self.sign_refused.get(why, 0) + 1
        if sum(self.sign_refused.values()) in (1, 10, 100, 1000, 10000):
            print(f"ground: {sum(self.sign_refused.values())} message(s) refused by their signature so far "
                  f"({', '.join(f'{n} {k}' for k, n in sorted(self.sign_refused.items()))}): forged, replayed, or "
                  "a drone without this key (--sign-key, AIRFLOW_OA_SIGN_KEY); stale ones from the drone itself: its "
                  "clock restarted behind (docs/signing.md)", file=sys.stderr, flush=True)
        return None

    def _foreign_policy(self, sender: str, _name: str, f: dict[str, Any]) -> None:
        """An RL_POLICY for our aircraft heard on the bus (Ivy never hands us our own). Signed with
        this vehicle's key and newer than any we signed: another ground station has the key and
        flies this drone: stop (SecondGround). A forgery or a replay of ours changes nothing (the
        drone refuses both); unsigned, it cannot be told from a rogue's: one warning per sender."""
        if f.get("ac_id") != self.cfg.ac_id:
            return
        if self.signer is not None:
            frame = frame_of("RL_POLICY", f)
            payload, link_id, ts, got = signing.split(frame)
            if link_id == GROUND_SIGN_LINK and ts > self.signer.last and \
                    hmac.compare_digest(got, signing.mac(payload, self.signer.key, link_id, ts)):
                raise SecondGround(
                    f"another ground station sends RL_POLICY signed with this vehicle's key for aircraft "
                    f"{self.cfg.ac_id} on bus {self.link.bus} (seq {f['seq']}, episode {f['episode']}): two critics "
                    "would split the drone's flights; stop the other one (or give each vehicle its own key and "
                    "aircraft id), then start this one again (it resumes from its checkpoint)")
            return
        if sender not in self._unsigned_senders:
            self._unsigned_senders.add(sender)
            print(f"ground: an RL_POLICY for aircraft {self.cfg.ac_id} from another agent on the bus (seq "
                  f"{f['seq']}): another ground station or a rogue; unsigned, they cannot be told apart "
                  "(--sign-key)", file=sys.stderr, flush=True)

    def _check_alone(self) -> None:
        """At the start: a peer with this station's own Ivy name is another ground station for this
        aircraft (python -m harness ground names itself airflow_oa_ground_<ac_id>): refused."""
        twins = [p for p in self.link.peers() if p == self.link.agent_name]
        if twins:
            raise SecondGround(
                f"another ground station for aircraft {self.cfg.ac_id} is on bus {self.link.bus} (Ivy agent "
                f"{twins[0]!r}): two critics would split the drone's flights; stop it first, or fly another "
                "aircraft (--ac-id) or on another bus (--bus)")

    def _note(self, m) -> None:
        """Keep what the drone tells besides the answer awaited: announcements and its status."""
        _, name, f = m
        if name == "RL_EPISODE":
            self._pending_episode = f
        elif name == "RL_STEPS":
            self._steps.add(f)
        elif name == "RL_STATUS":
            self._check_config(f["config_hash"])
            self._follow_log_port(int(f.get("log_port", 0)))
            self._flags_seen |= int(f["flags"])
            same = self._status is not None and self._status[1]["phase"] == f["phase"] \
                and self._status[1]["episode"] == f["episode"]
            if not same:
                self._status = (time.monotonic(), f)

    def _follow_log_port(self, port: int) -> None:
        """RL_STATUS.log_port (not 0): the drone serves its logs on this FTP port now (a simulated
        drone restarted on another one): later fetches go there, on the host the ground was given."""
        if not port or not self.logs.startswith("ftp://"):
            return
        u = urlparse(self.logs)
        if u.port == port:
            return
        auth, _, hostport = u.netloc.rpartition("@")
        host = hostport.rsplit(":", 1)[0] if u.port is not None else hostport
        new = f"ftp://{auth + '@' if auth else ''}{host}:{port}{u.path or '/'}"
        print(f"ground: drone {self.cfg.ac_id} serves its logs on port {port} (RL_STATUS.log_port): "
              f"fetching from {new} instead of {self.logs}", file=sys.stderr, flush=True)
        self.logs = new

    def _check_config(self, drone_hash: int) -> None:
        """The drone's configuration hash must be the profile's (docs/config_hash.md)."""
        if (drone_hash == self.drone_hash) or (self.drone_hash is None and drone_hash in self.config_hashes):
            self.drone_hash = drone_hash      # and from then on the same module
            return
        prof = self.cfg.profile or f"--params {self.params.source}"
        raise ConfigMismatch(
            f"drone {self.cfg.ac_id} reports configuration hash {hash_text(drone_hash)} (RL_STATUS.config_hash) and "
            f"the ground's profile ({prof}) has {' or '.join(hash_text(h) for h in sorted(self.config_hashes))} "
            f"(as simulated or with the save as flown)"
            + ("" if self.drone_hash is None else f", and this drone reported {hash_text(self.drone_hash)} before")
            + f": the drone's module was compiled "
            f"from another profile or an airframe overrides a define; rebuild the module with `python -m codegen "
            f"generate {prof} --out DIR` from that profile, without overriding defines of aoa_config.h in "
            f"the airframe, or start the ground with the drone's profile (`python -m codegen config-hash "
            f"--params P [--set ...]` prints a profile's hash). "
            + ("No policy sent, nothing learned" if self.drone_hash is None else
               "Stopped: no further policy sent, nothing more learned"))

    def _await_status(self, seq: int) -> None:
        """Wait for the drone's first RL_STATUS (its configuration hash is checked by _note)."""
        t0, said = time.monotonic(), False
        while self.drone_hash is None:
            silent = time.monotonic() - t0
            if self.cfg.give_up_after is not None and silent >= self.cfg.give_up_after:
                raise GroundError(f"no RL_STATUS from drone {self.cfg.ac_id} within {self.cfg.give_up_after:g} s "
                                  f"(--give-up-after): is the drone on bus {self.link.bus}, RL_STATUS in its "
                                  "telemetry file?")
            if silent >= self.cfg.policy_timeout and not said:
                print(f"ground: no answer from drone {self.cfg.ac_id} (no RL_STATUS) for {self.cfg.policy_timeout:g} s; "
                      f"waiting for it before sending policy seq {seq} (its configuration hash is checked first)",
                      file=sys.stderr, flush=True)
                said = True
            m = self._receive(0.2)
            if m is not None:
                self._note(m)
        if said:
            print(f"ground: drone {self.cfg.ac_id} answers again", file=sys.stderr, flush=True)
        self._check_alone()   # the drone is heard: the bus's other peers have found us by now

    def _drone_waits_elsewhere(self, episode: int) -> bool:
        """RL_STATUS says, for resync_after seconds, that the drone waits for a policy and has
        not flown this episode: it restarted (or lost the policy)."""
        if self._status is None:
            return False
        since, st = self._status
        return (st["phase"] == Phase.WAIT_POLICY and st["episode"] != episode
                and time.monotonic() - since >= self.cfg.resync_after)

    def _announced(self, episode: int) -> dict[str, Any] | None:
        ann, self._pending_episode = self._pending_episode, None
        return ann if ann is not None and ann["episode"] == episode else None

    def _send_policy(self) -> str:
        """Until the drone takes the policy: "ok", "flown" (its RL_EPISODE came first) or "stale"."""
        seq, episode = self.policy["seq"], self.policy["episode"]
        if self.drone_hash is None:
            self._await_status(seq)
            if self._pending_episode is not None and self._pending_episode["episode"] == episode:
                return "flown"   # a restarted ground: the drone announces the episode it flew
        pol_dir = self.run_dir / "policies"
        self.durably(lambda: (pol_dir.mkdir(exist_ok=True), write_json(pol_dir / f"ep{episode}.json", self.policy)))
        wait, busy_since, heard, silent_said = self.cfg.retransmit, None, time.monotonic(), False
        while True:
            silent = time.monotonic() - heard          # since the drone last answered this policy
            if self.cfg.give_up_after is not None and silent >= self.cfg.give_up_after:
                raise GroundError(f"no RL_POLICY_ACK for seq {seq} within {self.cfg.give_up_after:g} s "
                                  f"(--give-up-after): is the drone (ac_id {self.cfg.ac_id}) on bus {self.link.bus}?")
            if silent >= self.cfg.policy_timeout:      # drone or link down: wait on, retry less often
                if not silent_said:
                    print(f"ground: no answer from drone {self.cfg.ac_id} to policy seq {seq} for "
                          f"{self.cfg.policy_timeout:g} s; retrying, at most every {self.cfg.busy_backoff:g} s",
                          file=sys.stderr, flush=True)
                    silent_said = True
                wait = min(wait * 2, self.cfg.busy_backoff)
            self.link.send("RL_POLICY", self.policy)
            end = time.monotonic() + wait
            while time.monotonic() < end:
                m = self._receive(max(end - time.monotonic(), 0.01))
                if m is None:
                    continue
                self._note(m)
                if self._pending_episode is not None and self._pending_episode["episode"] == episode:
                    return "flown"
                _, name, f = m
                if name != "RL_POLICY_ACK" or f["seq"] != seq:
                    continue
                heard = time.monotonic()
                if silent_said:
                    print(f"ground: drone {self.cfg.ac_id} answers again", file=sys.stderr, flush=True)
                    silent_said = False
                reason = ack_reason_name(f["reason"])
                if reason == "OK":
                    return "ok"
                if reason == "STALE_SEQUENCE":
                    return "stale"
                if reason != "BUSY":
                    raise GroundError(f"drone refused policy seq {seq}: {reason}")
                if busy_since is None:
                    busy_since = time.monotonic()
                    print(f"ground: drone {self.cfg.ac_id} is BUSY (not in the episodes block yet); "
                          "retrying with back-off", file=sys.stderr, flush=True)
                # a drone that answers is there: wait on, twice as long before each retransmission
                wait = min(wait * 2, self.cfg.busy_backoff)
                end = time.monotonic() + wait

    def _wait_episode(self, episode: int) -> dict[str, Any] | None:
        """RL_EPISODE of this episode, or None when the drone has to be sent the policy again."""
        ann = self._announced(episode)
        if ann is not None:
            return ann
        deadline = time.monotonic() + self.cfg.episode_timeout
        self._status = None
        while time.monotonic() < deadline:
            m = self._receive(0.2)
            if m is None:
                continue
            self._note(m)
            ann = self._announced(episode)
            if ann is not None:
                return ann
            if self._drone_waits_elsewhere(episode):
                log.warning("drone %d waits for a policy without having flown episode %d "
                            "(restarted?): sending it again", self.cfg.ac_id, episode)
                return None
        log.warning("no RL_EPISODE %d within %g s (drone or link down?): sending the policy again",
                    episode, self.cfg.episode_timeout)
        return None   # _send_policy waits the drone out (give_up_after) and tells a flown episode by STALE

    def _fetch(self, name: str) -> Path | str:
        """The log's local copy, or why there is none (the episode is then lost)."""
        for attempt in range(self.cfg.fetch_tries):
            try:
                return self.durably(lambda: fetch_log(self.logs, name, self.run_dir / "logs",
                                                      timeout=self.cfg.fetch_timeout,
                                                      max_bytes=max_log_bytes(self.params),
                                                      deadline=self.cfg.fetch_deadline))
            except LogRefused as exc:
                return f"log refused ({exc})"
            except LogMissing as exc:
                return f"no log on the drone ({exc})"
            except (OSError, EOFError, ftplib.Error) as exc:
                why = f"cannot fetch {name} from {self.logs}: {exc}"
                log.warning("%s (attempt %d of %d)", why, attempt + 1, self.cfg.fetch_tries)
                self._listen(min(0.5 * 2 ** attempt, 5.0))   # a restarted drone may announce another port
        return why

    def _collect_steps(self, episode: int) -> list[dict[str, Any]] | str:
        """--transport telemetry: every RL_STEPS part of this episode, or why not (the episode is then
        lost): the drone repeats its parts with each repeated RL_EPISODE, so a part missed comes again
        until fetch_deadline."""
        end = time.monotonic() + self.cfg.fetch_deadline
        while (parts := self._steps.of(episode)) is None:
            left = end - time.monotonic()
            if left <= 0:
                return (f"{self._steps.missing(episode)} of episode {episode} within {self.cfg.fetch_deadline:g} s "
                        "(--fetch-deadline)")
            m = self._receive(min(left, 0.2))
            if m is not None:
                self._note(m)
        pdir = self.run_dir / "steps"   # what it learned from (or refused), kept
        self.durably(lambda: (pdir.mkdir(exist_ok=True), write_json(pdir / f"ep{episode}.json", parts)))
        return parts

    def _listen(self, seconds: float) -> None:
        """Wait, keeping what the drone tells (its status: the log port; its announcements)."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            m = self._receive(min(left, 0.2))
            if m is not None:
                self._note(m)

    def step(self) -> dict[str, Any]:
        i = self.done
        episode = (i + 1) & 0xFFFF
        self._flags_seen = 0
        while True:
            how = self._send_policy()
            if how == "stale":  # the drone is past this policy (a rollback): learn what it flew
                ann = None
                break
            ann = self._wait_episode(episode)
            if ann is not None:
                break
        training = bool(self.learner.training(0, i))
        res: dict[str, Any] = {"episode": i, "training": training}
        telemetry = self.cfg.transport == "telemetry"
        if telemetry:
            got = self._collect_steps(episode)
        else:
            index = episode if ann is None else ann["log_index"]
            got = self._fetch(log_file_name(index)) if index != LOG_INDEX_NONE else \
                "the drone could not write its log (RL_EPISODE log_index 0, LOG_INDEX_NONE)"
        if isinstance(got, str):
            log.error("episode %d lost: %s — Q unchanged", i, got)
            res.update(outcome="LOST", reason=got, total_reward=None, log=None)
        else:
            name = f"RL_STEPS of episode {episode}" if telemetry else str(got)
            res["log"] = None if telemetry else str(got)
            try:
                ep = episode_of_parts(got, self.params, name) if telemetry else load_episode(got, self.params)
                check_announcement(ep, ann if ann is not None else
                                   {"episode": episode, "policy_seq": self.policy["seq"],
                                    "outcome": ep.trailer.outcome}, name)
                check_policy(ep, self.policy["policy"], name)
                # last: a refused log leaves its link's timestamp as it was (RL_STEPS: each part's own
                # downlink signature is checked as it arrives, by _receive)
                if self.log_verifier is not None and not telemetry:
                    check_signature(ep.trailer, self.log_verifier, str(got))
            except EpisodeLogError as exc:
                log.error("episode %d: %s — Q unchanged", i, exc)
                res.update(outcome="REJECTED", reason=str(exc), total_reward=None,
                           drone_flags=flag_names(self._flags_seen))
            else:
                if training:
                    changed = int(self.learner.learn(np.zeros(1, np.int64), Steps.from_lists(
                        [(ep.states, ep.actions, ep.rewards, ep.explore)]))[0])
                else:
                    changed = 0
                res.update(outcome=ep.outcome.name, total_reward=ep.total_reward, policy_changes=changed)
                self.history.append({"episode": i, "mean_q": float(self.critic.q.mean()), "changes": changed})
        if res.get("log"):   # what it learned from (or refused), kept compressed
            res["log"] = str(self.durably(lambda: compress_log(Path(res["log"]))))
        self.results.append(res)
        self.done += 1
        self.policy = self._build_policy(self.done)
        self._checkpoint()
        self._stop_if_rejected_in_a_row()
        return res

    def _stop_if_rejected_in_a_row(self) -> None:
        """max_rejected episodes rejected in a row: the drone cannot fly a learnable episode (its
        height refused by the sensor checks, its logs corrupt, ...): stop with the causes seen
        (checkpointed first, so a restart after the fix resumes)."""
        k = self.cfg.max_rejected
        run = self.results[-k:] if k > 0 else []
        if not k or len(run) < k or any(r["outcome"] != "REJECTED" for r in run):
            return
        causes: dict[str, int] = {}
        for r in run:
            why = re.sub(r"\d+", "N", r["reason"].split(": ", 1)[-1])   # without the file name, ticks as N
            causes[why] = causes.get(why, 0) + 1
        flags = sorted({f for r in run for f in r.get("drone_flags", [])})
        raise GroundError(
            f"{k} episodes in a row rejected (episodes {run[0]['episode']}..{run[-1]['episode']}), the session is "
            f"stopped: " + "; ".join(f"{n} x {why}" for why, n in causes.items())
            + (f"; the drone's sensor checks reported: {', '.join(flags)}" if flags else "")
            + " — fix the cause (docs/contracts.md \"Sensor checks\") and start the ground again (it resumes), "
            "or --max-rejected 0 to fly on regardless")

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
                "rejected": [r["episode"] for r in self.results if r["outcome"] == "REJECTED"],
                "lost": [r["episode"] for r in self.results if r["outcome"] == "LOST"],
                "refused_messages": dict(self.sign_refused),
                "greedy_policy": [int(x) for x in self.learner.greedy_codes(np.zeros(1, np.int64))[0]]}


def _policy_ts(policy: dict[str, Any]) -> int:
    """The signing timestamp of RL_POLICY fields (0: unsigned)."""
    return int(policy.get("sign_ts_lo", 0)) | int(policy.get("sign_ts_hi", 0)) << 32


#: RL_STATUS.flags in words (codegen.protocol.StatusFlag)
FLAG_WORDS = {StatusFlag.K_OVER_M_DEFAULT: "the profile's k/m kept (Eq 10 refused)",
              StatusFlag.HEIGHT_REJECTED: "height rejected (range or rate)",
              StatusFlag.HEIGHT_FROZEN: "height frozen",
              StatusFlag.HEIGHT_INCONSISTENT: "height inconsistent with the accelerometer or the thrust-force "
                                              "balance (drift, bias)"}


def flag_names(flags: int) -> list[str]:
    return [w for f, w in FLAG_WORDS.items() if flags & int(f)]


def main(argv: list[str] | None = None) -> int:
    """Entry point; bad input prints one line and returns 2."""
    from codegen.schema import run_command
    return run_command(_main, argv)


def log_source(text: str) -> str:
    """argparse type of --ftp: ftp://HOST:PORT/DIR (port 1..65535) or a folder (not a file)."""
    import argparse

    from codegen.schema import UsageError, integer, output_folder
    if text.startswith("ftp://"):
        u = urlparse(text)
        port = u.netloc.rpartition(":")[2] if ":" in u.netloc else "21"
        try:
            integer(1, 65535)(port)
            u.port  # noqa: B018 -- what the fetch will read: raises on 'HOST:1:2'
        except (argparse.ArgumentTypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{text[:60]!r} has no valid port; write ftp://HOST:PORT/DIR "
                                             "with PORT a whole number 1..65535") from None
        return text
    try:
        output_folder(text, "--ftp")
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--ftp ")) from None
    return text


def _main(argv: list[str] | None) -> int:
    import argparse
    import json

    from codegen.schema import (AC_ID, CommandParser, add_profile_arguments, add_seed_argument, integer, number,
                                output_folder, profile_from_args)
    from harness.ivylink import DEFAULT_BUS, bus_option

    ap = CommandParser(prog="python -m harness ground", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bus", type=bus_option, default=DEFAULT_BUS, help=f"Ivy bus (default {DEFAULT_BUS})")
    ap.add_argument("--ac-id", type=AC_ID, default=1, help="aircraft id 1..255 (default 1)")
    ap.add_argument("--ftp", type=log_source, default=None,
                    help="where the logs are: ftp://HOST:PORT/DIR or a folder (required with --transport ftp)")
    ap.add_argument("--transport", choices=("ftp", "telemetry"), default="ftp",
                    help="ftp: learn from each episode's log fetched from --ftp; telemetry: from the RL_STEPS "
                         "downlink alone (a board without a file system; docs/wire.md)")
    ap.add_argument("--run-dir", default="runs/ground", help="checkpoint, fetched logs, results")
    add_profile_arguments(ap)
    ap.add_argument("--train", type=integer(0, 10**5), default=50, help="training episodes (default 50)")
    ap.add_argument("--eval", type=integer(0, 10**5), default=20, help="greedy evaluation episodes (default 20)")
    add_seed_argument(ap, "seed of the exploration stream")
    ap.add_argument("--episode-timeout", type=number(1, 86400), default=300.0,
                    help="seconds (1..86400) to wait for an episode before sending its policy again (default 300)")
    ap.add_argument("--policy-timeout", type=number(0.1, 86400), default=30.0,
                    help="seconds (0.1..86400) without an answer to a policy before saying so and retrying less "
                         "often, at most every --max-backoff s (default 30)")
    ap.add_argument("--give-up-after", type=number(1, 10**7), default=None,
                    help="seconds without an answer to a policy after which the ground stops, exit 1 "
                         "(default: never; drone restarts and link outages are waited out)")
    ap.add_argument("--retransmit", type=number(0.05, 60), default=0.5,
                    help="seconds (0.05..60) between RL_POLICY retransmissions until its answer (default 0.5)")
    ap.add_argument("--max-backoff", type=number(0.05, 3600), default=8.0,
                    help="seconds (0.05..3600): the longest wait between retransmissions while the drone answers "
                         "BUSY or is silent, the wait doubling from --retransmit (default 8)")
    ap.add_argument("--resync-after", type=number(0.1, 3600), default=2.0,
                    help="seconds (0.1..3600) of RL_STATUS 'waiting for a policy' for another episode before "
                         "the policy is sent again (a restarted drone; default 2)")
    ap.add_argument("--fetch-tries", type=integer(1, 1000), default=5,
                    help="attempts (1..1000) to fetch a log over a failing link, waiting 0.5, 1, 2, 4, 5, 5, ... s "
                         "between them, before the episode is LOST (default 5)")
    ap.add_argument("--fetch-deadline", type=number(1, 86400), default=30.0,
                    help="seconds (1..86400) one log download may take; longer: refused, the episode LOST; "
                         "--transport telemetry: the wait for all of an episode's RL_STEPS parts (default 30)")
    ap.add_argument("--fetch-timeout", type=number(0.1, 3600), default=10.0,
                    help="seconds (0.1..3600) the FTP connection waits for each answer or block before the attempt "
                         "fails (default 10)")
    ap.add_argument("--disk-retry", type=number(0.1, 3600), default=5.0,
                    help="seconds (0.1..3600) between retries of a write refused by a full or read-only disk "
                         "(default 5)")
    ap.add_argument("--rollback", action="store_true",
                    help="resume from the previous checkpoint (ground_checkpoint.prev.json): the latest is corrupt")
    ap.add_argument("--max-rejected", type=integer(0, 10**5), default=10,
                    help="stop (exit 1, naming the causes) after this many episodes rejected in a row, e.g. every "
                         "episode aborted by the drone's sensor checks (default 10; 0: never stop)")
    ap.add_argument("--sign-key", metavar="FILE", default=None,
                    help="the vehicle's signing key file (docs/signing.md): RL_POLICY is signed with it")
    args = ap.parse_args(argv)
    if args.transport == "ftp" and args.ftp is None:
        from codegen.schema import UsageError
        raise UsageError("--ftp is required with --transport ftp: give ftp://HOST:PORT/DIR or a folder, or "
                         "--transport telemetry to learn from the RL_STEPS downlink")
    try:
        sign_key = signing.read_key(args.sign_key) if args.sign_key is not None else None
    except signing.KeyFileError as exc:
        from codegen.schema import UsageError
        raise UsageError(str(exc)) from None
    from harness.batch.agents import check_session_length
    check_session_length(args.train, args.eval)
    output_folder(args.run_dir, "--run-dir")   # before the station joins the bus
    logging.basicConfig(level=logging.WARNING, format="ground: %(message)s")
    params = profile_from_args(args)
    cfg = GroundConfig(ac_id=args.ac_id, n_train=args.train, n_eval=args.eval, seed=args.seed,
                       episode_timeout=args.episode_timeout, policy_timeout=args.policy_timeout,
                       give_up_after=args.give_up_after, rollback=args.rollback, max_rejected=args.max_rejected,
                       retransmit=args.retransmit, busy_backoff=args.max_backoff, resync_after=args.resync_after,
                       fetch_tries=args.fetch_tries, fetch_deadline=args.fetch_deadline, disk_retry=args.disk_retry,
                       fetch_timeout=args.fetch_timeout, transport=args.transport,
                       profile=" ".join([f"--params {args.params}"] + [f"--set {c}" for c in args.set_]))
    with IvyLink(f"airflow_oa_ground_{args.ac_id}", args.bus) as link:
        try:
            station = GroundStation(link, args.ftp or "", Path(args.run_dir), params, cfg, sign_key=sign_key)
        except GroundError as exc:  # a corrupt checkpoint, nothing to roll back to
            print(f"error: {exc}", file=sys.stderr)
            return 2
        if sign_key is None:
            signing.warn_unsigned("ground")
        try:
            station.run(progress=lambda r: print(json.dumps(r), flush=True))
            station.durably(lambda: write_json(Path(args.run_dir) / "ground_summary.json", station.summary()))
        except (ConfigMismatch, SecondGround) as exc:   # the wrong drone or a second ground: not a link fault
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except GroundError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
    return 0
