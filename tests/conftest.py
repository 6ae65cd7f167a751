"""The suite on two workers (pytest-xdist; `make test` runs `-n 2 --dist loadgroup`).

Scheduling only, never selection: every test runs exactly as in a serial run.
- The tests of a module that share a module-scoped fixture of that module go to one worker (one
  xdist_group per module), so the fixture (a cross build, a measured flight, a trained study) is
  made once; every other test is scheduled on its own.
- The longest tests are sent first, so that neither worker is left alone with one at the end.
- In a run of the whole suite (`make test`) the controller builds the extensions most tests use
  (prebuilt()) while the workers start, on as many processes as there are workers, each a different
  one (sim.extension.prebuild); a worker that needs one of them before it is done waits at its file
  lock (sim.cffi_build) instead of building it again.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from cpu_report import pytest_runtest_protocol  # noqa: F401  (AOA_TEST_CPU=FILE: per-test CPU seconds)
from shared_run import shared_run

ROOT = Path(__file__).resolve().parent.parent

#: the longest tests, a module fixture's cost counted on its first test (CPU seconds on a fresh clone,
#: bench/bench_tests.py, AOA_TEST_CPU), sent first; a name that is gone only changes the order
LONGEST = (
    "tests/test_experiments.py::test_paper_on_one_pool_equals_the_parts_run_one_after_the_other",   # 114
    "tests/test_arm_trace.py::test_arm_binaries_are_static_arm_executables",                      # 82
    "tests/test_fits.py::test_roundtrip_all_fits_chained",              # 38 + the measurement flights' 40
    "tests/test_experiments.py::test_paper_runs_every_part_into_one_report",                      # 35
    "tests/test_mcu.py::test_the_bare_metal_replay_is_the_host_build_and_the_closed_loop[fixed-1-cortex-m4]",
    "tests/test_experiments.py::test_trained_agents_beat_always_crash_and_mostly_always_save",     # 19
    "tests/test_fullchain_loop.py::test_python_reference_estimator_equals_the_core_over_100_episodes",
    "tests/test_fits.py::test_roundtrip_ground_effect_noise_free",
    "tests/test_hostile_bus.py::test_a_flood_at_the_ground_station_changes_nothing_it_learns",
    "tests/test_fullchain_loop.py::test_hover_estimate_has_the_papers_flight_statistics",
    "tests/test_sim_measure.py::test_descent_estimate_follows_eq18_with_filter_delay",
    "tests/test_sim_fullchain.py::test_shaped_accelerometer_noise_c_equals_python_and_has_its_spectrum",
    "tests/test_telemetry_steps.py::test_the_q_learned_by_telemetry_equals_the_q_from_the_csv_logs",
    "tests/test_structure.py::test_every_module_imports_on_its_own",                              # 12
    "tests/test_flight_e2e.py::test_bus_run_draws_the_streams_of_the_batch_agent",
    "tests/test_planning_critic.py::test_ground_station_plans_over_the_bus_resumes_and_equals_the_offline_replay",
    "tests/test_flight_e2e.py::test_twenty_episodes_over_ivy_and_ftp_equal_the_offline_critic",
    "tests/test_ground_faults.py::test_a_restarted_drone_is_resynchronised_from_its_status",
    "tests/test_sim_fullchain.py::test_c_port_is_bit_identical_tick_for_tick",
    "tests/test_experiments.py::test_same_results_for_workers_scheduler_split_and_resume",
)


def prebuilt() -> list[tuple[str, dict]]:
    """(profile, defines) of the extensions most test files load (sim.extension.build): the plain
    core's (harness.module.Core), the batch trainer's (float and fixed), the Gymnasium env's."""
    from harness.batch.trainer import BATCH_DEFINES
    from sim.extension import NUMERIC_DEFINES
    from sim.gym import DEFINES as GYM_DEFINES
    return [("bebop1", {}), ("bebop1", BATCH_DEFINES), ("bebop1", {**BATCH_DEFINES, **NUMERIC_DEFINES["fixed"]}),
            ("bebop1", GYM_DEFINES)]


def _workers(config) -> int:
    n = getattr(config.option, "numprocesses", None)
    return n if isinstance(n, int) and not hasattr(config, "workerinput") else 0


_prebuild: dict = {}


def pytest_sessionstart(session):
    """Start building PREBUILT in the background (the controller of an xdist run of the whole suite)."""
    n = _workers(session.config)
    if n < 1 or session.config.option.collectonly or session.config.args_source != pytest.Config.ArgsSource.TESTPATHS:
        return   # a serial run, or a run of chosen files: each test builds what it needs
    args = [f"{p}:" + ",".join(f"{k}={v}" for k, v in sorted(d.items())) for p, d in prebuilt()]
    root = ROOT
    log = root / "build" / "prebuild.log"
    log.parent.mkdir(exist_ok=True)
    _prebuild["log"] = log
    with open(log, "w") as out:
        _prebuild["proc"] = subprocess.Popen([sys.executable, "-m", "sim.extension", "--prebuild", *args, "-j", str(n)],
                                             cwd=root, stdout=out, stderr=subprocess.STDOUT,
                                             env=dict(os.environ, PYTHONPATH=os.pathsep.join(
                                                 filter(None, [str(root), os.environ.get("PYTHONPATH")]))))


def pytest_sessionfinish(session):
    proc = _prebuild.pop("proc", None)
    if proc is not None and proc.wait():   # a failed build fails its tests too, with the compiler's words
        sys.stderr.write(f"\nprebuilding the extensions failed ({proc.returncode}): see {_prebuild['log']}\n")


@pytest.fixture(scope="session")
def measurement_flights(tmp_path_factory):
    """`python -m sim measure --params bebop1 --seed 0`: the six measurement flights with the
    sensors' noise (CSV logs and truth.json), flown once per run for test_sim_measure and
    test_fits (about 40 CPU seconds); (folder, truth)."""
    out, r = shared_run(tmp_path_factory, "measure-bebop1-seed0",
                        [sys.executable, "-m", "sim", "measure", "--params", "bebop1", "--out", "{out}", "--seed", "0"],
                        cwd=ROOT, timeout=600)
    assert r["returncode"] == 0, r["stderr"]
    return out, json.loads((out / "truth.json").read_text())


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
