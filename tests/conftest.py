"""The suite on two workers (pytest-xdist; `make test` runs `-n 2 --dist loadgroup`).

Scheduling only, never selection: every test runs exactly as in a serial run.
- The tests of a module that share a module-scoped fixture of that module go to one worker (one
  xdist_group per module), so the fixture (a cross build, a measured flight, a trained study) is
  made once; every other test is scheduled on its own.
- The longest tests are sent first, so that neither worker is left alone with one at the end.
"""
import pytest
from cpu_report import pytest_runtest_protocol  # noqa: F401  (AOA_TEST_CPU=FILE: per-test CPU seconds)

#: the longest tests (about 10 s or more alone on this machine, `pytest --durations=30`), sent first;
#: a name that is gone only changes the order
LONGEST = (
    "tests/test_structure.py::test_every_module_imports_on_its_own",
    "tests/test_experiments.py::test_paper_on_one_pool_equals_the_parts_run_one_after_the_other",
    "tests/test_experiments.py::test_paper_runs_every_part_into_one_report",
    "tests/test_fullchain_loop.py::test_python_reference_estimator_equals_the_core_over_100_episodes",
    "tests/test_flight_e2e.py::test_bus_run_draws_the_streams_of_the_batch_agent",
    "tests/test_flight_e2e.py::test_twenty_episodes_over_ivy_and_ftp_equal_the_offline_critic",
    "tests/test_sim_fullchain.py::test_shaped_accelerometer_noise_c_equals_python_and_has_its_spectrum",
    "tests/test_hostile_bus.py::test_a_flood_at_the_ground_station_changes_nothing_it_learns",
    "tests/test_planning_critic.py::test_ground_station_plans_over_the_bus_resumes_and_equals_the_offline_replay",
    "tests/test_ground_faults.py::test_a_restarted_drone_is_resynchronised_from_its_status",
    "tests/test_sim_fullchain.py::test_c_port_is_bit_identical_tick_for_tick",
    "tests/test_experiments.py::test_same_results_for_workers_scheduler_split_and_resume",
)


def _module_fixtures(item) -> list[str]:
    """The module-scoped fixtures of the item's own module that the item uses."""
    info = getattr(item, "_fixtureinfo", None)
    mod = getattr(getattr(item, "module", None), "__name__", None)
    if info is None or mod is None:
        return []
    out = []
    for name in info.names_closure:
        defs = info.name2fixturedefs.get(name) or ()
        if defs and defs[-1].scope == "module" and getattr(defs[-1].func, "__module__", None) == mod:
            out.append(name)
    return out


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    if not (getattr(config.option, "numprocesses", None) or hasattr(config, "workerinput")):
        return  # a serial run: collection order as written
    for item in items:
        if _module_fixtures(item):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
    rank = {nodeid: i for i, nodeid in enumerate(LONGEST)}
    items.sort(key=lambda it: rank.get(it.nodeid, len(rank)))  # stable: the rest keep their order
