"""The one cffi extension: the generated core, the plant, the full chain and the engine loop.

``build(params, defines)`` renders the core of the profile (codegen.render) into a fresh folder,
then keeps it as build/host/overlay_<vehicle>_<hash of its sources> (never rewritten: processes
rendering other profiles of the same vehicle at the same time cannot swap each other's sources),
derives the cffi declarations from the headers themselves (the preprocessor expands the core's
aoa_types.h + aoa_core.h + aoa_filters.h with AOA_CDEF, static inline bodies become prototypes;
the plain headers of the plant and the engine lose their preprocessor lines; nothing is retyped
here) and compiles into one module, cached in build/host/ by content (sim.cffi_build):

  the core          build/host/overlay_*/sw/airborne/modules/airflow_oa/aoa_*.c (per profile)
  the plant         sim/cplant/plant.c        (sim.cplant.CVerticalPlant)
  the full chain    sim/cplant/fullchain.c    (sim.cfullchain.CFullChain)
  its obstacles     sim/cplant/chainworld.c   (sim.chain_world.ChainWorld: the ceiling's, the wall's wrench)
  a task's glue     sim/engine/chain_task.c   (sim.chain_task.ChainTask: the distance, the task's axis)
  the engine        sim/engine/engine.c       (sim.engine.Engine: the closed loop, both worlds)
  its noise, steps  sim/engine/episode_rng.c, sim/engine/episode_steps.c
  the critic        sim/engine/qlambda.c      (harness.critic.QLambdaCritic.c: Eq 3, 4 in C)
  numpy's random distributions (numpy/random/lib/libnpyrandom.a: random_standard_normal)

One extension per profile configuration (the rendered core and the -D defines, e.g. AOA_LOG_RING):
harness.module.Core, the C plant and chain, the batch trainer's and the full-chain flight's loops
all take the same (ffi, lib) pair, so their arrays and structs are the ones the loop works on.
Flags: -std=c99 -O2 -ffp-contract=off (no FMA: numpy's operations in numpy's order) with the
plant's -fno-math-errno and the dynamic vector cost model (gcc vectorises Eq 18 with the same
correctly rounded divpd/sqrtpd); an unchanged extension is never rebuilt, a changed one never reused.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from codegen.protocol import Column, Explore
from sim.cffi_build import BUILD_DIR, digest, load_or_build, numpy_random

CORE_SUBDIR = Path("sw/airborne/modules/airflow_oa")
HEADERS = ("aoa_types.h", "aoa_core.h", "aoa_filters.h", "aoa_sign.h")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off", "-fno-strict-aliasing",
          "-fno-math-errno", "-fvect-cost-model=dynamic"]
SIM_DIR = Path(__file__).resolve().parent
PLANT_DIR = SIM_DIR / "cplant"
ENGINE_DIR = SIM_DIR / "engine"
#: the extension's own C (beside the rendered core), as (folder, file)
SOURCES = ((PLANT_DIR, "plant.c"), (PLANT_DIR, "chainworld.c"), (PLANT_DIR, "fullchain.c"), (ENGINE_DIR, "chain_task.c"),
           (ENGINE_DIR, "engine.c"), (ENGINE_DIR, "episode_rng.c"), (ENGINE_DIR, "episode_steps.c"),
           (ENGINE_DIR, "qlambda.c"))
#: its headers, in cdef order
C_HEADERS = ((PLANT_DIR, "plant.h"), (PLANT_DIR, "chainworld.h"), (PLANT_DIR, "fullchain.h"), (ENGINE_DIR, "chain_task.h"),
             (ENGINE_DIR, "engine.h"), (ENGINE_DIR, "episode_rng.h"), (ENGINE_DIR, "episode_steps.h"),
             (ENGINE_DIR, "qlambda.h"))
#: included by the sources only
PRIVATE_HEADERS = ((ENGINE_DIR, "chain_glue.h"), (PLANT_DIR, "trig_poly.h"))
#: defines of every simulation build (the core's, the cdef's): AOA_ACTOR_HOOK, the caller's actor at a
#: decision (aoa_core.h aoa_step_act; sim.engine.Engine.act); the Bebop build has none of it
SIM_DEFINES = {"AOA_ACTOR_HOOK": 1}
#: the core's numeric variants (codegen.render.NUMERIC) as the one C define that selects them (aoa_qformat.h):
#: build(params, defines=NUMERIC_DEFINES["fixed"]) is the integer-only core in the same loop
NUMERIC_DEFINES = {"float": {}, "fixed": {"AOA_FIXED": 1}}
#: the protocol's numbers the engine needs (codegen.protocol), as macros
PROTOCOL_MACROS = [("AOA_N_EXPLORE_FLAGS", str(len(Explore))), ("AOA_COLUMN_SAVE", str(int(Column.SAVE))),
                   ("AOA_COLUMN_HOVER", str(int(Column.HOVER)))]


def core_dir(overlay: Path) -> Path:
    return Path(overlay) / CORE_SUBDIR


def core_sources(overlay: Path) -> list[Path]:
    """The portable core's C files (aoa_*.c; the Paparazzi glue is not part of it)."""
    return sorted(core_dir(overlay).glob("aoa_*.c"))


def _strip_inline_bodies(text: str) -> str:
    """`static inline T f(args) { ... }` -> `T f(args);` (brace matching)."""
    out, i = [], 0
    pat = re.compile(r"static\s+inline\s+")
    while True:
        mt = pat.search(text, i)
        if not mt:
            out.append(text[i:])
            break
        out.append(text[i:mt.start()])
        brace = text.index("{", mt.end())
        out.append(text[mt.end():brace].rstrip() + ";\n")
        depth, j = 0, brace
        while True:
            c = text[j]
            depth += c == "{"
            depth -= c == "}"
            j += 1
            if depth == 0:
                break
        i = j
    return "".join(out)


def cdef_text(overlay: Path, cc: str = "gcc", defines: dict[str, int] | None = None) -> str:
    """cffi declarations from the generated headers (preprocessed, never retyped), with the
    same -D defines as the build so struct layouts agree."""
    d = core_dir(overlay)
    stub = "".join(f'#include "{h}"\n' for h in HEADERS)
    dflags = [f"-D{k}={v}" for k, v in sorted((defines or {}).items())]
    res = subprocess.run([cc, "-E", "-P", "-DAOA_CDEF", *dflags, f"-I{d}", "-x", "c", "-"], input=stub,
                         capture_output=True, text=True, check=False)
    if res.returncode:
        raise RuntimeError(f"preprocessing the generated headers in {d} failed:\n{res.stderr}")
    text = _strip_inline_bodies(res.stdout)
    return "\n".join(ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#"))


def _digest(overlay: Path, defines: dict[str, int]) -> str:
    files = core_sources(overlay) + [core_dir(overlay) / x for x in HEADERS] + \
        sorted(core_dir(overlay).glob("aoa_*.h")) + [Path(__file__)]
    return digest(files, CFLAGS, sorted(defines.items()))


def core_parts(params=None, overlay: Path | None = None, defines: dict[str, int] | None = None) -> dict:
    """What goes into a core extension: {tag, cdef, headers, sources, include_dirs, macros}.

    Renders the core (unless overlay is given) into build/host/overlay_<vehicle>_<hash>.
    """
    from codegen.schema import load_params
    defines = {**SIM_DEFINES, **(defines or {})}
    if overlay is None:
        params = load_params("bebop1") if params is None else params
        name = Path(str(params.vehicle.name)).name
        overlay = _render_once(params, name)
    overlay = Path(overlay)
    return {"tag": _digest(overlay, defines), "cdef": cdef_text(overlay, defines=defines),
            "headers": "".join(f'#include "{h}"\n' for h in HEADERS),
            "sources": [str(p) for p in core_sources(overlay)], "include_dirs": [str(core_dir(overlay))],
            "macros": [(k, str(v)) for k, v in sorted(defines.items())]}


def _render_once(params, name: str) -> Path:
    """The core alone rendered into a private folder, kept under the hash of its sources (the
    same profile gives the same bytes: rendering is deterministic); an existing one is reused."""
    from codegen.render import render
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=BUILD_DIR, prefix=f".render_{name}_"))
    render(params, tmp, only="aoa_*")
    overlay = BUILD_DIR / f"overlay_{name}_{_digest(tmp, {})}"
    try:
        tmp.rename(overlay)
    except OSError:  # already there (another process, or an earlier run): the same bytes
        shutil.rmtree(tmp, ignore_errors=True)
    return overlay


def plain_cdef(path: Path) -> str:
    """cffi declarations of a plain header: its text without preprocessor lines."""
    return "\n".join(ln for ln in Path(path).read_text().splitlines() if not ln.lstrip().startswith("#"))


_parts: dict[tuple, dict] = {}


def parts(params=None, overlay: Path | None = None, defines: dict[str, int] | None = None) -> dict:
    """Everything that goes into the one extension: {name, cdef, source, sources, include_dirs,
    macros, libraries}; sources and include_dirs are the lists tasks and structure checks read.
    Kept per profile contents and defines for the process (rendering takes a quarter second)."""
    key = (None if params is None else (params.source, repr(params.to_dict())), str(overlay),
           tuple(sorted((defines or {}).items())))
    if key not in _parts:
        _parts[key] = _parts_of(params, overlay, defines)
    return _parts[key]


def _parts_of(params, overlay: Path | None, defines: dict[str, int] | None) -> dict:
    c = core_parts(params, overlay, defines)
    np_inc, np_lib = numpy_random()
    own = [d / n for d, n in SOURCES + C_HEADERS + PRIVATE_HEADERS]
    tag = digest(own + [Path(__file__)], c["tag"], CFLAGS, np.__version__, PROTOCOL_MACROS)
    return {"name": f"_aoa_{tag}", "cdef": "\n".join([c["cdef"]] + [plain_cdef(d / n) for d, n in C_HEADERS]),
            "source": c["headers"] + "".join(f'#include "{n}"\n' for _, n in C_HEADERS),
            "sources": c["sources"] + [str(d / n) for d, n in SOURCES],
            "include_dirs": c["include_dirs"] + [str(PLANT_DIR), str(ENGINE_DIR), np_inc],
            "macros": c["macros"] + PROTOCOL_MACROS, "libraries": [np_lib]}


def build(params=None, defines: dict[str, int] | None = None, overlay: Path | None = None, verbose: bool = False):
    """The one extension of the profile (default bebop1) and defines: render, build if needed,
    import; returns (ffi, lib). The plant and chain alone take any profile's: their constants
    are set at run time."""
    p = parts(params, overlay, defines)
    return load_or_build(p["name"], p["cdef"], p["source"], p["sources"], p["include_dirs"], CFLAGS, p["macros"],
                         verbose, extra_objects=p["libraries"])


def _build_variant(variant: tuple[str, dict[str, int]]) -> str:
    from codegen.schema import load_params
    profile, defines = variant
    build(load_params(profile), defines)
    return parts(load_params(profile), defines=defines)["name"]


def prebuild(variants, jobs: int = 2) -> list[str]:
    """Build the extensions of ``variants`` ((profile name, defines) pairs) on ``jobs`` processes at
    once, each a different one (the file lock of sim.cffi_build keeps any other process that needs
    one of them waiting for it, never building it a second time); the module names."""
    variants = [(str(p), dict(d)) for p, d in variants]
    if jobs <= 1 or len(variants) <= 1:
        return [_build_variant(v) for v in variants]
    import multiprocessing
    with multiprocessing.get_context("spawn").Pool(min(jobs, len(variants))) as pool:
        return pool.map(_build_variant, variants, chunksize=1)


def parse_variant(text: str) -> tuple[str, dict[str, int]]:
    """'bebop1' or 'bebop1:AOA_LOG_RING=1,AOA_STEPS_MAX=0' -> (profile, defines)."""
    profile, _, rest = text.partition(":")
    defines = {}
    for item in filter(None, rest.split(",")):
        key, eq, value = item.partition("=")
        if not eq or not key or not value.lstrip("-").isdigit():
            raise SystemExit(f"--prebuild {text!r}: each define is NAME=INTEGER (e.g. bebop1:AOA_LOG_RING=1,AOA_FIXED=1)")
        defines[key] = int(value)
    return profile, defines


def main(argv=None) -> None:
    """python -m sim.extension [--params NAME] [--cdef] | --prebuild VARIANT... [-j N]: build and say so."""
    import argparse
    ap = argparse.ArgumentParser(description="Build the one airflow_oa extension (core, plant, chain, engine) "
                                             "into build/host/.")
    ap.add_argument("--params", default="bebop1")
    ap.add_argument("--cdef", action="store_true", help="print the derived cffi declarations")
    ap.add_argument("--prebuild", nargs="+", metavar="PROFILE[:NAME=INT,...]",
                    help="build these variants (profile and -D defines), -j at once")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="processes for --prebuild (default 2)")
    a = ap.parse_args(argv)
    if a.prebuild:
        for name in prebuild([parse_variant(v) for v in a.prebuild], a.jobs):
            print("ok", name)
        return
    from codegen.schema import load_params
    ffi, lib = build(load_params(a.params))
    if a.cdef:
        print(parts(load_params(a.params))["cdef"])
    print("ok", lib)


if __name__ == "__main__":
    main()
