"""RL_POLICY parsing: a corpus of malformed uplinks, each rejected with its reason and the
policy unchanged; good ones accepted. Expectations come from codegen/messages.py."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from codegen.messages import ACK_REASONS, message
from codegen.protocol import Phase
from codegen.schema import load_params
from harness.module import Core, policy_payload

P = load_params("bebop1")
R = {name: i for i, name in enumerate(ACK_REASONS)}
GOOD = [1] * 20 + [2, 3, 1, 2, 3, 1, 3]
AC = 7


def fresh():
    core = Core(1, P, ac_id=AC, inject=True, log=False)
    assert core.uplink(0, policy_payload(AC, 10, 3, GOOD, explore=0b101, eps_step=0.25)) == 0
    return core


def _eps(x: float) -> bytes:
    return policy_payload(AC, 11, 4, GOOD)[:10] + struct.pack("<f", x) + policy_payload(AC, 11, 4, GOOD)[14:]


CORPUS = [
    ("wrong ac_id", policy_payload(AC + 1, 11, 4, GOOD), "WRONG_AC_ID"),
    ("empty", b"", "BAD_LENGTH"),
    ("header only", policy_payload(AC, 11, 4, GOOD)[:4], "BAD_LENGTH"),
    ("short fixed part", policy_payload(AC, 11, 4, GOOD)[:12], "BAD_LENGTH"),
    ("short array", policy_payload(AC, 11, 4, GOOD)[:-1], "BAD_LENGTH"),
    ("long", policy_payload(AC, 11, 4, GOOD) + b"\x01", "BAD_LENGTH"),
    ("count 26", policy_payload(AC, 11, 4, GOOD[:26]), "BAD_COUNT"),
    ("count 28", policy_payload(AC, 11, 4, GOOD + [1]), "BAD_COUNT"),
    ("count lies", policy_payload(AC, 11, 4, GOOD, count=200), "BAD_COUNT"),
    ("action 0", policy_payload(AC, 11, 4, GOOD[:5] + [0] + GOOD[6:]), "BAD_ACTION"),
    ("action 4", policy_payload(AC, 11, 4, GOOD[:-1] + [4]), "BAD_ACTION"),
    ("action 255", policy_payload(AC, 11, 4, [255] + GOOD[1:]), "BAD_ACTION"),
    ("same sequence", policy_payload(AC, 10, 4, GOOD), "STALE_SEQUENCE"),
    ("older sequence", policy_payload(AC, 9, 4, GOOD), "STALE_SEQUENCE"),
    ("NaN eps", _eps(float("nan")), "BAD_FLOAT"),
    ("inf eps", _eps(float("inf")), "BAD_FLOAT"),
    ("negative eps", _eps(-0.01), "BAD_FLOAT"),
    ("eps > 1", _eps(1.0001), "BAD_FLOAT"),
    ("other message id", policy_payload(AC, 11, 4, GOOD, msg_id=241), "BAD_MSG_ID"),
]


@pytest.mark.parametrize("name,payload,reason", CORPUS, ids=[c[0] for c in CORPUS])
def test_malformed_rejected_policy_kept(name, payload, reason):
    core = fresh()
    before = core.policy(0, pending=True)
    got = core.uplink(0, payload)
    assert ACK_REASONS[got] == reason
    ack = core.ack(0)
    assert ack["reason"] == R[reason]
    assert core.policy(0, pending=True) == before
    assert core.status(0)["uplink_rejected"] == 1
    # the module keeps working and accepts the next good policy
    assert core.uplink(0, policy_payload(AC, 12, 5, GOOD)) == 0


def test_good_policy_fields():
    core = fresh()
    p = core.policy(0, pending=True)
    assert p["seq"] == 10 and p["episode"] == 3 and p["explore"] == 0b101
    assert p["action"] == GOOD
    assert p["eps_step"] == np.float32(0.25) and p["eps_thr"] == int(np.float32(0.25) * 2**24)
    assert message("RL_POLICY").id == 240


def test_evaluation_flag_disables_exploration():
    core = fresh()
    assert core.uplink(0, policy_payload(AC, 11, 4, GOOD, explore=0xFFFF, eps_step=0.5, flags=1)) == 0
    p = core.policy(0, pending=True)
    assert p["eps_thr"] == 0 and p["explore"] == 0


def test_garbage_bytes_never_accepted_nor_crash():
    core = fresh()
    before = core.policy(0, pending=True)
    rng = np.random.default_rng(0)
    good = policy_payload(AC, 11, 4, GOOD)
    n_ok = 0
    for k in range(3000):
        if k % 2:
            buf = rng.integers(0, 256, rng.integers(0, 80), dtype=np.uint8).tobytes()
        else:  # flip bytes of a good message
            b = bytearray(good)
            for j in rng.integers(0, len(b), 3):
                b[j] = int(rng.integers(0, 256))
            buf = bytes(b)
        r = core.uplink(0, buf)
        assert 0 <= r < len(ACK_REASONS)
        n_ok += r == 0
        if r:
            assert core.policy(0, pending=True)["seq"] >= before["seq"]
    assert core.status(0)["uplink_rejected"] == 3000 - n_ok
    assert all(1 <= a <= 3 for a in core.policy(0, pending=True)["action"])


def test_busy_during_an_episode():
    core = Core(1, P, ac_id=AC, inject=True, log=False)
    rng = np.random.default_rng(2)
    assert core.uplink(0, policy_payload(AC, 1, 1, [1] * 27)) == 0
    for _ in range(400):
        core.sensors["z"] = np.float32(1.0 + 1e-5 * rng.standard_normal())
        core.step()
        if core.out["phase"][0] == Phase.DESCEND:
            break
    assert core.out["phase"][0] == Phase.DESCEND
    assert ACK_REASONS[core.uplink(0, policy_payload(AC, 2, 2, [1] * 27))] == "BUSY"
    assert core.policy(0)["seq"] == 1 and not core.out["has_pending"][0]


def test_retransmission_is_acknowledged_again_and_changes_nothing():
    """Retransmit-until-ACK needs it: the same RL_POLICY again (its ACK was lost) is OK,
    also once its episode has started; the same seq with other content is stale."""
    core = fresh()
    same = policy_payload(AC, 10, 3, GOOD, explore=0b101, eps_step=0.25)
    before = core.policy(0, pending=True)
    assert core.uplink(0, same) == 0
    assert core.ack(0) == {"seq": 10, "reason": 0}
    assert core.policy(0, pending=True) == before
    assert core.status(0)["uplink_rejected"] == 0
    changed = policy_payload(AC, 10, 3, GOOD, explore=0b100, eps_step=0.25)
    assert ACK_REASONS[core.uplink(0, changed)] == "STALE_SEQUENCE"


def test_rejection_counter_saturates():
    """Refusals counted outside the parser (a line that never decodes) share its saturating counter."""
    core = fresh()
    core.c_cores[0].uplink_rejected = 0xFFFD
    core.lib.aoa_uplink_count_reject(core.instance(0))
    assert core.uplink(0, policy_payload(AC + 1, 12, 5, GOOD)) != 0      # wrong aircraft: refused
    core.lib.aoa_uplink_count_reject(core.instance(0))
    assert core.status(0)["uplink_rejected"] == 0xFFFF
