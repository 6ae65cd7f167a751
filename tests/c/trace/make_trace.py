"""Record the simulator inputs the ARM trace test (mk/arm.mk `arm-test`) steps the core through.

    python tests/c/trace/make_trace.py OUTDIR [--params bebop1] [--seed 1]

writes OUTDIR/sensors.bin: one little-endian float32 record per tick of the full-chain descent
flight of sim.measure (6-DoF quadrotor, Paparazzi vertical loop, noisy sensors): z, z_valid, vz,
u, v, w, phi, theta, psi, p, q, r, acc_x, acc_y, acc_z, rpm_1..4 and f_ext_inject, the
simulator's own estimate of F_ext,z/m (the state signal of paper mode); and OUTDIR/policies.bin:
RL_POLICY payloads (harness.module.policy_payload), each a uint8 length then the bytes, that the
driver uplinks one by one whenever the core waits for a policy.
"""
from __future__ import annotations

import argparse
import struct
import sys
from pathlib import Path

import numpy as np

FIELDS = ("z", "z_valid", "vz", "u", "v", "w", "phi", "theta", "psi", "p", "q", "r", "acc_x", "acc_y", "acc_z",
          "rpm_1", "rpm_2", "rpm_3", "rpm_4", "f_ext_z")


def main(argv: list[str] | None = None) -> int:
    from codegen.schema import load_params_or_exit
    from harness.module import policy_payload
    from sim.measure import fly
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--params", default="bebop1")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    params = load_params_or_exit(args.params)
    log = fly("descent", params, seed=args.seed)
    log["z_valid"] = np.ones_like(log["z"])
    rec = np.stack([np.asarray(log[f], dtype=np.float64) for f in FIELDS], axis=1).astype("<f4")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "sensors.bin").write_bytes(rec.tobytes())
    n_states = params.state.n_bins * 3
    rng = np.random.default_rng(args.seed)
    # first: no-action everywhere, greedy (a decision every tick down to the ground, through
    # most state bins, until the timeout); then random ones, some evaluation
    pols = [policy_payload(1, 1, 1, [1] * n_states, explore=0, eps_step=0.0)]
    pols += [policy_payload(1, seq, seq, rng.integers(1, 4, n_states), explore=int(rng.integers(0, 2**n_states)),
                            eps_step=0.05 * (seq % 2), flags=int(seq % 3 == 0)) for seq in range(2, 9)]
    (out / "policies.bin").write_bytes(b"".join(struct.pack("B", len(p)) + p for p in pols))
    print(f"{out}: {len(rec)} ticks, {len(pols)} policies")
    return 0


if __name__ == "__main__":
    sys.exit(main())
