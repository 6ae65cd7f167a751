"""The batch trainer's tick loop in C (harness/cbatch/batch_loop.c): core + plant + loop, one extension.

``build(params, defines)`` compiles the generated core (harness.build.core_parts), the C plant
(sim/cplant) and the loop into one cffi extension, cached in build/host/ by content like the
other two, so the loop calls ``aoa_step`` and ``cplant_step`` directly. ``harness.module.Core``
and ``sim.cplant.CVerticalPlant`` take the pair with ``ext=``, so their arrays and structs are
the ones the loop works on.
"""
from __future__ import annotations

from pathlib import Path

from harness.build import core_parts
from sim import cplant
from sim.cffi_build import digest, load_or_build

SRC_DIR = Path(__file__).resolve().parent / "cbatch"
CFLAGS = cplant.CFLAGS   # the plant's flags (a superset of the core's; results unchanged, tested)


def _cdef() -> str:
    text = (SRC_DIR / "batch_loop.h").read_text()
    return "\n".join(ln for ln in text.splitlines() if not ln.lstrip().startswith("#"))


def numpy_random() -> tuple[str, str]:
    """numpy's include folder and its static random library (numpy/random/lib/libnpyrandom.a:
    the distributions Generator uses, random_standard_normal among them)."""
    import numpy as np
    lib = Path(np.__file__).parent / "random" / "lib" / "libnpyrandom.a"
    if not lib.is_file():
        raise RuntimeError(f"numpy {np.__version__} has no {lib}: the C batch loop needs it "
                           "(use BatchTrainer(loop='python'))")
    return np.get_include(), str(lib)


def build(params=None, defines: dict[str, int] | None = None, verbose: bool = False):
    """Build (if needed) and import the core + plant + loop extension; returns (ffi, lib)."""
    import numpy as np
    c = core_parts(params, None, defines)
    np_inc, np_lib = numpy_random()
    plant_src = [cplant.SRC_DIR / n for n in cplant.SOURCES]
    tag = digest(plant_src + [SRC_DIR / "batch_loop.h", SRC_DIR / "batch_loop.c", Path(__file__)],
                 c["tag"], CFLAGS, np.__version__)
    cdef = "\n".join([c["cdef"], cplant._cdef(), _cdef()])
    source = c["headers"] + '#include "plant.h"\n#include "batch_loop.h"\n'
    sources = c["sources"] + [str(cplant.SRC_DIR / "plant.c"), str(SRC_DIR / "batch_loop.c")]
    return load_or_build(f"_aoa_batch_{tag}", cdef, source, sources,
                         c["include_dirs"] + [str(cplant.SRC_DIR), str(SRC_DIR), np_inc], CFLAGS, c["macros"],
                         verbose, extra_objects=[np_lib])
