# The paper's simulation study (van Dam & van Kampen 2020, section V.B): results/paper/REPORT.md
.PHONY: paper
paper: setup  ## the whole simulation study of the paper into results/paper/REPORT.md (resumes from its cache)
	$(PY) -m harness experiments paper $(PAPER_ARGS)
