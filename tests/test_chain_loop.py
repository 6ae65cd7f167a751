"""The full chain's C loop (harness.chain_loop) against the Python loop (ChainFlight.tick), and
a vehicle's flight depending only on its seeds, never on the other vehicles of the batch."""
from __future__ import annotations

import numpy as np

from codegen.protocol import Phase
from codegen.schema import load_params
from harness.fullchain import ChainFlight

P, T = load_params("bebop1"), load_params("bebop1_truth")
POLICY = [2 if s // 3 <= 4 else 1 for s in range(27)]
OUT = ("f_ext_z", "phase", "k_over_m", "tick", "action", "state", "episode")


def _fly(fl: ChainFlight, blocks: int, c: bool) -> list[dict]:
    snaps = []
    for blk in range(blocks):
        for i in np.flatnonzero((fl.phase == Phase.WAIT_POLICY) & (fl.core.out["has_pending"] == 0)):
            fl.send_policy(int(i), POLICY, blk + 1, evaluation=True)
        if c:
            fl.run_c(256)
        else:
            for _ in range(256):
                fl.tick()
        snaps.append({k: fl.core.out[k].copy() for k in OUT} | {"z": fl.chain.z.copy(),
                                                                 "ins_z": fl.chain.ins_z.copy()})
    return snaps


def test_c_loop_is_bit_identical_to_the_python_loop():
    a = _fly(ChainFlight(6, P, T, seed=4), 30, c=False)
    b = _fly(ChainFlight(6, P, T, seed=4, loop="c"), 30, c=True)
    for k, (x, y) in enumerate(zip(a, b)):
        for name in x:
            np.testing.assert_array_equal(x[name], y[name], err_msg=f"{name} after block {k}")
    assert a[-1]["episode"].min() >= 5               # several episodes each: saves, crashes, returns


def test_a_vehicle_depends_only_on_its_seeds():
    big = _fly(ChainFlight(7, P, T, seed=9, loop="c"), 12, c=True)
    small = _fly(ChainFlight(3, P, T, seed=9, loop="c"), 12, c=True)
    for x, y in zip(big, small):
        for name in x:
            np.testing.assert_array_equal(x[name][:3], y[name])
