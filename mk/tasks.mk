# Issue 21: the ceiling's and the wall's study in paper mode beside the ground's (train, noise sweep,
# training length; harness/experiments/task_study.py), then their reports into docs/.
# TASKS_ARGS: e.g. --workers 2. The ground's study is computed once (results/tasks/ground/, cached).
TASKS ?= ceiling wall
TASK_SEED ?= 1
.PHONY: tasks
tasks: setup  ## the ceiling and wall studies beside the ground's (100 x 500, 26 noise levels, training lengths; seed TASK_SEED) and docs/task_<task>_report.md
	@set -e; for t in $(TASKS); do \
	  $(PY) -m harness experiments task --task $$t --seed $(TASK_SEED) $(TASKS_ARGS); \
	  $(PY) -m harness experiments snapshot task_$$t --command "python -m harness experiments task --task $$t --seed $(TASK_SEED)$(if $(TASKS_ARGS), $(TASKS_ARGS))"; done
