"""A simulated drone: `python -m harness drone`.

One vehicle of the simulator flown by the generated C module (harness.module,
the same core that runs on the Bebop), ticked by the engine (sim.engine, one
vehicle): `--chain paper` (its paper world: sim.cplant, the state signal Eq 18
at the true height plus the paper's noise, injected; HOVER holds the module's
set-point, the vehicle flies back) or `--chain full` (harness.fullchain: the
true vehicle, its IMU, rotor and motion-capture signals, the module's own
estimator after its Eq 10 hover), talking to the
ground station over a real Ivy bus with Paparazzi's conventions, and serving
its episode logs over FTP on loopback as a Bebop does.

- An RL_POLICY from the bus is applied only through the C uplink parser
  (encoded as Paparazzi's link agent would hand it over: the pprzlink
  payload), and answered with RL_POLICY_ACK (reason 0, or why it was refused).
  As the C glue does: a line for another aircraft gets no answer; until the
  flight plan reaches the episodes block (`episodes_after` seconds after
  start) every policy is answered BUSY. A line that does not even decode
  (harness.codec's strict reading) is answered MALFORMED (BAD_FLOAT for a
  NaN/inf) when it names our aircraft, in the Ivy thread: no line stops the drone.
- The module waits, hovering at the start point, for a valid policy before
  each episode; after `policy_timeout` seconds it says so (stderr and
  RL_STATUS) and keeps hovering.
- At each episode's end the log (the C logger's CSV, the episode's ticks, then
  its trailer: harness.episode_log) is written atomically to
  `<flash>/ep<N>.csv`, then RL_EPISODE announces it. A log that cannot be
  written is announced with log_index LOG_INDEX_NONE (0) and any older file of that
  name removed, so the ground records the episode as lost.
  While waiting for the next policy the last RL_EPISODE is repeated every
  second, so a ground station that restarted learns about it.
- `--transport telemetry` (a board without a file system): no log file and no FTP server;
  at each episode's end its decision steps go down in RL_STEPS parts (harness.telemetry_steps),
  then RL_EPISODE (log_index 0); the parts are repeated with each repeated RL_EPISODE, so a
  part the ground missed comes again.
- `numeric` "fixed": the integer-only core (docs/fixed_point.md) as an STM32 board flies it; its
  Q-format values go out as the floats the glue sends (RL_EPISODE, RL_STATUS, RL_STEPS' reward).
- `realtime` paces the simulation at 512 Hz wall clock.
"""
from __future__ import annotations

import logging
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np

from codegen.messages import ACK_REASONS, DOWNLINK_SIGN_LINK, LOG_SIGN_LINK
from codegen.protocol import LOG_INDEX_NONE, Phase, log_file_name
from codegen.schema import as_flown
from harness.codec import CodecError, encode_payload, policy_addressee
from harness.episode_log import REQUIRED, TRAILER_TAG, EpisodeLogError, episode_steps, sign_trailer, trailer_line
from harness.fullchain import ChainFlight
from harness.ivylink import IvyLink
from harness.module import Core
from harness.signed_fields import sign_fields
from harness.signing import KeyFileError, Signer, read_key, warn_unsigned
from harness.telemetry_steps import step_parts
from sim.cplant import CVerticalPlant
from sim.engine import Engine
from sim.noise import StateNoise
from sim.rng import agent_seed

log = logging.getLogger("airflow_oa.drone")

EPISODE_PHASES = (Phase.DESCEND, Phase.ACTIVE, Phase.HOVERING, Phase.SAVING)
BLOCK = 64  # ticks simulated between two looks at the bus
TRANSPORTS = ("ftp", "telemetry")   # how the episodes reach the ground: logs over FTP, or RL_STEPS


class FtpServer:
    """A read-only anonymous FTP server on loopback (pyftpdlib) serving the flash folder."""

    def __init__(self, root: Path, port: int = 0):
        from pyftpdlib.authorizers import DummyAuthorizer
        from pyftpdlib.handlers import FTPHandler
        from pyftpdlib.servers import FTPServer

        logging.getLogger("pyftpdlib").setLevel(logging.WARNING)
        auth = DummyAuthorizer()
        auth.add_anonymous(str(root), perm="elr")
        handler = type("AoaFtpHandler", (FTPHandler,), {"authorizer": auth, "banner": "airflow-oa drone"})
        # our own listening socket: a taken port fails here, cleanly; pyftpdlib's own bind failure
        # left a half-made server whose later close() hit a reused file descriptor (EBADF)
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind(("127.0.0.1", port))
            sock.listen(5)
        except OSError:
            sock.close()
            raise
        self.server = FTPServer(sock, handler)
        self.port = self.server.socket.getsockname()[1]
        self.url = f"ftp://127.0.0.1:{self.port}/"
        self._thread = threading.Thread(target=self.server.serve_forever, kwargs={"timeout": 0.2},
                                        daemon=True)

    def start(self) -> "FtpServer":
        self._thread.start()
        return self

    def close(self) -> None:
        self.server.close_all()


PORT_FILE = ".ftp_port"  # in the flash folder: the FTP port chosen, kept for the next start


def serve_logs(flash: Path, port: int = 0) -> FtpServer:
    """The flash folder's FTP server on `port`; port 0: the port of the last start if it is free (kept
    in <flash>/.ftp_port), else a free one, so a restarted drone serves where the ground looks.
    The port is announced in RL_STATUS.log_port either way."""
    flash.mkdir(parents=True, exist_ok=True)
    kept = flash / PORT_FILE
    if port == 0 and kept.is_file():
        try:
            return _serving(flash, int(kept.read_text().strip()), kept)
        except (OSError, ValueError) as exc:
            log.warning("the FTP port of the last start is not available (%s): taking a free one", exc)
    return _serving(flash, port, kept)


def _serving(flash: Path, port: int, kept: Path) -> FtpServer:
    ftp = FtpServer(flash, port)
    try:
        kept.write_text(f"{ftp.port}\n")
    except OSError as exc:
        log.warning("could not keep the FTP port in %s: %s", kept, exc)
    return ftp.start()


class Drone:
    def __init__(self, params, link: IvyLink, flash: Path, ac_id: int = 1, seed: int = 1,
                 noise_seed: int = 1, realtime: bool = False, policy_timeout: float = 60.0,
                 episodes_after: float = 0.0, chain: str = "paper", truth=None, sign_key: bytes | None = None,
                 log_port: int = 0, keep_logs: int | None = None, transport: str = "ftp", numeric: str = "float"):
        from sim.extension import NUMERIC_DEFINES
        if numeric not in NUMERIC_DEFINES:
            raise ValueError(f"numeric {numeric!r}: use {' or '.join(NUMERIC_DEFINES)}")
        self.numeric, defines = numeric, NUMERIC_DEFINES[numeric]
        if chain == "full":   # the save the vehicle flies (flight.save_as_flown), as the Bebop's module
            params = as_flown(params)
        self.params, self.link, self.ac_id = params, link, int(ac_id)
        if transport not in TRANSPORTS:
            raise ValueError(f"transport {transport!r}: use {' or '.join(TRANSPORTS)}")
        # "telemetry": no file system; each episode's steps go down in RL_STEPS (harness.telemetry_steps)
        self.transport = transport
        self._last_steps: list[dict] = []   # RL_STEPS parts of the last episode, repeated with RL_EPISODE
        self.keep_logs = keep_logs      # acknowledged logs kept on the flash (None: all)
        self.log_port = int(log_port)  # announced in RL_STATUS: the ground follows it (0: its own --ftp)
        self.sign_key = sign_key  # RL_POLICY must be signed with it (docs/signing.md); None: unsigned
        # with the key the downlink and every log trailer are signed too, each on its own link id
        self.down_signer = Signer(sign_key, DOWNLINK_SIGN_LINK) if sign_key is not None else None
        self.log_signer = Signer(sign_key, LOG_SIGN_LINK) if sign_key is not None else None
        self._send_lock = threading.Lock()  # signed and sent in one order (timestamps increase on the bus)
        self.flash = Path(flash)
        self.flash.mkdir(parents=True, exist_ok=True)
        self.realtime, self.policy_timeout = realtime, policy_timeout
        self.flight: ChainFlight | None = None
        # the on-board stream of agent 0 under master seed `seed`, as the batch trainer seeds it
        # (docs/actor.md: agent_seed; a raw small seed starts xorshift32 at a few set bits)
        core_seed = np.array([agent_seed(seed, 0)], np.uint32)
        if chain == "full":  # the true vehicle and its sensors; the module estimates the state itself
            task = params.task.obstacle   # a ceiling or wall task: its world and glue (the engine's C loop)
            self.flight = ChainFlight(1, params, truth, seed=noise_seed, core_seeds=core_seed,
                                      log=self.transport == "ftp", ac_id=ac_id, defines=defines,
                                      **({} if task == "ground" else {"world": task}))
            self.core, self.engine = self.flight.core, self.flight.engine
        elif chain == "paper":
            self.core = Core(1, params, seeds=core_seed, ac_id=ac_id, inject=True, log=self.transport == "ftp",
                             defines=defines)
            self.plant = CVerticalPlant(1, params, ext=(self.core.ffi, self.core.lib))
            self.engine = Engine(self.core, "paper", plant=self.plant)
            self.engine.hover_z = True     # the vehicle flies back to the start point and holds it
            self.noise = StateNoise(1, params, noise_seed, chunk=1)
            self._nz = self.engine.set_noise(self.noise.coeffs, self.noise.mean, self.noise.sigma,
                                             params.episode.start_height)
            self._noise_episode(0)
        else:
            raise ValueError(f"chain {chain!r}: use 'paper' or 'full'")
        self.header = self.core.header()
        # the RL_POLICY verifier (docs/signing.md): its n_* counters last the whole flight
        self.sign_verifier = self.core.set_sign_key(0, sign_key) if sign_key is not None else None
        self._rows: list[str] = []
        self._ep_start: int | None = None
        self.last_episode: dict | None = None
        self.episodes_flown = 0
        self._episodes_from = time.monotonic() + episodes_after
        self._refused = 0
        self._lock = threading.Lock()
        link.subscribe("RL_POLICY", "ground_dl", self._on_policy, on_reject=self._on_rejected)
        self._stop = threading.Event()

    # -- uplink (Ivy thread) ---------------------------------------------------
    def _on_policy(self, _sender: str, _name: str, fields: dict) -> None:
        if fields["ac_id"] != self.ac_id:
            return  # for another aircraft: not ours to answer (the glue's rule)
        if time.monotonic() < self._episodes_from:
            self._nack(fields["seq"], "BUSY")  # the flight plan is not in the episodes block yet
            return
        try:
            payload = encode_payload("RL_POLICY", fields, sender=0, receiver=self.ac_id)
        except CodecError as exc:
            self._on_rejected("", exc, fields["seq"])
            return
        with self._lock:
            self.core.uplink(0, payload)
            ack = self.core.ack(0)
        if ack is not None:
            self._send("RL_POLICY_ACK", ack)

    def _on_rejected(self, line: str, exc: CodecError, seq: int | None = None) -> None:
        """A line that does not decode never reaches the C parser: counted, and answered
        with its reason when it names our aircraft (silence otherwise, as the glue)."""
        if seq is None:
            ac_id, seq = policy_addressee(line)
            if ac_id != self.ac_id:
                return
        self._refused += 1
        if self._refused <= 10 or self._refused % 1000 == 0:  # a flood must not flood the log too
            log.warning("malformed RL_POLICY refused (%d so far): %s", self._refused, exc)
        with self._lock:
            self.core.lib.aoa_uplink_count_reject(self.core.instance(0))
        self._nack(seq, exc.reason)

    def _nack(self, seq: int, reason: str) -> None:
        if self.sign_key is not None:  # the answer to a message no one has authenticated: none
            return
        self._send("RL_POLICY_ACK", {"seq": seq, "reason": ACK_REASONS.index(reason)})

    def _send(self, name: str, fields: dict) -> None:
        """A downlink message, signed with the vehicle's key if there is one (docs/signing.md)."""
        with self._send_lock:
            if self.down_signer is not None:
                fields = sign_fields(name, fields, self.down_signer)
            self.link.send(name, fields, ac_id=self.ac_id)

    # -- simulation --------------------------------------------------------------
    def _noise_episode(self, k: int) -> None:
        """Paper mode: the noise stream of episode k (0-based; sim.noise's contract), drawn by the engine."""
        self._gen = self.noise.start(np.array([0]), np.array([k]))[0]
        self.engine.set_stream(0, self._gen)
        self._nz[0] = self.noise.zi[0]

    def _collect_log(self) -> None:
        text = self.core.drain(0)
        if text:
            self._rows.extend(text.splitlines())

    def _episode_ended(self, summary: dict) -> None:
        """Write ep<N>.csv (the episode's rows and its trailer) atomically, then announce it."""
        if self.transport == "telemetry":   # no file: the core's steps go down, then the announcement
            self._last_steps = self._step_parts(summary)
            self._announce(dict(summary, log_index=LOG_INDEX_NONE))
            return
        self._collect_log()
        tag = f"{TRAILER_TAG.decode()}{summary['episode']},"
        at = next((k for k, r in enumerate(self._rows) if r.startswith(tag)), None)
        if at is not None:  # the C logger's trailer: its rows are the ones of this episode before it
            col = self.header.split(",").index("episode")
            mine = [r for r in self._rows[:at] if r[:1].isdigit() and int(r.split(",")[col]) == summary["episode"]]
            trailer, self._rows = self._rows[at] + "\n", self._rows[at + 1:]
        else:  # a C logger without trailers: the episode's ticks, and the trailer written here
            t0, t1 = self._ep_start, int(self.core.out["tick"][0]) - 1
            mine = [r for r in self._rows if r[:1].isdigit() and t0 <= int(r.split(",", 1)[0]) <= t1]
            self._rows = [r for r in self._rows if r[:1].isdigit() and int(r.split(",", 1)[0]) > t1]
            trailer = None
        body = "".join(r + "\n" for r in mine)
        if trailer is None:
            trailer = trailer_line(summary["episode"], summary["policy_seq"], body.encode("ascii"),
                                   summary["outcome"], self._total_reward(mine))
        if self.log_signer is not None:
            trailer = sign_trailer(trailer, body.encode("ascii"), self.log_signer)
        name = log_file_name(summary["log_index"]) if summary["log_index"] != LOG_INDEX_NONE else None
        if name is None or not self._write_log(name, self.header + body + trailer):
            summary = dict(summary, log_index=LOG_INDEX_NONE)
        self._announce(summary)

    def _announce(self, summary: dict) -> None:
        """RL_EPISODE, after the episode's RL_STEPS parts (--transport telemetry)."""
        for part in self._last_steps:
            self._send("RL_STEPS", part)
        self.last_episode = summary
        self.episodes_flown += 1
        self._send("RL_EPISODE", summary)

    def _step_parts(self, summary: dict) -> list[dict]:
        """RL_STEPS parts of the episode (docs/wire.md): the core's kept decisions, packed by the C
        aoa_steps_pack with its CRC, and its Eq 19/20 total; none when the core kept too few."""
        got = self.core.steps(0, summary["ticks"] + 1)
        if got is None:
            log.error("episode %d: more decisions than the core keeps (AOA_STEPS_MAX): no RL_STEPS sent",
                      summary["episode"])
            return []
        packed, crc = got
        reward = float(self.core.lib.aoa_reward_to_float(self.core.c_cores[0].ep_reward))
        try:
            return step_parts(summary["episode"], summary["policy_seq"], summary["outcome"], reward, packed, crc)
        except ValueError as exc:   # more parts than RL_STEPS can number: the ground records it lost
            log.error("episode %d: %s; no RL_STEPS sent", summary["episode"], exc)
            return []

    def _as_sent(self, rec: dict | None) -> dict | None:
        """An RL_EPISODE or RL_STATUS record of the core as the glue sends it: the fixed core's
        Q-format fields (aoa_real, the reward, k/m) as floats (airflow_oa.c's conversions)."""
        if rec is None or self.numeric == "float":
            return rec
        from codegen.fixedpoint import formats, to_float
        lib, q = self.core.lib, formats(self.params)
        out = dict(rec)
        for k in ("z_end", "f_ext_z"):
            if k in out:
                out[k] = float(lib.aoa_real_to_float(out[k]))
        if "reward" in out:
            out["reward"] = float(lib.aoa_reward_to_float(out["reward"]))
        if "k_over_m" in out:
            out["k_over_m"] = to_float(int(out["k_over_m"]), q["k_over_m"])
        return out

    def _total_reward(self, rows: list[str]) -> float:
        """Eq 19/20 summed over the episode, as the critic computes it (NaN if it cannot)."""
        names = self.header.strip().split(",")
        at = [names.index(c) for c in REQUIRED]
        table = np.array([[float(x) for x in r.split(",")] for r in rows]).reshape(-1, len(names))
        try:
            return episode_steps({c: table[:, k] for c, k in zip(REQUIRED, at)}, self.params, "log").total_reward
        except EpisodeLogError:
            return float("nan")

    def _write_log(self, name: str, text: str) -> bool:
        """Atomically (temporary file, then rename); a full flash is counted, never fatal.
        On failure no file of that name is left, so no older log can stand for this episode."""
        tmp = self.flash / (name + ".tmp")
        try:
            tmp.write_text(text)
            tmp.replace(self.flash / name)
            return True
        except OSError as exc:
            log.error("could not write %s: %s", name, exc)
            self.core.lib.aoa_log_write_error(self.core.instance(0))
            for p in (tmp, self.flash / name):
                try:
                    p.unlink(missing_ok=True)
                except OSError as exc2:
                    log.error("could not remove %s: %s", p, exc2)
            return False

    def _prune_logs(self, episode: int) -> None:
        """Retention (docs/ground.md): the policy for `episode` acknowledges every log before it (the
        ground sends it only once it has fetched and learned the last one); of those the newest
        keep_logs stay on the flash, older ep<N>.csv are removed (keep_logs None: all kept)."""
        if self.keep_logs is None:
            return
        for p in self.flash.glob("ep*.csv"):
            n = p.stem[2:]
            if n.isdigit() and int(n) < episode - self.keep_logs:
                try:
                    p.unlink()
                except OSError as exc:
                    log.warning("could not remove %s: %s", p, exc)

    def run(self, max_episodes: int | None = None) -> None:
        period = 1.0 / self.params.episode.freq
        last_status = last_ann = time.monotonic()
        waiting_since: float | None = None
        warned = False
        t_wall = time.monotonic()
        while not self._stop.is_set():
            with self._lock:
                phase = int(self.core.out["phase"][0])
                waiting = phase == Phase.WAIT_POLICY and not self.core.out["has_pending"][0]
                if not waiting or self.realtime:
                    for _ in range(BLOCK):
                        before = int(self.core.out["phase"][0])
                        if before == Phase.WAIT_POLICY and self.core.out["has_pending"][0]:
                            episode = self.core.policy(0, pending=True)["episode"]
                            if self.flight is None:  # paper mode: the episode's own noise stream
                                # (0-based episode index, as in batch: RL_POLICY episodes count from 1)
                                self._noise_episode(episode - 1)
                            self._prune_logs(episode)
                            self._ep_start = int(self.core.out["tick"][0])
                        self.engine.run(1)
                        summary = self._as_sent(self.core.episode(0))
                        if summary is not None and self._ep_start is not None:
                            self._episode_ended(summary)
                        if int(self.core.out["phase"][0]) == Phase.WAIT_POLICY and not self.core.out["has_pending"][0]:
                            break
                    self._collect_log()  # every block: the C ring buffer must not overflow
                    if self._ep_start is None:
                        self._rows.clear()
            now = time.monotonic()
            if self.realtime:
                t_wall += BLOCK * period
                time.sleep(max(t_wall - now, 0.0))
            if waiting:
                waiting_since = waiting_since or now
                if not self.realtime:
                    time.sleep(0.002)
                if self.last_episode is not None and now - last_ann >= 1.0:
                    for part in self._last_steps:   # a part the ground missed comes again
                        self._send("RL_STEPS", part)
                    self._send("RL_EPISODE", self.last_episode)
                    last_ann = now
                if now - waiting_since > self.policy_timeout and not warned:
                    print(f"drone {self.ac_id}: no valid RL_POLICY for {self.policy_timeout:.0f} s; "
                          "hovering at the start point", file=sys.stderr)
                    warned = True
            else:
                waiting_since, warned = None, False
            if now - last_status >= 0.5:
                with self._lock:
                    st = self._as_sent(self.core.status(0))
                self._send("RL_STATUS", {**st, "log_port": self.log_port})
                last_status = now
            if max_episodes is not None and self.episodes_flown >= max_episodes:
                break

    def stop(self) -> None:
        self._stop.set()


def main(argv: list[str] | None = None) -> int:
    """Entry point; bad input prints one line and returns 2."""
    from codegen.schema import run_command
    return run_command(_main, argv)


def loopback_ftp(text: str) -> str:
    """argparse type of --ftp: 'none' or ftp://127.0.0.1:PORT/ (the simulated drone serves on loopback only)."""
    import argparse
    from urllib.parse import urlparse

    from codegen.schema import integer
    if text == "none":
        return text
    u = urlparse(text)
    port = u.netloc.rpartition(":")[2] if ":" in u.netloc else "0"
    try:
        integer(0, 65535)(port)
        u.port  # noqa: B018 -- what FtpServer will read: raises on 'HOST:1:2'
    except (argparse.ArgumentTypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text[:60]!r} has no valid port; write ftp://127.0.0.1:PORT/ "
                                         "with PORT a whole number 0..65535 (0: a free one)") from None
    if u.scheme != "ftp" or u.hostname not in ("127.0.0.1", "localhost"):
        raise argparse.ArgumentTypeError(f"{text!r}: the simulated drone serves FTP on loopback only "
                                         "(write ftp://127.0.0.1:PORT/ or none)")
    return text


def _main(argv: list[str] | None) -> int:
    import argparse
    import signal

    from codegen.schema import (AC_ID, COUNT, MAX_SEED, CommandParser, add_profile_arguments, add_seed_argument,
                                integer, load_truth, number, output_folder, profile_from_args)
    from harness.ivylink import DEFAULT_BUS, bus_option

    ap = CommandParser(prog="python -m harness drone", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bus", type=bus_option, default=DEFAULT_BUS, help=f"Ivy bus (default {DEFAULT_BUS})")
    ap.add_argument("--ac-id", type=AC_ID, default=1, help="aircraft id 1..255 (default 1)")
    ap.add_argument("--ftp", type=loopback_ftp, default="ftp://127.0.0.1:0/",
                    help="FTP address to serve the logs on (port 0: a free one), or 'none'")
    ap.add_argument("--flash", default="runs/drone_flash", help="folder for the episode logs")
    ap.add_argument("--transport", choices=TRANSPORTS, default="ftp",
                    help="ftp: write ep<N>.csv and serve it over FTP (a Bebop); telemetry: a board without a "
                         "file system: no log, no FTP, each episode's decision steps sent in RL_STEPS (docs/wire.md)")
    ap.add_argument("--numeric", choices=("float", "fixed"), default="float",
                    help="the core's numeric variant: float (the Bebop's) or fixed (the integer-only core of the "
                         "STM32 boards, docs/fixed_point.md)")
    add_profile_arguments(ap)
    add_seed_argument(ap, "seed of the on-board random stream")
    ap.add_argument("--noise-seed", type=integer(0, MAX_SEED), default=None,
                    help="seed of the simulated state (paper) or sensor (full) noise (default: --seed)")
    ap.add_argument("--chain", choices=("paper", "full"), default="paper",
                    help="paper: Eq 18 plus the paper's noise injected; full: the true vehicle, its IMU, rotors "
                         "and motion capture, the module's own estimator (docs/fullchain.md)")
    ap.add_argument("--truth", default=None, help="true vehicle of --chain full (default <params>_truth)")
    ap.add_argument("--realtime", action="store_true", help="pace the simulation at 512 Hz wall clock")
    ap.add_argument("--policy-timeout", type=number(0.1, 86400), default=60.0,
                    help="seconds (0.1..86400) without a valid policy before reporting it (keeps hovering)")
    ap.add_argument("--episodes", type=COUNT, default=None, help="stop after this many episodes")
    ap.add_argument("--episodes-after", type=number(0, 86400), default=0.0,
                    help="seconds until the flight plan reaches the episodes block (policies answered BUSY)")
    ap.add_argument("--ready-file", default=None, help="write the FTP URL here once serving")
    ap.add_argument("--keep-logs", type=integer(0, 10**6), default=100,
                    help="episode logs kept on the flash once acknowledged (the next episode's policy came): "
                         "the newest N, older ones removed (default 100; 0: keep all)")
    ap.add_argument("--sign-key", metavar="FILE", default=None,
                    help="the vehicle's signing key file (docs/signing.md): an RL_POLICY not signed with it is "
                         "counted and ignored")
    args = ap.parse_args(argv)
    try:
        sign_key = read_key(args.sign_key) if args.sign_key is not None else None
    except KeyFileError as exc:
        from codegen.schema import UsageError
        raise UsageError(str(exc)) from None
    # everything a bad input can break is checked before anything is written or joins the bus
    flash = output_folder(args.flash, "--flash")
    if args.ready_file:
        output_folder(Path(args.ready_file).parent, "--ready-file")
    logging.basicConfig(level=logging.WARNING, format="drone: %(message)s")
    params = profile_from_args(args)
    from sim.task_world import check_chain
    check_chain(params, args.chain, loop="c", numeric=args.numeric)   # the drone flies the engine's C loop
    if args.noise_seed is None:
        args.noise_seed = args.seed
    truth = load_truth(args.params, args.truth) if args.chain == "full" else None
    from urllib.parse import urlparse
    flash.mkdir(parents=True, exist_ok=True)
    serving = args.ftp != "none" and args.transport == "ftp"
    ftp = serve_logs(flash, urlparse(args.ftp).port or 0) if serving else None
    link = IvyLink(f"airflow_oa_drone_{args.ac_id}", args.bus).start()
    drone = Drone(params, link, flash, args.ac_id, args.seed, args.noise_seed, args.realtime,
                  args.policy_timeout, args.episodes_after, chain=args.chain, truth=truth, sign_key=sign_key,
                  log_port=ftp.port if ftp else 0, keep_logs=args.keep_logs or None, transport=args.transport,
                  numeric=args.numeric)
    signal.signal(signal.SIGTERM, lambda *_: drone.stop())
    signal.signal(signal.SIGINT, lambda *_: drone.stop())
    if args.ready_file:
        Path(args.ready_file).write_text((ftp.url if ftp else str(flash.resolve())) + "\n")
    if sign_key is None:
        warn_unsigned(f"drone {args.ac_id}")
    try:
        drone.run(args.episodes)
    finally:
        link.close()
        if ftp:
            ftp.close()
    return 0
