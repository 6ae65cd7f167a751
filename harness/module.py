"""N instances of the generated C core, stepped in one call per tick (numpy views on C memory).

    core = Core(n, params, seeds, inject=True)
    core.sensors["z"][:] = z            # structured view of the aoa_sensors_t array
    core.sensors["rpm"][:, 0] = ...
    cmd = core.step()                   # aoa_step_many; cmd: structured view of aoa_command_t
    core.out["action"], core.out["state"], core.out["phase"], core.out["f_ext_z"]
    core.uplink(i, policy_payload(...)) # -> ACK reason index (0 accepted)
    core.episode(i), core.ack(i), core.status(i)   # telemetry (dicts; consumed)
    core.drain(i)                       # log rows as CSV text (header via core.header())

`policy_payload` encodes an RL_POLICY with harness.codec, from codegen/messages.py.
"""
from __future__ import annotations

import numpy as np

from sim.extension import build
from harness.codec import encode_payload

_NP = {"float": "<f4", "aoa_real": "<f4", "int32_t": "<i4", "uint32_t": "<u4", "uint16_t": "<u2",
       "int16_t": "<i2", "uint8_t": "u1", "int8_t": "i1"}

#: fields of aoa_t exposed per instance by Core.out
OUT_FIELDS = ("tick", "phase", "f_ext_z", "state", "action", "explore", "episode", "ep_tick", "z_expl",
              "k_over_m", "prev_index", "log_count", "log_dropped", "uplink_rejected", "has_pending",
              "summary_pending", "rng", "z_flags", "drift_z", "drift_v", "drift_on", "ge_count",
              "f_ext_x", "f_ext_y", "tau_x", "tau_y", "tau_z", "state_sig")


def _dtype(ffi, ctype: str, fields=None) -> np.dtype:
    """numpy structured dtype of a C struct, offsets from cffi (so it always matches the header)."""
    ct = ffi.typeof(ctype)
    names, formats, offsets = [], [], []
    for name, f in ct.fields:
        if fields is not None and name not in fields:
            continue
        t = f.type
        if t.kind == "array":
            if t.item.kind != "primitive":
                continue
            fmt = (_NP[t.item.cname], (t.length,))
        elif t.kind == "primitive":
            fmt = _NP[t.cname]
        else:
            continue
        names.append(name)
        formats.append(fmt)
        offsets.append(f.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": ffi.sizeof(ct)})


def policy_payload(ac_id: int, seq: int, episode: int, policy, explore: int = 0, eps_step: float = 0.0,
                   flags: int = 0, sender: int = 0, receiver: int = 0, count: int | None = None,
                   msg_id: int | None = None, signer=None) -> bytes:
    """RL_POLICY datalink payload (harness.codec), unsigned unless signer (harness.signing.Signer)
    is given; `count` and `msg_id` forge malformed ones for tests."""
    from harness.signed_fields import SIGN_NAMES, sign_fields, unsigned
    vals = unsigned({"ac_id": ac_id, "seq": seq, "episode": episode, "flags": flags, "eps_step": eps_step,
                     "explore": explore, "policy": list(policy)})
    if signer is not None:
        vals = sign_fields("RL_POLICY", vals, signer)
    out = bytearray(encode_payload("RL_POLICY", vals, sender=sender, receiver=receiver))
    if msg_id is not None:
        out[3] = msg_id
    if count is not None:
        out[len(out) - len(vals["policy"]) - 1 - _tail_bytes(SIGN_NAMES)] = count
    return bytes(out)


def _tail_bytes(names) -> int:
    from codegen.messages import PPRZ_TYPES, message
    return sum(PPRZ_TYPES[f.base][1] for f in message("RL_POLICY").fields if f.name in names)


class Core:
    """n instances of aoa_t side by side (one C array), one aoa_step_many call per tick."""

    def __init__(self, n: int, params=None, seeds=None, ac_id: int = 1, inject: bool = True,
                 log: bool = True, defines: dict | None = None, ext=None):
        # ext: the (ffi, lib) pair of sim.extension to share with a plant, chain or engine; default build(params, defines)
        self.ffi, self.lib = build(params, defines=defines) if ext is None else ext
        ffi, lib = self.ffi, self.lib
        self.n = int(n)
        self.ac_id = ac_id
        self.c_cores = ffi.new("aoa_t[]", self.n)
        self.c_sensors = ffi.new("aoa_sensors_t[]", self.n)
        self.c_commands = ffi.new("aoa_command_t[]", self.n)
        seeds = np.arange(1, self.n + 1, dtype=np.uint32) if seeds is None else np.asarray(seeds, np.uint32)
        for i in range(self.n):
            lib.aoa_init(self.c_cores + i, ac_id, int(seeds[i]), 1 if inject else 0)
            self.c_cores[i].log_on = 1 if log else 0
        self.sensors = np.frombuffer(ffi.buffer(self.c_sensors), _dtype(ffi, "aoa_sensors_t"))
        self.sensors["z_valid"] = 1
        self.cmd = np.frombuffer(ffi.buffer(self.c_commands), _dtype(ffi, "aoa_command_t"))
        self.out = np.frombuffer(ffi.buffer(self.c_cores), _dtype(ffi, "aoa_t", OUT_FIELDS))
        self._buf = ffi.new("char[]", 1 << 16)

    def step(self) -> np.ndarray:
        self.lib.aoa_step_many(self.c_cores, self.n, self.c_sensors, self.c_commands)
        return self.cmd

    def instance(self, i: int):
        """cdata pointer to instance i (for direct lib calls)."""
        return self.c_cores + i

    def uplink(self, i: int, payload: bytes) -> int:
        return int(self.lib.aoa_uplink(self.c_cores + i, payload, len(payload)))

    def set_sign_key(self, i: int, key: bytes | None, floor: int = 0):
        """Instance i checks every RL_POLICY against key (docs/signing.md); None: unsigned again.
        Returns the verifier (its n_* counters); it is kept here, outside the aoa_t."""
        if not hasattr(self, "_verifiers"):
            self._verifiers = {}
        if key is None:
            self.lib.aoa_uplink_verifier(self.c_cores + i, self.ffi.NULL)
            self._verifiers.pop(i, None)
            return None
        v = self.ffi.new("aoa_sign_verifier_t *")
        self.lib.aoa_sign_verifier_init(v, key, len(key), floor)
        self.lib.aoa_uplink_verifier(self.c_cores + i, v)
        self._verifiers[i] = v
        return v

    def header(self) -> str:
        n = self.lib.aoa_log_header(self._buf, len(self._buf))
        return self.ffi.unpack(self._buf, n).decode()

    def drain(self, i: int) -> str:
        """Every buffered log row of instance i as CSV text (no header)."""
        parts = []
        while True:
            n = self.lib.aoa_log_format(self.c_cores + i, self._buf, len(self._buf))
            if not n:
                break
            parts.append(self.ffi.unpack(self._buf, n))
        return b"".join(parts).decode()

    def _get(self, fn, ctype: str, i: int, consume=None):
        o = self.ffi.new(ctype + " *")
        if not fn(self.c_cores + i, o):
            return None
        if consume is not None:
            consume(self.c_cores + i)
        return {k: getattr(o, k) for k, _ in self.ffi.typeof(ctype).fields}

    def episode(self, i: int, consume: bool = True):
        return self._get(self.lib.aoa_episode_pending, "aoa_episode_t", i,
                         self.lib.aoa_episode_consume if consume else None)

    def ack(self, i: int, consume: bool = True):
        return self._get(self.lib.aoa_ack_pending, "aoa_ack_t", i,
                         self.lib.aoa_ack_consume if consume else None)

    def steps(self, i: int, end_tick: int) -> tuple[bytes, int] | None:
        """Instance i's decisions of the episode as RL_STEPS packs them (the C aoa_steps_pack, each one's
        duration up to end_tick for the last) and their CRC-32; None when there were more than the
        core keeps (AOA_STEPS_MAX)."""
        m = self.c_cores + i
        if m.steps_over:
            return None
        n = int(m.n_steps)
        buf = self.ffi.new("uint8_t[]", max(n * 9, 1))
        got = int(self.lib.aoa_steps_pack(m, 0, n, end_tick, buf))
        return bytes(self.ffi.buffer(buf, got)), int(self.lib.aoa_steps_crc(m, end_tick))

    def status(self, i: int) -> dict:
        o = self.ffi.new("aoa_status_t *")
        self.lib.aoa_status(self.c_cores + i, o)
        return {k: getattr(o, k) for k, _ in self.ffi.typeof("aoa_status_t").fields}

    def policy(self, i: int, pending: bool = False) -> dict:
        p = self.c_cores[i].pending if pending else self.c_cores[i].policy
        return {"seq": p.seq, "episode": p.episode, "flags": p.flags, "explore": p.explore,
                "eps_step": p.eps_step, "eps_thr": p.eps_thr, "action": list(p.action)}
