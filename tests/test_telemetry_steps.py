"""Learning without FTP (issue 19): RL_STEPS carries an episode's decision steps; the ground learns
from them alone and gets the Q it gets from the CSV logs of the same episodes.

The logs compared against are the C logger's, read by harness.episode_log's own row parser; the
sessions are real processes on a real Ivy bus (harness.bus_session)."""
import gzip
import re
import struct
import threading
import zlib
from pathlib import Path

import numpy as np
import pytest

from codegen.messages import HEADER_BYTES, MAX_PAYLOAD, PPRZLINK_FREE_IDS, STEP_FORMAT, STEPS_PER_PART, message
from codegen.protocol import Outcome
from codegen.schema import load_params
from harness.bus_session import run
from harness.checkpoint import read_json
from harness.codec import decode_ivy, encode_ivy, encode_payload
from harness.drone import Drone
from harness.episode_log import TRAILER_TAG, EpisodeLogError, load_episode
from harness.signed_fields import UNSIGNED
from harness.ivylink import IvyLink, bus_address, free_port
from codegen.protocol import INDEX_ACTION
from harness.telemetry_steps import StepsCollector, episode_of_parts, step_parts

P = load_params("bebop1")
N_TRAIN, N_EVAL, SEED = 10, 2, 3


@pytest.fixture(scope="module", params=["float", "fixed"])
def sessions(request, tmp_path_factory):
    """The same episodes (seeds) flown twice over a real bus: logs over FTP, and RL_STEPS only; by
    the float core (the Bebop's) and by the integer-only core (the STM32 boards', docs/fixed_point.md:
    its log's z column and its steps' height the same float32)."""
    out = tmp_path_factory.mktemp(f"telemetry_{request.param}")
    return {"numeric": request.param,
            **{t: (run(out / t, n_train=N_TRAIN, n_eval=N_EVAL, seed=SEED, progress=False, transport=t,
                       numeric=request.param), out / t) for t in ("ftp", "telemetry")}}


def test_the_q_learned_by_telemetry_equals_the_q_from_the_csv_logs(sessions):
    (s_ftp, d_ftp), (s_tm, d_tm) = sessions["ftp"], sessions["telemetry"]
    for s in (s_ftp, s_tm):
        assert s["episodes"] == N_TRAIN + N_EVAL and s["lost"] == [] and s["rejected"] == []
    ck_ftp = read_json(d_ftp / "ground" / "ground_checkpoint.json")
    ck_tm = read_json(d_tm / "ground" / "ground_checkpoint.json")
    np.testing.assert_array_equal(np.asarray(ck_tm["critic"]["q"]), np.asarray(ck_ftp["critic"]["q"]))
    assert np.abs(np.asarray(ck_ftp["critic"]["q"])).max() > 0           # it learned something
    assert [(r["outcome"], r["total_reward"]) for r in ck_tm["results"]] == \
        [(r["outcome"], r["total_reward"]) for r in ck_ftp["results"]]
    assert ck_tm["policy"] == ck_ftp["policy"]
    assert s_tm["greedy_policy"] == s_ftp["greedy_policy"]
    # without a file system: no log on the drone, none fetched; the parts the ground learned from kept
    assert not list((d_tm / "flash").glob("ep*.csv")) and not (d_tm / "ground" / "logs").exists()
    assert sorted(p.name for p in (d_tm / "ground" / "steps").glob("ep*.json")) == \
        sorted(f"ep{e}.json" for e in range(1, N_TRAIN + N_EVAL + 1))


def parts_of_rows(header: str, rows: list[str], episode: int, policy_seq: int, outcome: int, reward: float):
    """The test's own RL_STEPS of one episode's CSV rows (the C logger's): its decision rows packed as
    docs/wire.md says, each one's duration to the next decision, the last one's to the last row's
    tick + 1; the CRC-32 zlib's."""
    names = header.strip().split(",")
    table = np.array([[float(x) for x in r.split(",")] for r in rows]).reshape(-1, len(names))
    col = {c: table[:, names.index(c)] for c in ("tick", "state", "action", "explore", "z")}
    dec = np.isin(col["action"], [int(c) for c in INDEX_ACTION])
    tick = col["tick"][dec].astype(int)
    nxt = np.append(tick[1:], int(col["tick"][-1]) + 1)
    packed = b"".join(struct.pack(STEP_FORMAT, int(s), int(c), int(x), int(n - t), float(np.float32(z)))
                      for t, n, s, c, x, z in zip(tick, nxt, col["state"][dec], col["action"][dec],
                                                  col["explore"][dec], col["z"][dec]))
    return step_parts(episode, policy_seq, outcome, reward, packed)


def _log_rows(path: Path):
    text = gzip.decompress(path.read_bytes()).decode("ascii")
    header, *rest = text.splitlines()
    rows = [r for r in rest if not r.startswith(TRAILER_TAG.decode())]
    trailer = next(r for r in rest if r.startswith(TRAILER_TAG.decode())).split(",")
    return header, rows, trailer


def test_the_parts_sent_are_the_steps_of_the_log_of_the_same_episode(sessions):
    """For each episode: the RL_STEPS parts the telemetry ground received (the C core's steps, packed and
    CRC'd by aoa_steps_pack / aoa_steps_crc) equal the parts the test builds from the FTP session's CSV
    log of that episode, and read back give the log's steps exactly."""
    d_ftp, d_tm = sessions["ftp"][1], sessions["telemetry"][1]
    multi = 0
    for e in range(1, N_TRAIN + N_EVAL + 1):
        log = d_ftp / "ground" / "logs" / f"ep{e}.csv.gz"
        header, rows, tr = _log_rows(log)
        if sessions["numeric"] == "fixed":   # the fixed core's log: 6 decimals, but z as its steps carry it
            col = header.split(",")
            vz, z = ([r.split(",")[col.index(c)] for r in rows] for c in ("vz", "z"))
            assert all(re.fullmatch(r"-?\d+(\.\d{1,6})?", v) for v in vz)
            assert any(len(v.replace("-", "").replace("0.", "")) > 6 for v in z)
        mine = parts_of_rows(header, rows, int(tr[1]), int(tr[2]), int(tr[4]), float(tr[5]))
        got = read_json(d_tm / "ground" / "steps" / f"ep{e}.json")
        # the same fields (the reward a float32 on the wire, the signature all 0: unsigned)
        assert got == [{**p, **UNSIGNED, "reward": got[k]["reward"]} for k, p in enumerate(mine)]
        assert all(abs(g["reward"] - float(tr[5])) < 1e-3 for g in got)
        multi += len(got) > 1
        a, b = episode_of_parts(got, P), load_episode(log, P)
        for k in ("states", "actions", "rewards", "explore"):
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
        assert (a.outcome, a.total_reward, a.episode) == (b.outcome, b.total_reward, b.episode)
    assert multi > 0   # episodes longer than one part were flown


def test_an_rl_steps_part_fits_one_pprzlink_frame():
    m = message("RL_STEPS")
    assert m.id in PPRZLINK_FREE_IDS["telemetry"] and m.msg_class == "telemetry"
    packed = struct.pack(STEP_FORMAT, 3, 1, 0, 1, 0.5) * (STEPS_PER_PART + 1)
    parts = step_parts(4, 4, int(Outcome.TIMEOUT), -200.0, packed)
    assert [len(p["steps"]) // 9 for p in parts] == [STEPS_PER_PART, 1]
    full = encode_payload("RL_STEPS", parts[0], sender=1)
    assert len(full) - HEADER_BYTES <= MAX_PAYLOAD < len(full) - HEADER_BYTES + 9   # one more step would not fit
    assert MAX_PAYLOAD == 255 - 8   # pprzlink v2: STX, length, 4 header bytes, 2 checksum bytes, uint8 length
    # and an Ivy line reads back as it was sent
    assert decode_ivy(encode_ivy("RL_STEPS", parts[0], ac_id=1))[2] == {**parts[0], **UNSIGNED}


def _descent_parts(n=60, outcome=Outcome.TIMEOUT, reward=None):
    """n no-action decisions from 1 m down (state bin 8, prev no-action), as a flight would send them."""
    z = np.linspace(1.0, 0.4, n, dtype=np.float32)
    packed = b"".join(struct.pack(STEP_FORMAT, 8 * 3, 1, 0, 5, float(v)) for v in z)
    return step_parts(7, 7, int(outcome), 0.0 if reward is None else reward, packed)   # no-action: 0 (Eq 20)


def test_a_long_episode_is_split_and_put_together_in_any_order():
    parts = _descent_parts()
    assert len(parts) == 3
    c = StepsCollector()
    for p in (parts[2], parts[0]):
        c.add(p)
    assert c.of(7) is None and c.missing(7) == "2 of 3 RL_STEPS parts"
    c.add(parts[1])
    ep = episode_of_parts(c.of(7), P)
    assert len(ep.states) == 60 and ep.outcome == Outcome.TIMEOUT
    # a part of another flight of episode 7 (other CRC) starts the collection afresh
    other = step_parts(7, 8, int(Outcome.TIMEOUT), -100.0, struct.pack(STEP_FORMAT, 24, 1, 0, 5, 0.9))
    c.add(other[0])
    assert c.of(7) == other


def _flip_step_byte(parts):
    p = dict(parts[1])
    p["steps"] = [p["steps"][0] ^ 1] + p["steps"][1:]
    return [parts[0], p, parts[2]]


@pytest.mark.parametrize("corrupt, words", [
    (_flip_step_byte, "CRC-32"),
    (lambda ps: [{**p, "count": 59} for p in ps], "59"),
    (lambda ps: [ps[0], {**ps[1], "reward": 1.0}, ps[2]], "disagree"),
    (lambda ps: [{**p, "reward": -5000.0} for p in ps], "reward"),
    (lambda ps: [{**p, "outcome": int(Outcome.CORRECT_SAVE)} for p in ps], "outcome"),
    (lambda ps: [{**p, "outcome": int(Outcome.ABORTED)} for p in ps], "aborted"),
])
def test_corrupt_or_inconsistent_steps_are_refused(corrupt, words):
    with pytest.raises(EpisodeLogError, match=words):
        episode_of_parts(corrupt(_descent_parts()), P)


def test_a_step_that_does_not_follow_the_decision_before_it_is_refused():
    good = struct.pack(STEP_FORMAT, 24, 3, 0, 5, 0.8)      # a hover ...
    bad = struct.pack(STEP_FORMAT, 24, 1, 0, 5, 0.7)       # ... then a state whose previous action is no-action
    packed = good + bad
    parts = step_parts(2, 2, int(Outcome.TIMEOUT), -200.0, packed)
    with pytest.raises(EpisodeLogError, match="previous action"):
        episode_of_parts(parts, P)
    assert zlib.crc32(packed) == parts[0]["crc32"]


def _drone_and_ground(tmp_path, monkeypatch, drop, n=4, deadline=30.0, key=None):
    """An in-process drone (--transport telemetry) whose RL_STEPS sends pass through drop(part fields,
    times this part was sent) -> True (dropped), False (sent) or fields sent unsigned instead, and a
    ground station, on a real Ivy bus."""
    from harness.ground import GroundConfig, GroundStation
    sent: dict = {}
    original = Drone._send

    def lossy(self, name, fields):
        if name == "RL_STEPS":
            key = (fields["episode"], fields["part"])
            sent[key] = sent.get(key, 0) + 1
            what = drop(fields, sent[key])
            if isinstance(what, dict):   # sent instead, unsigned, as a rogue on the link would
                self.link.send(name, what, ac_id=self.ac_id)
                return
            if what:
                return
        original(self, name, fields)

    monkeypatch.setattr(Drone, "_send", lossy)
    bus = bus_address(free_port())
    with IvyLink("t_drone", bus) as dl, IvyLink("t_ground", bus) as gl:
        drone = Drone(P, dl, tmp_path / "flash", ac_id=1, seed=SEED, noise_seed=SEED, transport="telemetry",
                      sign_key=key)
        th = threading.Thread(target=drone.run, daemon=True)
        th.start()
        try:
            st = GroundStation(gl, "", tmp_path / "ground", P,
                               GroundConfig(ac_id=1, n_train=n, n_eval=0, seed=SEED, give_up_after=60,
                                            transport="telemetry", fetch_deadline=deadline), sign_key=key)
            q = []
            for _ in range(n):
                q.append(st.critic.q.copy())
                st.step()
            q.append(st.critic.q.copy())
        finally:
            drone.stop()
            th.join(5)
    return st, q, sent


def test_a_part_lost_once_comes_again_and_the_episode_is_learned(tmp_path, monkeypatch):
    st, _, sent = _drone_and_ground(tmp_path, monkeypatch, lambda f, k: f["episode"] == 2 and k == 1)
    assert [r["outcome"] for r in st.results if r["outcome"] in ("LOST", "REJECTED")] == []
    assert sent[(2, 0)] >= 2    # the first sending was dropped; the repetition with RL_EPISODE got through


def test_a_part_that_never_arrives_loses_the_episode_and_q_is_unchanged(tmp_path, monkeypatch):
    st, q, _ = _drone_and_ground(tmp_path, monkeypatch, lambda f, k: f["episode"] == 3, deadline=3.0)
    assert [r["outcome"] == "LOST" for r in st.results] == [False, False, True, False]
    assert "no RL_STEPS part of episode 3 within 3 s" in st.results[2]["reason"]
    np.testing.assert_array_equal(q[3], q[2])
    assert int(st.critic.episode[0]) == 3   # learned: the three that arrived


def test_signed_parts_are_learned_and_a_forged_part_is_refused(tmp_path, monkeypatch):
    """With the vehicle's key every part is signed (docs/signing.md): an unsigned part with other steps
    (its CRC recomputed: it passes every check but the signature) is refused, never learned; the
    genuine part, repeated, is."""
    def forge(f, k):
        if f["episode"] == 2 and f["part"] == 0 and k == 1:
            steps = [f["steps"][0] ^ 3] + f["steps"][1:]
            return {**f, **UNSIGNED, "steps": steps, "crc32": zlib.crc32(bytes(steps))}
        return False

    st, _, sent = _drone_and_ground(tmp_path, monkeypatch, forge, n=3, key=bytes(range(32)))
    assert [r["outcome"] for r in st.results] == [r["outcome"] for r in st.results if r["outcome"] not in
                                                  ("LOST", "REJECTED")]
    # the forgery refused as unsigned; genuine parts the drone re-sent while the ground was busy are
    # refused as stale replays (wanted, and how many depends on timing)
    assert st.sign_refused.get("unsigned", 0) >= 1 and set(st.sign_refused) <= {"unsigned", "stale"}
    assert sent[(2, 0)] >= 2


@pytest.mark.parametrize("numeric", ["float", "fixed"])
def test_the_full_chain_learns_the_same_by_telemetry(tmp_path, numeric):
    """The full chain (the module's own estimator on the true vehicle's sensors): the same Q by
    RL_STEPS as from the logs, over a real bus, with either core."""
    s = {t: run(tmp_path / t, n_train=3, n_eval=1, seed=2, progress=False, transport=t, chain="full", numeric=numeric)
         for t in ("ftp", "telemetry")}
    assert all(x["lost"] == [] == x["rejected"] for x in s.values())
    q = {t: np.asarray(read_json(tmp_path / t / "ground" / "ground_checkpoint.json")["critic"]["q"]) for t in s}
    np.testing.assert_array_equal(q["telemetry"], q["ftp"])
    assert [r["outcome"] for r in s["telemetry"]["results"]] == [r["outcome"] for r in s["ftp"]["results"]]
