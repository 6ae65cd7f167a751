# Issue 21: the ceiling's and the wall's study in paper mode beside the ground's (train, noise sweep,
# training length; harness/experiments/task_study.py), then their reports into docs/.
# TASKS_ARGS: e.g. --workers 2. The ground's study is computed once (results/tasks/ground/, cached).
# Measured (seed 1, 2 workers, a shared 2-core machine at load 5-6): task CPU 591 s ground (with its
# climb-save control), 533 s ceiling, 433 s wall (the noise sweep about 80 % of each); 35 min wall
# clock from an empty results/tasks/. Again on a fresh machine (seed 1 of the ceiling, 2 workers, load 7-11):
# 561 s ceiling + 684 s ground task CPU, 49 min wall clock; its task_ceiling.json equal byte for byte to docs'.
# TASK_SEEDS: the seeds (each seed's parts in results/tasks/<name>/seed<s>/, the task cache shared, so a seed
# run before is read). One number N means seeds 1..N (as --seeds N; N = 1: the single-seed report). A seed
# costs about the CPU above.
TASKS ?= ceiling wall
TASK_SEEDS ?= 1 2 3
.PHONY: tasks
tasks: setup  ## the ceiling and wall studies beside the ground's (100 x 500, 26 noise levels, training lengths; seeds TASK_SEEDS) and docs/task_<task>_report.md
	@set -e; for t in $(TASKS); do \
	  $(PY) -m harness experiments task --task $$t --seeds $(TASK_SEEDS) $(TASKS_ARGS); \
	  $(PY) -m harness experiments snapshot task_$$t --command "python -m harness experiments task --task $$t --seeds $(TASK_SEEDS)$(if $(TASKS_ARGS), $(TASKS_ARGS))"; done
