"""The overlay uses the Paparazzi names of the tree it is rendered for.

Master no longer has the pre-2022 names (issue 10): `nav_climb_vspeed` / `nav_descend_vspeed`
became `nav.climb_vspeed` / `nav.descend_vspeed`, datalink.h has DATALINK_MSG_SIZE and no
MSG_SIZE or global dl_buffer, the board arrives as BOARD_CONFIG (no -DBOARD_BEBOP), and the
5.x names (subsystems/ paths, guidance_v_mode, guidance_v_set_guided_*, IMU_ACCEL_INT32) are
gone. The --paparazzi v5 rendering must use those 5.x names and none of master's. The stand-ins
in paparazzi_api/ (master) must not declare a name master no longer has, so they cannot hide one.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from codegen.render import render
from codegen.schema import load_params

ROOT = Path(__file__).resolve().parent.parent
API = ROOT / "paparazzi_api"
GLUE = Path("sw/airborne/modules/airflow_oa/airflow_oa.c")

#: pattern of a name master no longer has -> what master has instead
GONE_IN_MASTER = {
    r"\bnav_climb_vspeed\b": "nav.climb_vspeed",
    r"\bnav_descend_vspeed\b": "nav.descend_vspeed",
    r"\bMSG_SIZE\b": "DATALINK_MSG_SIZE",
    r"\bdl_buffer\b": "the callback's buf (dl_buffer is static in datalink.c)",
    r"\bsubsystems/": "modules/...",
    r"\bguidance_v_mode\b": "guidance_v.mode",
    r"\bguidance_v_set_guided_(z|vz|th)\b": "guidance_v_set_z / _vz / _th",
    r"IMU_ACCEL_INT32\b": "IMU_ACCEL",
    r"-DBOARD_BEBOP\b": 'BOARD_CONFIG="boards/bebop.h"',
}
#: pattern of a master name the 5.x series does not have -> its 5.x name
MASTER_ONLY = {
    r"\bnav\.(climb|descend)_vspeed\b": "nav_climb_vspeed / nav_descend_vspeed",
    r"\bDATALINK_MSG_SIZE\b": "MSG_SIZE",
    r"\bmodules/(core|datalink|gps)/": "subsystems/...",
    r"\bguidance_v\.mode\b": "guidance_v_mode",
    r"\bguidance_v_set_(z|vz|th)\(": "guidance_v_set_guided_*",
    r"\bAbiBindMsgIMU_ACCEL\(": "AbiBindMsgIMU_ACCEL_INT32",
}
#: one use of each name, to show each pattern finds what it is for
EXAMPLES = ['climb="nav_climb_vspeed"', "nav_descend_vspeed", "if (len > MSG_SIZE)", "dl_buffer[0]",
            '#include "subsystems/abi.h"', "guidance_v_mode == 5", "guidance_v_set_guided_vz(v)",
            "AbiBindMsgIMU_ACCEL_INT32(", "CFLAGS += -DBOARD_BEBOP"]
MASTER_EXAMPLES = ["nav.climb_vspeed", "DATALINK_MSG_SIZE", '"modules/datalink/datalink.h"', "guidance_v.mode",
                   "guidance_v_set_vz(-v)", "AbiBindMsgIMU_ACCEL(id"]


def _hits(patterns: dict[str, str], files: dict[str, str]) -> list[str]:
    return [f"{name}: {m.group(0)!r} (use {repl})" for name, text in files.items()
            for pat, repl in patterns.items() for m in re.finditer(pat, text)]


def _rendered(tmp_path: Path, paparazzi: str) -> dict[str, str]:
    render(load_params("bebop1"), tmp_path, paparazzi=paparazzi)
    return {p.relative_to(tmp_path).as_posix(): p.read_text() for p in sorted(tmp_path.rglob("*")) if p.is_file()}


def test_the_patterns_find_what_they_look_for():
    assert all(any(re.search(p, ex) for ex in EXAMPLES) for p in GONE_IN_MASTER)
    assert all(any(re.search(p, ex) for ex in MASTER_EXAMPLES) for p in MASTER_ONLY)
    assert not _hits(GONE_IN_MASTER, {"x": " ".join(MASTER_EXAMPLES)})  # DATALINK_MSG_SIZE is not MSG_SIZE


def test_master_overlay_uses_no_name_master_no_longer_has(tmp_path):
    files = _rendered(tmp_path, "master")
    assert not _hits(GONE_IN_MASTER, files)
    fp = files["conf/flight_plans/airflow_oa_training.xml"]
    assert 'climb="nav.climb_vspeed"' in fp and 'climb="nav.descend_vspeed"' in fp
    assert "DATALINK_MSG_SIZE" in files[GLUE.as_posix()]


def test_v5_overlay_uses_the_5x_names(tmp_path):
    files = _rendered(tmp_path, "v5")
    assert not _hits(MASTER_ONLY, files)
    glue = files[GLUE.as_posix()]
    for name in ("subsystems/datalink/datalink.h", "guidance_v_mode", "guidance_v_set_guided_vz",
                 "AbiBindMsgIMU_ACCEL_INT32", "MSG_SIZE"):
        assert name in glue, name
    assert 'climb="nav_climb_vspeed"' in files["conf/flight_plans/airflow_oa_training.xml"]


@pytest.mark.parametrize("paparazzi", ["master", "v5"])
def test_the_board_is_included_before_it_is_tested(tmp_path, paparazzi):
    glue = re.sub(r"/\*.*?\*/", "", _rendered(tmp_path, paparazzi)[GLUE.as_posix()], flags=re.S)
    inc = glue.index("#include BOARD_CONFIG")
    assert inc < glue.index("BOARD_BEBOP") and inc < glue.index("boards/bebop/actuators.h")


def test_stand_ins_and_build_do_not_declare_what_master_dropped():
    master_api = {p.relative_to(API).as_posix(): p.read_text() for p in sorted(API.rglob("*.h"))
                  if "v5" not in p.relative_to(API).parts}
    code_only = {k: re.sub(r"/\*.*?\*/|//[^\n]*", "", v, flags=re.S) for k, v in master_api.items()}
    assert not _hits(GONE_IN_MASTER, code_only)
    assert not _hits({r"-DBOARD_BEBOP\b": "BOARD_CONFIG"}, {"mk/bebop.mk": (ROOT / "mk/bebop.mk").read_text()})
