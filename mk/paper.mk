# The paper's simulation study (van Dam & van Kampen 2020, section V.B): results/paper/REPORT.md
# PAPER_SEEDS: seeds of the headline experiments (train, evaluate, snr, episodes); five by default
# (PAPER_SEEDS=1 for one). Every task of every part and seed runs on one pool, longest first.
# Measured from an empty results/ (docs/paper_report.md): 1808 s for every task and report, plus
# 63 s for the flight part (section VI in the full chain, added after), about 31 min with test runs
# sharing the machine; bench/bench_paper.py's estimate for an idle machine (1616 s with the
# reconciled seed) runs low. One seed: about 11 min.
PAPER_SEEDS ?= 5
.PHONY: paper
paper: setup  ## the whole simulation study of the paper into results/paper/REPORT.md (5 seeds; PAPER_SEEDS=1 for one; resumes from its cache)
	$(PY) -m harness experiments paper --seeds $(PAPER_SEEDS) $(PAPER_ARGS)
