"""Paparazzi's configuration convention (codegen/module_config.py -> aoa_config.h).

A second vehicle is an airframe file: the sources of two profiles differ only in
aoa_config.h, and the core of one profile compiled with the other's values given
as airframe defines (-D NAME=value, the values as the module XML documents them,
e.g. 0.05 written as a double) is the same machine code as the other's rendering.
"""
from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from codegen.module_config import core_defines, defines
from codegen.render import render, static_files
from codegen.schema import load_params

ROOT = Path(__file__).resolve().parent.parent
MODDIR = Path("sw/airborne/modules/airflow_oa")


def _files(d: Path) -> dict[str, bytes]:
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def overlays(tmp_path_factory):
    out = {}
    for name in ("bebop1", "bebop2"):
        d = tmp_path_factory.mktemp(name)
        render(load_params(name), d)
        out[name] = d
    return out


def test_two_profiles_differ_only_in_the_config_header(overlays):
    a, b = _files(overlays["bebop1"] / "sw"), _files(overlays["bebop2"] / "sw")
    assert sorted(a) == sorted(b)
    assert [k for k in a if a[k] != b[k]] == ["airborne/modules/airflow_oa/aoa_config.h"]


def test_unsubstituted_files_are_copied_not_templates(overlays):
    static = {p.name for p in static_files()}
    assert {"aoa_rng.h", "aoa_types.h", "aoa_filters.h", "aoa_estimator.c"} <= static
    for p in static_files():
        text = (ROOT / "codegen/templates/overlay" / p).read_text()
        assert "{{" not in text and "{%" not in text, p


def test_every_doc_value_reads_back_as_the_float32_default():
    for d in core_defines(load_params("bebop1")) + core_defines(load_params("bebop2")):
        if d.ctype == "aoa_real":
            assert np.float32(float(d.xml_value)) == np.float32(float(d.value.rstrip("f"))), d.name


def test_module_doc_lists_every_define_with_its_unit(overlays):
    root = ET.parse(overlays["bebop1"] / "conf/modules/airflow_oa.xml").getroot()
    doc = {e.get("name"): e for e in root.findall("doc/define")}
    want = defines(load_params("bebop1"))
    assert list(doc) == [d.name for d in want]
    for d in want:
        assert doc[d.name].get("value") == d.xml_value and (doc[d.name].get("unit") or "") == d.unit


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc not installed")
def test_airframe_overrides_turn_one_profile_into_the_other(overlays, tmp_path):
    b2 = load_params("bebop2")
    flags = [f"-D{d.name}={d.xml_value}" for d in core_defines(b2)]
    objs = {}
    for tag, overlay, extra in (("b1_as_b2", overlays["bebop1"], flags), ("b2", overlays["bebop2"], [])):
        core = overlay / MODDIR
        for src in sorted(core.glob("aoa_*.c")):
            obj = tmp_path / f"{tag}_{src.stem}.o"
            r = subprocess.run(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion",
                                *extra, "-I.", "-c", src.name, "-o", str(obj)], cwd=core,
                               capture_output=True, text=True)
            assert r.returncode == 0, r.stderr
            objs.setdefault(src.stem, []).append(obj.read_bytes())
    assert objs and all(a == b for a, b in objs.values()), [k for k, (a, b) in objs.items() if a != b]
    # and the overrides do change something: bebop1 as rendered is another machine code
    r = subprocess.run(["gcc", "-std=c99", "-O2", "-I.", "-c", "aoa_estimator.c", "-o", str(tmp_path / "b1.o")],
                       cwd=overlays["bebop1"] / MODDIR, capture_output=True, text=True)
    assert r.returncode == 0 and (tmp_path / "b1.o").read_bytes() != objs["aoa_estimator"][1]
