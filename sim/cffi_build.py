"""Build a C extension with cffi (API mode) once, cached in build/host/ by a content hash.

Used for the one extension (sim/extension.py: the generated core, plant, chain and engine;
``numpy_random`` and ``bitgen_address`` give it numpy's C random distributions and a
Generator's state): the
module name carries a hash of everything that goes into it, so an unchanged extension
is never rebuilt and a changed one never reused; a file lock lets parallel processes
(test workers, experiment pools) share the cache safely.
"""
from __future__ import annotations

import fcntl
import hashlib
import importlib
import json
import os
import resource
import sys
import time
from pathlib import Path
from typing import Iterable

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BUILD_DIR = ROOT / "build" / "host"

_loaded: dict[str, tuple] = {}
#: one JSON line per compiled extension (name, seconds, CPU seconds of the compilers, pid, the test
#: that asked for it): which builds a run paid for (bench/bench_tests.py reads it)
BUILD_LOG = "builds.jsonl"


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)   # gcc runs in child processes
    return r.ru_utime + r.ru_stime


def _log_build(modname: str, wall: float, cpu: float) -> None:
    row = {"name": modname, "wall": round(wall, 2), "cpu": round(cpu, 2), "pid": os.getpid(),
           "test": os.environ.get("PYTEST_CURRENT_TEST", "").rsplit(" (", 1)[0]}
    with open(BUILD_DIR / BUILD_LOG, "a") as f:
        f.write(json.dumps(row) + "\n")


def digest(files: Iterable[Path], *extra: object) -> str:
    """16 hex digits over the files' names and bytes and the reprs of `extra`."""
    h = hashlib.sha256()
    for p in files:
        p = Path(p)
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    h.update(repr(extra).encode())
    return h.hexdigest()[:16]


def load_or_build(modname: str, cdef: str, source: str, sources: list[str], include_dirs: list[str],
                  cflags: list[str], define_macros: list[tuple[str, str]] | None = None,
                  verbose: bool = False, extra_objects: list[str] | None = None):
    """Import build/host/<modname>, compiling it first if it is not there; (ffi, lib)."""
    if modname in _loaded:
        return _loaded[modname]
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    # one lock per extension: a process building this one waits here (then imports what the other
    # one built); processes building other extensions go on at the same time (pytest -n 2)
    lock = open(BUILD_DIR / f".{modname}.lock", "w")
    fcntl.flock(lock, fcntl.LOCK_EX)
    try:
        if str(BUILD_DIR) not in sys.path:
            sys.path.insert(0, str(BUILD_DIR))
        importlib.invalidate_caches()  # see a module another process installed while this one waited
        try:
            mod = importlib.import_module(modname)
        except ImportError:
            import cffi
            ffi = cffi.FFI()
            ffi.cdef(cdef)
            ffi.set_source(modname, source, sources=sources, include_dirs=include_dirs,
                           define_macros=define_macros or [], extra_compile_args=cflags,
                           extra_objects=extra_objects or [])
            tmp = BUILD_DIR / f"tmp_{modname}"
            t0, c0 = time.monotonic(), _cpu()
            ffi.compile(tmpdir=str(tmp), verbose=verbose)
            _log_build(modname, time.monotonic() - t0, _cpu() - c0)
            for so in tmp.glob(f"{modname}*.so"):
                so.replace(BUILD_DIR / so.name)
            importlib.invalidate_caches()
            mod = importlib.import_module(modname)
        _loaded[modname] = (mod.ffi, mod.lib)
        return _loaded[modname]
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()


def numpy_random() -> tuple[str, str]:
    """numpy's include folder and its static random library (numpy/random/lib/libnpyrandom.a:
    the distributions Generator uses, random_standard_normal among them)."""
    lib = Path(np.__file__).parent / "random" / "lib" / "libnpyrandom.a"
    if not lib.is_file():
        raise RuntimeError(f"numpy {np.__version__} has no {lib}: the C extension (sim/extension.py) needs it; "
                           "install a numpy wheel, which ships it")
    return np.get_include(), str(lib)


def bitgen_address(gen) -> int:
    """Address of a numpy Generator's bitgen_t (numpy's documented "BitGenerator" capsule)."""
    import ctypes
    get = ctypes.pythonapi.PyCapsule_GetPointer
    get.restype, get.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    return get(gen.bit_generator.capsule, b"BitGenerator")
