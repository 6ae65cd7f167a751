"""python -m sim {measure,episodes} ... (each with --help)."""
from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    commands = {"measure": "simulated measurement flights written as CSV logs",
                "episodes": "run episodes with the reference actor"}
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in commands:
        print("usage: python -m sim {measure,episodes} ...\n")
        for k, v in commands.items():
            print(f"  {k:10s} {v}")
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    if argv[0] == "measure":
        from sim.measure import main as measure_main
        return measure_main(argv[1:])
    from sim.reference_policies import main as episodes_main
    return episodes_main(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
