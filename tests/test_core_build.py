"""The generated core as C: deterministic rendering, strict builds with gcc and clang, no
printf / malloc / libm / double in the objects (checked with nm, on the host and on an ARM
soft-float build where every double operation would be a libgcc call), and the plain C unit
tests of tests/c/ under ASan + UBSan."""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from codegen.paparazzi_context import FLIGHT_PLANS
from codegen.render import render, static_files, templates
from codegen.schema import load_params

ROOT = Path(__file__).resolve().parent.parent
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-ffp-contract=off"]
CORE = Path("sw/airborne/modules/airflow_oa")
FORBIDDEN = re.compile(r"^_*(v?[sf]?n?printf|puts|malloc|calloc|realloc|free|fopen|fwrite|fflush|write|"
                       r"(sqrt|tan|sin|cos|exp|log|pow|floor|ceil|fabs|round|fmod|atan2?)f?|"
                       r"sleep|usleep|nanosleep|pthread_\w+)(_chk)?$")
DOUBLE = re.compile(r"^__aeabi_(d[a-z0-9]+|[a-z0-9]+2d)$|df[23]$|dfsi|dfdi|sfdf|^__(add|sub|mul|div)df")


@pytest.fixture(scope="module")
def core(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("overlay")
    render(load_params("bebop1"), out, only="aoa_*")
    return out / CORE


def test_render_twice_identical_bytes(tmp_path):
    p = load_params("bebop1")
    a = render(p, tmp_path / "a")
    b = render(p, tmp_path / "b")
    assert [x.relative_to(tmp_path / "a") for x in a] == [x.relative_to(tmp_path / "b") for x in b]
    # every template and static file but the other tasks' flight plans (one plan per module)
    plans = [t for t in templates() if t.parts[:2] == ("conf", "flight_plans")]
    assert len(plans) == len(FLIGHT_PLANS)
    assert len(a) == len(templates()) + len(static_files()) - (len(plans) - 1)
    assert [x.name for x in a if x.parent.name == "flight_plans"] == [FLIGHT_PLANS["ground"] + ".xml"]
    for x, y in zip(a, b):
        assert x.read_bytes() == y.read_bytes(), x
        assert x.read_bytes().endswith(b"\n") and not x.read_bytes().endswith(b"\n\n")
    names = {x.name for x in a}
    assert {"aoa_core.h", "aoa_filters.h", "aoa_rng.h", "aoa_estimator.c", "aoa_actor.c", "aoa_safety.c", "aoa_step.c",
            "aoa_logger.c", "aoa_uplink.c"} <= names


def test_generate_cli(tmp_path):
    from codegen.render import main
    assert main(["--params", str(ROOT / "params/bebop1.toml"), "--out", str(tmp_path)]) == 0
    assert (tmp_path / CORE / "aoa_core.h").is_file()
    with pytest.raises(SystemExit):
        main(["--help"])


def _compile(cc: str, core: Path, out: Path, extra=()) -> list[Path]:
    objs = []
    for src in sorted(core.glob("aoa_*.c")):
        obj = out / f"{cc}_{src.stem}.o"
        res = subprocess.run([cc, *STRICT, "-O2", *extra, f"-I{core}", "-c", str(src), "-o", str(obj)],
                             capture_output=True, text=True)
        assert res.returncode == 0, f"{cc} {src.name}:\n{res.stderr}"
        objs.append(obj)
    return objs


def _undefined(nm: str, objs: list[Path]) -> set[str]:
    res = subprocess.run([nm, "-u", *map(str, objs)], capture_output=True, text=True, check=True)
    return {ln.split()[-1] for ln in res.stdout.splitlines() if ln.strip() and not ln.endswith(":")}


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_strict_build_and_symbols(cc, core, tmp_path):
    if not shutil.which(cc):
        pytest.skip(f"{cc} not installed")
    objs = _compile(cc, core, tmp_path)
    defined = subprocess.run(["nm", "--defined-only", *map(str, objs)], capture_output=True, text=True).stdout
    und = _undefined("nm", objs) - {ln.split()[-1] for ln in defined.splitlines() if len(ln.split()) == 3}
    assert und <= {"memset", "memcpy"}, und
    assert not [s for s in und if FORBIDDEN.search(s)]


def test_arm_softfloat_build_has_no_double(core, tmp_path):
    cc = "arm-linux-gnueabi-gcc"
    if not shutil.which(cc):
        pytest.skip(f"{cc} not installed")
    objs = _compile(cc, core, tmp_path, ["-mfloat-abi=soft"])
    und = {s for s in _undefined("arm-linux-gnueabi-nm" if shutil.which("arm-linux-gnueabi-nm") else "nm", objs)
           if not s.startswith("aoa_")}
    assert not [s for s in und if DOUBLE.search(s)], sorted(und)
    assert not [s for s in und if FORBIDDEN.search(s)], sorted(und)
    assert any(s.startswith("__aeabi_f") for s in und)  # float arithmetic is there (the check can see it)


def test_c_unit_tests_under_sanitizers(core, tmp_path):
    if not shutil.which("gcc"):
        pytest.skip("gcc not installed")
    for t in sorted((ROOT / "tests" / "c").glob("*.c")):
        exe = tmp_path / t.stem
        res = subprocess.run(["gcc", *STRICT, "-O1", "-g", "-fsanitize=address,undefined",
                              "-fno-sanitize-recover=all", f"-I{core}", str(t),
                              *map(str, sorted(core.glob("aoa_*.c"))), "-lm", "-o", str(exe)],
                             capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
        run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stdout + run.stderr


def test_a_rendered_core_is_never_rewritten_by_another_profile():
    """Two profiles of one vehicle render into two folders named by their sources' hash, and
    rendering the second leaves the first's sources as they were: processes building other
    profiles at the same time (a study's workers) cannot swap each other's core (the shared
    build/host/overlay_<vehicle> they used to share did; one agent's results changed with it)."""
    from sim.extension import core_parts

    p = load_params("bebop1")
    a = core_parts(p)
    config = Path(a["include_dirs"][0]) / "aoa_config.h"
    before = config.read_text()
    assert "AIRFLOW_OA_DECISION_TICKS 1u" in before
    b = core_parts(p.replace(episode__decision_ticks=32))
    assert b["include_dirs"] != a["include_dirs"] and b["tag"] != a["tag"]
    assert "AIRFLOW_OA_DECISION_TICKS 32u" in (Path(b["include_dirs"][0]) / "aoa_config.h").read_text()
    assert config.read_text() == before
    assert core_parts(p)["include_dirs"] == a["include_dirs"]      # the same profile: the same folder
