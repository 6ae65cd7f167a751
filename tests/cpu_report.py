"""Per-test CPU seconds for bench/bench_tests.py: AOA_TEST_CPU=FILE appends one JSON line per test.

Each line: nodeid, wall seconds, CPU seconds of the worker process and of the children it
reaped during the test (setup, call and teardown together: a module fixture counts for the
first test that uses it). CPU, not wall: other programs share the machine while the suite runs.
Unset (the default), nothing is measured or written.
"""
from __future__ import annotations

import json
import os
import resource
import time

import pytest

ENV = "AOA_TEST_CPU"


def _cpu(who) -> float:
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    path = os.environ.get(ENV)
    if not path:
        yield
        return
    t0, s0, c0 = time.monotonic(), _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN)
    yield
    row = {"nodeid": item.nodeid, "wall": round(time.monotonic() - t0, 3),
           "cpu_self": round(_cpu(resource.RUSAGE_SELF) - s0, 3),
           "cpu_children": round(_cpu(resource.RUSAGE_CHILDREN) - c0, 3), "pid": os.getpid()}
    with open(path, "a") as f:   # one short line per write: the workers' appends do not interleave
        f.write(json.dumps(row) + "\n")
