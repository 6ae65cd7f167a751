"""python -m harness {critic} ... (each with --help)."""
from __future__ import annotations

import sys

COMMANDS = {
    "episodes": "train and evaluate an agent: simulated drone + ground critic over a real Ivy bus",
    "drone": "one simulated drone (sim + generated C module) on the Ivy bus, logs over FTP",
    "ground": "the ground-station critic (Q(lambda)) on the Ivy bus",
    "critic": "critic tools: `critic replay LOG.csv... --out Q.json`",
    "experiments": "the paper's simulation study in batch: train, evaluate, snr, episodes, grid, paper",
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print("usage: python -m harness {" + ",".join(COMMANDS) + "} ...\n")
        for k, v in COMMANDS.items():
            print(f"  {k:10s} {v}")
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    cmd, rest = argv[0], argv[1:]
    if cmd == "critic":
        if not rest or rest[0] != "replay":
            print("usage: python -m harness critic replay LOG.csv... --out Q.json", file=sys.stderr)
            return 0 if rest and rest[0] in ("-h", "--help") else 2
        from harness.replay import main as replay_main
        return replay_main(rest[1:])
    if cmd == "experiments":
        from harness.experiments.cli import main as experiments_main
        return experiments_main(rest)
    if cmd == "drone":
        from harness.drone import main as drone_main
        return drone_main(rest)
    if cmd == "ground":
        from harness.ground import main as ground_main
        return ground_main(rest)
    from harness.bus_session import main as episodes_main
    return episodes_main(rest)


if __name__ == "__main__":
    sys.exit(main())
