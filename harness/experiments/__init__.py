"""The paper's simulation study in batch mode: train, evaluate, snr, episodes, grid, paper, reconcile.

See docs/experiments.md; entry point ``harness.experiments.cli.main(argv)``.
"""
