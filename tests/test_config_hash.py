"""The configuration hash (codegen/config_hash.py, RL_STATUS.config_hash, docs/config_hash.md).

The C core computes it from the values it was compiled with; Python from the profile. They agree
for bebop1 and for a profile changed with --set; the airframe override path (-D AIRFLOW_OA_...,
as Paparazzi passes a module's <define>) gives the hash of the profile with that value; a change
of any compiled value changes it and a ground-only key does not. Over a real Ivy bus, a ground
station started from another profile than the drone's module refuses it: exit 2, no policy sent,
no episode flown; with the same profile the session runs.
"""
from __future__ import annotations

import re
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from codegen.config_hash import WIRE, config_hash, hash_text, hashed, serialise
from codegen.derived import derived
from codegen.module_config import core_defines
from codegen.schema import FIELDS, PARAMS_DIR, ParamError, load_params, parse_changes
from harness.checkpoint import read_json
from harness.ivylink import IvyLink, bus_address, free_port
from harness.module import Core

P = load_params("bebop1")
SET = ["episode__decision_ticks=4"]   # the other profile: bebop1 with its decision period changed
Q = P.replace(**parse_changes(SET))


def test_c_hash_is_the_python_hash_for_bebop1_and_a_set_profile():
    for p in (P, Q):
        assert Core(1, p).status(0)["config_hash"] == config_hash(p)
    assert config_hash(P) != config_hash(Q)


def test_the_python_hash_is_crc32_of_the_values_little_endian_as_their_c_types():
    """Independent of codegen.config_hash's packing: the bytes rebuilt here by type."""
    size = {"float32": 4, "uint32": 4, "int32": 4, "uint8": 1}
    raw = serialise(P)
    assert len(raw) == sum(size[h.wire] for h in hashed(P))
    at = 0
    for h in hashed(P):
        b = raw[at:at + size[h.wire]]
        at += size[h.wire]
        if h.wire == "float32":
            assert np.frombuffer(b, "<f4")[0] == np.float32(h.value), h.c_name
        else:
            assert int.from_bytes(b, "little", signed=h.wire == "int32") == h.value, h.c_name
    assert config_hash(P) == zlib.crc32(raw)


def test_an_airframe_define_is_hashed_as_compiled():
    """The override path: the core compiled with -DAIRFLOW_OA_DECISION_TICKS=4 and a height jump
    written as a double (0.07, as an airframe file writes it) reports the hash of the profile with
    those values, not bebop1's."""
    defines = {"AIRFLOW_OA_DECISION_TICKS": 4, "AIRFLOW_OA_HEIGHT_JUMP": "0.07"}
    got = Core(1, P, defines=defines).status(0)["config_hash"]
    assert got == config_hash(Q.replace(safety__height_jump=0.07))
    assert got != config_hash(P) and got != config_hash(Q)


def test_a_change_of_any_listed_value_changes_the_hash():
    """Property over the table: each value moved to its next representable neighbour (float32)
    or by one (integers) gives another CRC."""
    base = hashed(P)
    h0 = config_hash(P)
    for i, h in enumerate(base):
        if h.wire == "float32":
            v = float(np.nextafter(np.float32(h.value), np.float32(np.inf)))
        else:
            v = h.value - 1 if h.value > 0 else h.value + 1
        raw = b"".join(struct.pack(WIRE[x.wire][0], v if k == i else x.value) for k, x in enumerate(base))
        assert zlib.crc32(raw) != h0, h.c_name


def _compiled(p) -> list:
    """What a module compiled from p is made of: aoa_config.h's core defaults and the structure."""
    d = derived(p)
    return [(x.name, x.value) for x in core_defines(p)] + [d["freq"], d["n_bins"]]


def _moved(p, f):
    """p with field f changed (a valid change), or None."""
    v = p.to_dict()[f.section][f.name]
    if f.kind is str:
        tries = [c for c in f.choices if c != v]
    elif f.kind is bool:
        tries = [not v]
    elif f.kind is int:
        tries = [v + 1, v - 1]
    else:
        tries = [t for t in (v * 1.1, v * 0.9, v + 0.01, v - 0.01) if t != v]   # 0 * 1.1 is no move
    for t in tries:
        try:
            return p.replace(**{f"{f.section}__{f.name}": t})
        except ParamError:
            continue
    return None


def test_the_hash_changes_exactly_when_the_compiled_module_does():
    """Every profile key, on bebop1 and with each save form: the hash changes if and only if
    aoa_config.h's core defaults or the structure change; every key a core tunable names
    (codegen.module_config Define.key) changes it; the ground-only keys (learning, ...) do not."""
    named = {k.strip() for d in core_defines(P) for k in d.key.split(",") if k.strip()}
    changed = set()
    for base in (P, P.replace(episode__save_form="throttle", episode__save_throttle=0.8),
                 P.replace(episode__save_form="climb", episode__save_climb_speed=1.0),
                 load_params("bebop1", [PARAMS_DIR / "overlays" / "tasks" / "wall.toml"])):  # [task] moves there
        for f in FIELDS:
            if f.section not in base.to_dict():
                continue
            p2 = _moved(base, f)
            if p2 is None:
                continue
            differs = config_hash(p2) != config_hash(base)
            assert differs == (_compiled(p2) != _compiled(base)), f"{f.section}.{f.name}"
            if differs:
                changed.add(f"{f.section}.{f.name}")
    # freq: 512 only, cannot move; task.obstacle: the wall's cannot move alone (its save form, z_expl),
    # the tasks' hashes below
    assert named - {"episode.freq", "task.obstacle"} <= changed, sorted(named - changed)
    tasks = [P.overlay(f"tasks/{t}") for t in ("ceiling", "wall")]
    tasks.append(tasks[1].replace(task__signal="f_ext_y"))              # the wall on the right: body y
    hashes = {config_hash(p) for p in [P] + tasks}
    assert len(hashes) == 4 and all(_compiled(p) != _compiled(P) for p in tasks)
    assert {"state.n_bins", "rewards.crash", "episode.decision_ticks", "filters.imu_cutoff"} <= changed
    assert not {"learning.gamma", "learning.alpha0", "learning.lambda_", "learning.learner"} & changed


def test_every_alias_of_the_rendered_config_is_hashed_in_the_c_function():
    """Read from the rendered sources: every typed name aoa_config.h defines is hashed, in
    aoa_config_hash.c, in the table's order."""
    from sim.extension import core_parts
    core = Path(core_parts(P)["include_dirs"][0])
    aliases = re.findall(r"^#define (AOA_\w+) ", (core / "aoa_config.h").read_text(), re.M)
    calls = re.findall(r"aoa_hash_\w+\(crc, \(\w+\)\((AOA_\w+)\)\)", (core / "aoa_config_hash.c").read_text())
    assert calls == [h.c_name for h in hashed(P)]
    assert aliases and set(aliases) <= set(calls)
    assert {"AOA_PROTOCOL_VERSION", "AOA_N_STATES", "AOA_N_ACTIONS", "AOA_ACTION_SAVE"} <= set(calls)


def test_config_hash_command_prints_the_profiles_hash(capsys):
    from codegen.__main__ import main
    from codegen.schema import as_flown
    assert main(["config-hash", "--params", "bebop1"]) == 0   # the module generate renders: the save as flown
    assert capsys.readouterr().out.strip() == hash_text(config_hash(as_flown(P))) != hash_text(config_hash(P))
    assert main(["config-hash", "--params", "bebop1", *[w for s in SET for w in ("--set", s)], "--values"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == hash_text(config_hash(as_flown(Q))) and any(ln.split()[:3] == ["AOA_DECISION_TICKS", "uint32", "4"]
                                                        for ln in out)
    with pytest.raises(SystemExit) as exc:
        main(["config-hash", "--help"])
    assert exc.value.code == 0 and "RL_STATUS.config_hash" in capsys.readouterr().out


def test_the_ground_accepts_its_profile_as_simulated_or_as_flown_and_then_only_that_module(tmp_path):
    from codegen.schema import as_flown
    from harness.ground import ConfigMismatch, GroundConfig, GroundStation
    with IvyLink("hash_ground", bus_address(free_port())) as link:
        for first in (config_hash(P), config_hash(as_flown(P))):
            st = GroundStation(link, "ftp://127.0.0.1:1/", tmp_path / hex(first), P, GroundConfig(ac_id=1))
            st._check_config(first)
            st._check_config(first)                      # the same module again: fine
            other = ({config_hash(P), config_hash(as_flown(P))} - {first}).pop()
            with pytest.raises(ConfigMismatch, match="reported"):
                st._check_config(other)                  # another module mid-session: refused
        st = GroundStation(link, "ftp://127.0.0.1:1/", tmp_path / "q", P, GroundConfig(ac_id=1))
        with pytest.raises(ConfigMismatch, match="No policy sent"):
            st._check_config(config_hash(as_flown(Q)))   # another profile


# -- a real two-process session over a real Ivy bus -------------------------------------------------
def _start_drone(tmp_path: Path, bus: str, changes: list[str]) -> tuple[subprocess.Popen, str]:
    ready = tmp_path / "ready"
    drone = subprocess.Popen([sys.executable, "-m", "harness", "drone", "--bus", bus, "--flash",
                              str(tmp_path / "flash"), "--seed", "2", "--ready-file", str(ready),
                              *[w for c in changes for w in ("--set", c)]],
                             stderr=open(tmp_path / "drone.log", "w"))
    deadline = time.monotonic() + 300   # a profile's first build compiles its extension
    while not ready.exists():
        assert drone.poll() is None and time.monotonic() < deadline, (tmp_path / "drone.log").read_text()
        time.sleep(0.05)
    return drone, ready.read_text().strip()


def _ground(tmp_path: Path, bus: str, ftp: str, changes: list[str], n_train: int) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness", "ground", "--bus", bus, "--ftp", ftp,
                           "--run-dir", str(tmp_path / "ground"), "--train", str(n_train), "--eval", "0",
                           "--seed", "2", "--give-up-after", "60", *[w for c in changes for w in ("--set", c)]],
                          capture_output=True, text=True, timeout=300)


def test_a_ground_from_another_profile_refuses_the_drone_over_the_bus(tmp_path):
    Core(1, Q)   # its extension built here, once (cached): the drone process starts within seconds
    bus = bus_address(free_port())
    policies: list[dict] = []
    with IvyLink("cfghash_watch", bus) as watch:
        watch.subscribe("RL_POLICY", "ground_dl", lambda _s, _n, f: policies.append(f))
        drone, ftp = _start_drone(tmp_path, bus, SET)
        try:
            t0 = time.monotonic()
            g = _ground(tmp_path, bus, ftp, [], n_train=2)     # the ground learns for bebop1 itself
            elapsed = time.monotonic() - t0
            time.sleep(1.0)                                    # anything it sent would have arrived
            assert drone.poll() is None                        # the drone hovers on, waiting
        finally:
            drone.terminate()
            drone.wait(10)
    assert g.returncode == 2, g.stderr
    err = g.stderr.strip().splitlines()
    line = next(ln for ln in err if ln.startswith("error:"))
    assert hash_text(config_hash(Q)) in line and hash_text(config_hash(P)) in line
    assert "compiled from another profile or an airframe overrides a define" in line
    assert "python -m codegen config-hash --params P" in line and "python -m codegen generate --params bebop1" in line
    assert elapsed < 30 and g.stdout == ""                     # no episode result printed
    assert policies == []                                      # no policy on the bus
    assert not list((tmp_path / "flash").glob("ep*.csv"))      # the drone flew no episode
    ck = read_json(tmp_path / "ground" / "ground_checkpoint.json")
    assert ck["done"] == 0 and ck["results"] == [] and not np.asarray(ck["critic"]["q"]).any()
    assert not (tmp_path / "ground" / "policies").exists()


def test_the_same_profile_on_both_sides_runs_the_session(tmp_path):
    Core(1, Q)
    bus = bus_address(free_port())
    drone, ftp = _start_drone(tmp_path, bus, SET)
    try:
        g = _ground(tmp_path, bus, ftp, SET, n_train=3)
    finally:
        drone.terminate()
        drone.wait(10)
    assert g.returncode == 0, g.stderr
    ck = read_json(tmp_path / "ground" / "ground_checkpoint.json")
    assert [r["episode"] for r in ck["results"]] == [0, 1, 2]
    assert all(r["outcome"] not in ("LOST", "REJECTED") for r in ck["results"])
    assert len(list((tmp_path / "flash").glob("ep*.csv"))) == 3
