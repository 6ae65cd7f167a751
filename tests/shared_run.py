"""A command's output made once per test run and read by every test file and worker that needs it.

Under pytest-xdist each worker has its own session, so a session fixture alone would run the
command once per worker: the output goes to the run's common temporary folder instead (the
parent of the workers' own), made by the first worker to ask while the others wait at a file
lock, then read by all. The command's exit status and error output are kept with it, so a
failure fails every test that uses it with the same message.
"""
from __future__ import annotations

import fcntl
import json
import os
import subprocess
from pathlib import Path


def run_root(tmp_path_factory) -> Path:
    """The temporary folder shared by this run's workers (the session's own one in a serial run)."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def shared_run(tmp_path_factory, name: str, argv: list[str], cwd: Path, timeout: int = 600) -> tuple[Path, dict]:
    """(folder, {"returncode", "stdout", "stderr"}) of ``argv`` run once with "{out}" replaced by folder."""
    root = run_root(tmp_path_factory)
    out, done = root / name, root / f"{name}.json"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            out.mkdir(parents=True, exist_ok=True)
            r = subprocess.run([a.replace("{out}", str(out)) for a in argv], cwd=cwd, capture_output=True, text=True,
                               timeout=timeout)
            done.write_text(json.dumps({"returncode": r.returncode, "stdout": r.stdout, "stderr": r.stderr}))
    return out, json.loads(done.read_text())
