"""python -m harness {episodes,drone,ground,critic,experiments} ... (each with --help)."""
from __future__ import annotations

import sys

from codegen.schema import dispatch

COMMANDS = {
    "episodes": ("train and evaluate an agent: simulated drone + ground critic over a real Ivy bus",
                 "harness.bus_session:main"),
    "drone": ("one simulated drone (sim + generated C module) on the Ivy bus, logs over FTP", "harness.drone:main"),
    "ground": ("the ground-station critic (Q(lambda)) on the Ivy bus", "harness.ground:main"),
    "critic": ("critic tools: `critic replay LOG.csv... --out Q.json`", "harness.__main__:critic"),
    "experiments": ("the paper's simulation study in batch: train, evaluate, snr, episodes, grid, paper",
                    "harness.experiments.cli:main"),
}


def critic(argv: list[str]) -> int:
    """python -m harness critic replay ..."""
    return dispatch("harness critic", {"replay": ("replay episode logs through the critic", "harness.replay:main")},
                    argv)


def main(argv: list[str] | None = None) -> int:
    return dispatch("harness", COMMANDS, argv)


if __name__ == "__main__":
    sys.exit(main())
