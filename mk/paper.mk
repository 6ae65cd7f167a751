# The paper's simulation study (van Dam & van Kampen 2020, section V.B): results/paper/REPORT.md
# PAPER_SEEDS: seeds of the headline experiments (train, evaluate, snr, episodes); five by default
# (PAPER_SEEDS=1 for one). Every task of every part and seed runs on one pool, longest first.
# bench/bench_paper.py estimates five seeds at 1419 s (24 min) on this 2-core machine when idle,
# 1616 s with one more seed's headline experiments (e.g. a reconciled configuration), one seed at
# about 11 min (docs/experiments.md).
PAPER_SEEDS ?= 5
.PHONY: paper
paper: setup  ## the whole simulation study of the paper into results/paper/REPORT.md (5 seeds; PAPER_SEEDS=1 for one; resumes from its cache)
	$(PY) -m harness experiments paper --seeds $(PAPER_SEEDS) $(PAPER_ARGS)
