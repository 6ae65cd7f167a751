"""The paper's simulation study in batch mode: train, evaluate, snr, episodes, grid, paper.

See docs/experiments.md; entry point ``harness.experiments.cli.main(argv)``.
"""
