"""RL_POLICY payloads for many agents at once, laid out by codegen/messages.py."""
from __future__ import annotations

import numpy as np

from codegen.messages import HEADER_BYTES, PPRZ_TYPES, message
from harness.batch.agents import N_STATES
from harness.module import policy_payload


def _payload_dtype() -> tuple[np.dtype, int]:
    msg = message("RL_POLICY")
    names, formats = ["hdr"], [("u1", (HEADER_BYTES,))]
    np_of = {"B": "u1", "H": "<u2", "I": "<u4", "f": "<f4", "b": "i1", "h": "<i2", "i": "<i4"}
    for f in msg.fields:
        code = np_of[PPRZ_TYPES[f.base][0]]
        if f.is_array:
            names += [f.name + "_count", f.name]
            formats += ["u1", (code, (N_STATES,))]
        else:
            names.append(f.name)
            formats.append(code)
    dt = np.dtype({"names": names, "formats": formats})  # packed (no alignment), as on the wire
    return dt, msg.id


_PAYLOAD_DT, _POLICY_ID = _payload_dtype()
#: the 4 header bytes exactly as harness.module.policy_payload writes them
_HEADER = policy_payload(1, 1, 0, [1] * N_STATES)[:HEADER_BYTES]


def policy_payloads(ac_id: int, seq: np.ndarray, episode: np.ndarray, policy: np.ndarray,
                    explore_mask: np.ndarray, eps_step: np.ndarray, flags: np.ndarray) -> list[bytes]:
    """RL_POLICY payloads for k agents (same bytes as harness.module.policy_payload; tested)."""
    k = len(seq)
    p = np.zeros(k, _PAYLOAD_DT)
    p["hdr"][:] = np.frombuffer(_HEADER, np.uint8)
    p["ac_id"] = ac_id
    p["seq"] = seq
    p["episode"] = episode
    p["flags"] = flags
    p["eps_step"] = eps_step
    p["explore"] = explore_mask
    p["policy_count"] = N_STATES
    p["policy"] = policy
    raw = p.tobytes()
    sz = _PAYLOAD_DT.itemsize
    return [raw[i * sz:(i + 1) * sz] for i in range(k)]


POLICY_BITS = (np.uint64(1) << np.arange(N_STATES, dtype=np.uint64))
