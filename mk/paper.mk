# The paper's simulation study (van Dam & van Kampen 2020, section V.B): results/paper/REPORT.md
# PAPER_SEEDS: seeds of the headline experiments (train, evaluate, snr, episodes). One by default:
# bench/bench_paper.py extrapolates 5 seeds to 29-44 min on this 2-core machine when idle (over the
# 30-minute budget but for the most favourable estimate; docs/experiments.md), about 12 min for one.
PAPER_SEEDS ?= 1
.PHONY: paper
paper: setup  ## the whole simulation study of the paper into results/paper/REPORT.md (PAPER_SEEDS=5 for 5 seeds; resumes from its cache)
	$(PY) -m harness experiments paper --seeds $(PAPER_SEEDS) $(PAPER_ARGS)
