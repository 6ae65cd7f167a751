"""The rendered Paparazzi XML: module, messages fragment, flight plan.

Checked against what Paparazzi's own files require (conf/modules/module.dtd
element order and required attributes, pprzlink's messages.dtd structure,
flight_plan.dtd required attributes) and against codegen's declarations
(codegen/messages.py field for field, the generated sources, the glue's
functions and variables).
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from codegen.messages import MESSAGES
from codegen.render import render
from codegen.schema import load_params

ROOT = Path(__file__).resolve().parent.parent
MODDIR = Path("sw/airborne/modules/airflow_oa")
#: child order of <module> in Paparazzi's conf/modules/module.dtd
MODULE_ORDER = ["doc", "settings_file", "settings", "dep", "depends", "conflicts", "autoload", "header", "init",
                "periodic", "event", "datalink", "makefile"]


@pytest.fixture(scope="module")
def params():
    return load_params(ROOT / "params" / "bebop1.toml")


@pytest.fixture(scope="module")
def out(tmp_path_factory, params) -> Path:
    d = tmp_path_factory.mktemp("overlay")
    render(params, d)
    return d


@pytest.fixture(scope="module")
def glue_c(out) -> str:
    return (out / MODDIR / "airflow_oa.c").read_text()


@pytest.fixture(scope="module")
def glue_h(out) -> str:
    return (out / MODDIR / "airflow_oa.h").read_text()


def _fun_name(call: str) -> str:
    m = re.fullmatch(r"\s*([A-Za-z_]\w*)\s*\(.*\)\s*", call)
    assert m, f"not a function call: {call!r}"
    return m.group(1)


def test_every_rendered_xml_is_well_formed(out):
    xmls = sorted(out.rglob("*.xml"))
    assert {p.relative_to(out).as_posix() for p in xmls} >= {
        "conf/modules/airflow_oa.xml", "conf/messages_airflow_oa.xml", "conf/flight_plans/airflow_oa_training.xml"}
    for p in xmls:
        ET.parse(p)


def test_rendering_is_deterministic(tmp_path, params, out):
    render(params, tmp_path)
    for p in out.rglob("*"):
        if p.is_file():
            assert (tmp_path / p.relative_to(out)).read_bytes() == p.read_bytes(), p


def test_module_xml_structure(out, glue_c, glue_h, params):
    root = ET.parse(out / "conf/modules/airflow_oa.xml").getroot()
    assert root.tag == "module" and root.get("name") == "airflow_oa" and root.get("dir") == "airflow_oa"
    tags = [c.tag for c in root]
    assert all(t in MODULE_ORDER for t in tags), tags
    assert [MODULE_ORDER.index(t) for t in tags] == sorted(MODULE_ORDER.index(t) for t in tags), tags
    assert tags[0] == "doc" and root.find("doc/description").text.strip()
    # defines documented in the doc, each with an overridable default in the one config header
    config_h = (out / MODDIR / "aoa_config.h").read_text()
    defines = root.findall("doc/define")
    assert {"AIRFLOW_OA_LOG_PATH", "AIRFLOW_OA_SEED", "AIRFLOW_OA_Z_TERM", "AIRFLOW_OA_LP4_1_A0"} <= \
        {d.get("name") for d in defines}
    for d in defines:
        assert d.get("value") is not None and d.get("description")
        assert re.search(rf"#ifndef {d.get('name')}\n#define {d.get('name')} ", config_h), d.get("name")
    assert len(re.findall(r"^#ifndef AIRFLOW_OA_", config_h, re.M)) == len(defines)
    # header, init, periodic at the control frequency with start/stop, datalink RL_POLICY
    assert [f.get("name") for f in root.findall("header/file")] == ["airflow_oa.h"]
    periodic = root.findall("periodic")
    main = [p for p in periodic if p.get("freq") == str(params.episode.freq)]
    assert len(main) == 1 and main[0].get("start") and main[0].get("stop")
    assert main[0].get("autorun") in ("TRUE", "FALSE", "LOCK")
    dl = root.findall("datalink")
    # the module's own datalink messages, and the tree's EXTERNAL_POSE (ins_ext_pose's motion capture:
    # the height's freshness without a GPS module)
    assert [d.get("message") for d in dl] == [m.name for m in MESSAGES if m.msg_class == "datalink"] + \
        ["EXTERNAL_POSE"]
    # every function the module XML names exists in the glue and its header
    calls = [e.get("fun") for e in root.findall("init") + dl] + \
            [p.get(a) for p in periodic for a in ("fun", "start", "stop") if p.get(a)]
    for call in calls:
        name = _fun_name(call)
        assert re.search(rf"^void {name}\(", glue_c, re.M), name
        assert re.search(rf"\b{name}\(", glue_h), name
    for d in dl:
        assert d.get("fun").endswith("(buf)")
    # settings: dl_settings / dl_setting with the attributes module.dtd requires, on glue globals
    settings = root.findall("settings/dl_settings/dl_settings/dl_setting")
    assert settings
    for s in settings:
        assert all(s.get(a) is not None for a in ("var", "min", "max")), s.attrib
        assert float(s.get("min")) <= float(s.get("max"))
        assert re.search(rf"^\w+ {re.escape(s.get('var'))} = ", glue_c, re.M), s.get("var")
        assert re.search(rf"extern \w+ {re.escape(s.get('var'))};", glue_h), s.get("var")


def test_module_makefile_lists_every_generated_source(out):
    root = ET.parse(out / "conf/modules/airflow_oa.xml").getroot()
    listed = sorted(f.get("name") for f in root.findall("makefile/file"))
    generated = sorted(p.name for p in (out / MODDIR).glob("*.c"))
    assert listed == generated
    assert "airflow_oa.c" in generated and len(generated) > 1
    # every header a listed source includes from the module directory is generated too
    for src in generated:
        for inc in re.findall(r'#include "(?:modules/airflow_oa/)?(aoa_\w+\.h|airflow_oa\.h)"',
                              (out / MODDIR / src).read_text()):
            assert (out / MODDIR / inc).is_file(), (src, inc)


def test_messages_fragment_matches_codegen_messages(out):
    root = ET.parse(out / "conf/messages_airflow_oa.xml").getroot()
    assert root.tag == "protocol"
    classes = {c.get("name"): c for c in root.findall("msg_class")}
    assert set(classes) == {m.msg_class for m in MESSAGES}
    assert classes["telemetry"].get("id") == "1" and classes["datalink"].get("id") == "2"
    seen = set()
    for cls_name, cls in classes.items():
        for el in cls.findall("message"):
            assert [c.tag for c in el][:1] in (["description"], ["field"])
            m = next((x for x in MESSAGES if x.name == el.get("name")), None)
            assert m is not None and m.msg_class == cls_name, el.get("name")
            assert el.get("id") == str(m.id)
            assert el.get("link") == (m.link or None)
            fields = el.findall("field")
            assert [(f.get("name"), f.get("type")) for f in fields] == [(f.name, f.type) for f in m.fields]
            for f_el, f in zip(fields, m.fields):
                assert f_el.get("unit") == (f.unit or None)
                assert f_el.get("values") == (f.values or None)
                assert (f_el.text or "") == f.doc
            assert el.find("description").text == m.doc
            seen.add(m.name)
    assert seen == {m.name for m in MESSAGES}
    assert classes["datalink"].find("message[@name='RL_POLICY']").get("link") == "forwarded"


def test_message_ids_are_free_in_stock_pprzlink():
    """Merging messages_airflow_oa.xml into a stock conf/messages.xml must not reuse an id."""
    from codegen.messages import PPRZLINK_FREE_IDS

    for m in MESSAGES:
        assert m.id in PPRZLINK_FREE_IDS[m.msg_class], f"{m.name}: id {m.id} is taken in pprzlink's {m.msg_class}"
    ids = [(m.msg_class, m.id) for m in MESSAGES]
    assert len(ids) == len(set(ids))
    # ids earlier versions collided with: NPS_SPEED_POS, NPS_RATE_ATTITUDE, NPS_GYRO_BIAS (240-242), and in
    # pprzlink master ROTATING_WING_STATE, GVF_IK, DOUBLET (181-183)
    assert not {181, 182, 183, 240, 241, 242} & PPRZLINK_FREE_IDS["telemetry"]


def test_flight_plan_blocks(out, glue_h, params):
    root = ET.parse(out / "conf/flight_plans/airflow_oa_training.xml").getroot()
    assert root.tag == "flight_plan"
    for a in ("name", "lat0", "lon0", "max_dist_from_home", "ground_alt", "security_height", "alt"):
        assert root.get(a) is not None, a
    wps = {w.get("name"): w for w in root.findall("waypoints/waypoint")}
    assert float(wps["START"].get("height")) == pytest.approx(params.episode.start_height)
    blocks = [b.get("name") for b in root.findall("blocks/block")]
    order = ["Takeoff", "Rotor gain hover", "Go to start", "Episodes", "land", "flare", "landed"]
    assert [b for b in blocks if b in order] == order
    byname = {b.get("name"): b for b in root.findall("blocks/block")}
    # 2 s of hover at the start height for the rotor gain (Eq 10), ended by the module
    hover = byname["Rotor gain hover"]
    stay = hover.find("stay")
    assert wps[stay.get("wp")].get("height") == wps["START"].get("height")
    until = stay.get("until")
    assert f"stage_time @GT {params.episode.init_hover_time}" in until and "airflow_oa_gain_init_done()" in until
    assert hover.find("call_once").get("fun") == "airflow_oa_gain_init_start()"
    assert byname["Go to start"].find("go").get("wp") == "START"
    # episodes under the module's control at START, left when the module says so
    ep = byname["Episodes"]
    assert ep.find("call_once").get("fun") == "airflow_oa_episodes_start()"
    assert ep.find("stay").get("wp") == "START"
    exc = ep.find("exception")
    assert exc.get("cond") == "airflow_oa_episodes_finished()" and exc.get("deroute") in blocks
    # every deroute goes to a block; every module function called is declared in the glue header
    for el in root.iter():
        if el.get("deroute"):
            assert el.get("deroute") in blocks
        if el.tag == "deroute":
            assert el.get("block") in blocks
        for attr in ("fun", "cond", "until"):
            for name in re.findall(r"\b(airflow_oa_\w+)\(", el.get(attr) or ""):
                assert re.search(rf"extern bool {name}\(void\);", glue_h), name
    assert '#include "modules/airflow_oa/airflow_oa.h"' in root.find("header").text


#: flight_plan.dtd (Paparazzi master, conf/flight_plans/): children of <flight_plan> in order, what
#: a <block> may hold, and the attributes of the elements this flight plan uses (#REQUIRED first)
FP_ORDER = ["header", "waypoints", "sectors", "variables", "modules", "includes", "exceptions", "blocks"]
FP_BLOCK_CHILDREN = {"exception", "while", "heading", "attitude", "manual", "go", "xyz", "set", "call", "call_once",
                     "circle", "deroute", "stay", "follow", "survey_rectangle", "for", "return", "eight", "oval",
                     "home", "path"}
FP_ATTRS = {
    "waypoint": ({"name"}, {"x", "y", "lat", "lon", "alt", "height"}),
    "sector": ({"name"}, {"color", "type"}),
    "corner": ({"name"}, set()),
    "exception": ({"cond", "deroute"}, set()),
    "block": ({"name"}, {"pre_call", "post_call", "strip_button", "strip_icon", "group", "key", "description"}),
    "stay": ({"wp"}, {"vmode", "throttle", "climb", "alt", "until", "pre_call", "post_call", "height"}),
    "go": ({"wp"}, {"wp_qdr", "wp_dist", "from", "from_qdr", "from_dist", "hmode", "vmode", "pitch", "alt", "height",
                    "approaching_time", "exceeding_time", "throttle", "climb", "pre_call", "post_call", "until"}),
    "call_once": ({"fun"}, {"break"}),
    "while": (set(), {"cond"}),
    "deroute": ({"block"}, set()),
    "attitude": ({"roll"}, {"vmode", "alt", "height", "throttle", "climb", "pitch", "pre_call", "post_call", "until"}),
}


def test_flight_plan_meets_the_dtd(out):
    """The encoded requirements of flight_plan.dtd (what xmllint --dtdvalid checks in the next test
    when a Paparazzi tree is at hand): element order, allowed children, required and known attributes,
    a sector of at least 3 corners that are waypoints."""
    root = ET.parse(out / "conf/flight_plans/airflow_oa_training.xml").getroot()
    tags = [c.tag for c in root]
    assert all(t in FP_ORDER for t in tags) and tags == sorted(tags, key=FP_ORDER.index) and "blocks" in tags
    for b in root.findall("blocks/block"):
        assert {c.tag for c in b} <= FP_BLOCK_CHILDREN, b.get("name")
    for el in root.iter():
        if el.tag in FP_ATTRS:
            req, opt = FP_ATTRS[el.tag]
            assert req <= set(el.attrib) <= req | opt, (el.tag, el.attrib)
    wps = {w.get("name") for w in root.findall("waypoints/waypoint")}
    for sec in root.findall("sectors/sector"):
        corners = [c.get("name") for c in sec.findall("corner")]
        assert len(corners) >= 3 and set(corners) <= wps


def test_flight_plan_exceptions_and_limits(out, params, glue_h):
    """The authors' exceptions (rl_training_ground.xml) with the profile's [flight] limits: datalink,
    arena, 3.5 m land, 4.5 m kill, battery critical; the arena's corners from the profile; the
    module's blocks left when airflow_oa_episodes_finished(); the granted blocks' stays call
    airflow_oa_nav_vertical() after their primitive, and no other block does."""
    fl = params.flight
    root = ET.parse(out / "conf/flight_plans/airflow_oa_training.xml").getroot()
    exc = {e.get("cond"): e.get("deroute") for e in root.findall("exceptions/exception")}
    conds = list(exc)
    by = {k: [c for c in conds if k in c] for k in ("datalink_time", "InsideArena", "GetPosHeight", "bat_critical")}
    assert by["datalink_time"][0].startswith(f"(datalink_time @GT {fl.datalink_timeout})")
    assert exc[by["datalink_time"][0]] == exc[by["InsideArena"][0]] == exc[by["bat_critical"][0]] == "land here"
    heights = {c: exc[c] for c in by["GetPosHeight"]}
    assert heights == {c: "land here" if f"@GT {fl.land_height})" in c else "landed" for c in heights}
    assert any(f"@GT {fl.kill_height})" in c for c in heights) and len(heights) == 2
    assert all("autopilot_in_flight()" in c for c in conds)
    wps = {w.get("name"): (float(w.get("x")), float(w.get("y"))) for w in root.findall("waypoints/waypoint")}
    corners = [wps[c.get("name")] for c in root.findall("sectors/sector[@name='Arena']/corner")]
    assert sorted({x for x, _ in corners}) == [fl.arena_x_min, fl.arena_x_max]
    assert sorted({y for _, y in corners}) == [fl.arena_y_min, fl.arena_y_max]
    byname = {b.get("name"): b for b in root.findall("blocks/block")}
    for name in ("Rotor gain hover", "Go to start", "Episodes"):
        assert byname[name].find("exception").get("cond") == "airflow_oa_episodes_finished()", name
    posts = {b.get("name") for b in byname.values() for st in b.iter("stay")
             if st.get("post_call") == "airflow_oa_nav_vertical()"}
    assert posts == {"Rotor gain hover", "Episodes"}
    assert re.search(r"extern bool airflow_oa_nav_vertical\(void\);", glue_h)
    # the first block waits for a local position, not for a GPS fix (ins_ext_pose has no GPS module)
    assert "GpsFixValid" not in (out / "conf/flight_plans/airflow_oa_training.xml").read_text()


@pytest.mark.skipif(not os.environ.get("PAPARAZZI_HOME") or shutil.which("xmllint") is None,
                    reason="set PAPARAZZI_HOME to a Paparazzi tree (and install libxml2-utils) to validate "
                           "against its conf/flight_plans/flight_plan.dtd")
def test_flight_plan_validates_against_the_trees_dtd(out):
    dtd = os.path.join(os.environ["PAPARAZZI_HOME"], "conf", "flight_plans", "flight_plan.dtd")
    assert os.path.isfile(dtd), f"PAPARAZZI_HOME={os.environ['PAPARAZZI_HOME']} has no {dtd}"
    r = subprocess.run(["xmllint", "--noout", "--dtdvalid", dtd,
                        str(out / "conf/flight_plans/airflow_oa_training.xml")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


#: airframe.dtd (conf/airframes/): the children each element may hold and the attributes of the
#: elements the example airframe uses (#REQUIRED first, then #IMPLIED)
AF_CHILDREN = {
    "airframe": {"include", "servos", "commands", "rc_commands", "auto_rc_commands", "ap_only_commands",
                 "command_laws", "section", "makefile", "modules", "firmware", "autopilot", "heli_curves",
                 "description"},
    "firmware": {"target", "subsystem", "module", "autopilot", "configure", "define", "comment"},
    "target": {"subsystem", "module", "autopilot", "configure", "define", "comment"},
    "module": {"configure", "define", "comment"},
    "servos": {"servo"}, "commands": {"axis"}, "command_laws": {"let", "set", "call", "ratelimit"},
    "section": {"define", "linear", "comment"},
}
AF_ATTRS = {
    "airframe": (set(), {"name"}), "firmware": ({"name"}, set()), "target": ({"name", "board"}, {"processor"}),
    "module": ({"name"}, {"type", "dir"}), "configure": ({"name", "value"}, {"description"}),
    "define": ({"name"}, {"value", "unit", "code_unit", "integer", "type", "description"}),
    "servos": (set(), {"driver"}), "servo": ({"name", "no", "min", "neutral", "max"}, set()),
    "axis": ({"name", "failsafe_value"}, set()), "set": ({"value"}, {"command", "servo"}),
    "call": ({"fun"}, set()), "section": (set(), {"name", "prefix"}),
}
AIRFRAME = "conf/airframes/airflow_oa/bebop_airflow_oa.xml"
TELEMETRY = "conf/telemetry/airflow_oa.xml"


def _section(root, name):
    return {d.get("name"): d.get("value") for d in root.findall(f"section[@name='{name}']/define")}


def test_airframe_meets_the_dtd_and_flies_as_the_paper(out, params):
    """The example Bebop airframe: airframe.dtd's structure (what xmllint --dtdvalid checks below with
    PAPARAZZI_HOME), and what docs/paparazzi.md requires: the module loaded, a 512 Hz main loop (the
    glue's #error otherwise), INDI attitude, Paparazzi's vertical loop with the profile's gains
    (GUIDANCE_V_HOVER_KD 600), the motion capture through gps_datalink, an nps target whose logs go
    to a PC directory, the flight plan's descent speed for landing."""
    root = ET.parse(out / AIRFRAME).getroot()
    assert root.tag == "airframe"
    for el in root.iter():
        if el.tag in AF_CHILDREN:
            assert {c.tag for c in el} <= AF_CHILDREN[el.tag], el.tag
        if el.tag in AF_ATTRS:
            req, opt = AF_ATTRS[el.tag]
            assert req <= set(el.attrib) <= req | opt, (el.tag, el.attrib)
    fw = root.find("firmware")
    assert fw.get("name") == "rotorcraft"
    conf = {c.get("name"): c.get("value") for c in fw.findall("configure")}
    assert conf["PERIODIC_FREQUENCY"] == str(params.episode.freq) == "512"
    mods = {(m.get("name"), m.get("type")) for m in fw.findall("module")}
    assert {("airflow_oa", None), ("stabilization", "indi_simple"), ("gps", "datalink"), ("actuators", "bebop"),
            ("ins", "extended")} <= mods
    gv = _section(root, "GUIDANCE_V")
    g = params.guidance
    assert [float(gv[k]) for k in ("HOVER_KP", "HOVER_KD", "HOVER_KI")] == [g.hover_kp, g.hover_kd, g.hover_ki]
    assert gv["HOVER_KD"] == "600" and float(gv["NOMINAL_HOVER_THROTTLE"]) == g.nominal_throttle
    assert float(_section(root, "NAVIGATION")["DESCEND_VSPEED"]) == -g.descent_speed
    targets = {t.get("name"): t for t in fw.findall("target")}
    assert targets["ap"].get("board") == "bebop" and targets["nps"].get("board") == "pc"
    logs = {n: {d.get("name"): d.get("value") for d in t.findall("define")}["AIRFLOW_OA_LOG_PATH"]
            for n, t in targets.items()}
    assert logs["ap"].startswith("/data/ftp/") and logs["nps"].startswith("/tmp/")
    # every module define the airframe sets is a tunable of the module (conf/modules/airflow_oa.xml)
    doc = {d.get("name") for d in ET.parse(out / "conf/modules/airflow_oa.xml").getroot().findall("doc/define")}
    mod = fw.find("module[@name='airflow_oa']")
    set_here = {d.get("name") for d in mod.findall("define")} | {d.get("name") for t in targets.values()
                                                                 for d in t.findall("define")}
    assert set_here and set_here <= doc


def test_telemetry_meets_the_dtd_and_sends_rl_status(out):
    root = ET.parse(out / TELEMETRY).getroot()
    assert root.tag == "telemetry" and [c.tag for c in root] and {c.tag for c in root} == {"process"}
    for proc in root:
        assert proc.get("name") and [c.tag for c in proc] and {c.tag for c in proc} == {"mode"}
        for mode in proc:
            assert mode.get("name") and {c.tag for c in mode} <= {"message"}
            for msg in mode:
                assert {"name", "period"} <= set(msg.attrib) <= {"name", "period", "phase"}
                assert float(msg.get("period")) > 0
    periods = {m.get("name"): float(m.get("period")) for m in root.iter("message")}
    assert periods["RL_STATUS"] == 0.5
    assert "RL_STATUS" in {m.name for m in MESSAGES if m.msg_class == "telemetry"}
    # the on-demand messages are not periodic
    assert "RL_EPISODE" not in periods and "RL_POLICY_ACK" not in periods


@pytest.mark.skipif(not os.environ.get("PAPARAZZI_HOME") or shutil.which("xmllint") is None,
                    reason="set PAPARAZZI_HOME to a Paparazzi tree (and install libxml2-utils) to validate "
                           "against its conf/airframes/airframe.dtd and conf/telemetry/telemetry.dtd")
@pytest.mark.parametrize("rel,dtd", [(AIRFRAME, "conf/airframes/airframe.dtd"),
                                     (TELEMETRY, "conf/telemetry/telemetry.dtd")])
def test_airframe_and_telemetry_validate_against_the_trees_dtds(out, rel, dtd):
    path = os.path.join(os.environ["PAPARAZZI_HOME"], dtd)
    assert os.path.isfile(path), f"PAPARAZZI_HOME={os.environ['PAPARAZZI_HOME']} has no {dtd}"
    r = subprocess.run(["xmllint", "--noout", "--dtdvalid", path, str(out / rel)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


# ---- a flight plan per task (docs/flight_plans.md) ----
from codegen.paparazzi_context import FLIGHT_PLANS  # noqa: E402

TASKS = ("ground", "ceiling", "wall")
#: where the ceiling is: the one key ceiling.height, read here from the true world's file itself
CEILING_Z = tomllib.loads((ROOT / "params" / "bebop1_truth.toml").read_text())["ceiling"]["height"]
#: sha256 of the ground's rendered airflow_oa_training.xml (bebop1, master) before the ceiling and
#: wall flight plans existed: the ground's flight plan is unchanged bit for bit
GROUND_FLIGHT_PLAN_SHA256 = "cb1d716a7ec378ddeb020c0b56da5d1ba19e48600dfa3cdb1a95c5d32e481494"


def _task_params(task):
    return load_params(ROOT / "params" / "bebop1.toml", overlays=[] if task == "ground" else [f"tasks/{task}"])


@pytest.fixture(scope="module", params=TASKS)
def task_out(request, tmp_path_factory):
    task = request.param
    d = tmp_path_factory.mktemp(f"overlay_{task}")
    render(_task_params(task), d)
    return task, d, _task_params(task)


def _flight_plan(task_out):
    task, d, _ = task_out
    return d / "conf" / "flight_plans" / f"{FLIGHT_PLANS[task]}.xml"


def test_one_flight_plan_per_task_the_grounds_unchanged(task_out):
    """codegen renders the flight plan of the profile's task and no other (the module flies only
    that task); the ground's is the training flight plan as it was."""
    task, d, _ = task_out
    assert sorted(p.name for p in (d / "conf" / "flight_plans").iterdir()) == [f"{FLIGHT_PLANS[task]}.xml"]
    if task == "ground":
        import hashlib
        assert hashlib.sha256(_flight_plan(task_out).read_bytes()).hexdigest() == GROUND_FLIGHT_PLAN_SHA256
    # the airframe and the glue header name the flight plan rendered with them
    assert f"conf/flight_plans/{FLIGHT_PLANS[task]}.xml" in (d / AIRFRAME).read_text()


def test_task_flight_plan_meets_the_dtd(task_out):
    root = ET.parse(_flight_plan(task_out)).getroot()
    tags = [c.tag for c in root]
    assert all(t in FP_ORDER for t in tags) and tags == sorted(tags, key=FP_ORDER.index) and "blocks" in tags
    for a in ("name", "lat0", "lon0", "max_dist_from_home", "ground_alt", "security_height", "alt"):
        assert root.get(a) is not None, a
    for b in root.findall("blocks/block"):
        assert {c.tag for c in b} <= FP_BLOCK_CHILDREN, b.get("name")
    for el in root.iter():
        if el.tag in FP_ATTRS:
            req, opt = FP_ATTRS[el.tag]
            assert req <= set(el.attrib) <= req | opt, (el.tag, el.attrib)
    wps = {w.get("name") for w in root.findall("waypoints/waypoint")}
    for sec in root.findall("sectors/sector"):
        corners = [c.get("name") for c in sec.findall("corner")]
        assert len(corners) >= 3 and set(corners) <= wps
    blocks = [b.get("name") for b in root.findall("blocks/block")]
    for el in root.iter():
        assert el.get("deroute") is None or el.get("deroute") in blocks
        assert el.tag != "deroute" or el.get("block") in blocks


def test_task_flight_plan_start_exceptions_and_handover(task_out):
    """The start point start_height from the obstacle (below the ceiling; before the wall on the
    heading, at the arena's edge by default), [flight]'s exceptions as in the ground's plan plus the
    task's own (nearer than z_ge without the module in control: land here), the granted blocks'
    post_call on the task's axis, and every module function named declared in the glue header."""
    task, d, params = task_out
    ep, fl = params.episode, params.flight
    root = ET.parse(_flight_plan(task_out)).getroot()
    wps = {w.get("name"): w for w in root.findall("waypoints/waypoint")}
    start = wps["START"]
    if task == "ceiling":
        assert float(start.get("height")) == pytest.approx(CEILING_Z - ep.start_height)
        assert float(wps["CLIMB"].get("height")) == float(start.get("height"))
    elif task == "wall":
        h = math.radians(params.task.heading)
        assert (float(wps["WALL"].get("x")), float(wps["WALL"].get("y"))) == (fl.arena_x_max, 0.0)  # heading 0
        dist = (float(wps["WALL"].get("x")) - float(start.get("x"))) * math.cos(h) + \
               (float(wps["WALL"].get("y")) - float(start.get("y"))) * math.sin(h)
        assert dist == pytest.approx(ep.start_height)
        heading = [c.get("fun") for c in root.iter("call_once") if "nav_set_heading_deg" in c.get("fun")]
        assert heading == ["nav_set_heading_deg(90.0 - airflow_oa_wall_heading)"]  # NED course of the heading
    else:
        assert float(start.get("height")) == pytest.approx(ep.start_height)
    conds = [(e.get("cond"), e.get("deroute")) for e in root.findall("exceptions/exception")]
    flight = [c for c in conds if "airflow_oa_" not in c[0]]
    assert len(flight) == 5 and all("autopilot_in_flight()" in c for c, _ in flight)
    assert {f"(datalink_time @GT {fl.datalink_timeout})", "!InsideArena(GetPosX(), GetPosY())",
            f"(GetPosHeight() @GT {fl.land_height})", f"(GetPosHeight() @GT {fl.kill_height})",
            "electrical.bat_critical"} == {c.split(" @AND ")[0] for c, _ in flight}
    near = [c for c in conds if "airflow_oa_" in c[0]]
    if task == "ground":
        assert near == []
    else:
        assert len(near) == 1 and near[0][1] == "land here"
        assert near[0][0].startswith(f"(airflow_oa_obstacle_distance() @LT {ep.z_ge}) @AND !airflow_oa_in_control()")
        assert "(nav_block @LT IndexOfBlock('land here'))" in near[0][0]
    post = "airflow_oa_nav_horizontal()" if task == "wall" else "airflow_oa_nav_vertical()"
    byname = {b.get("name"): b for b in root.findall("blocks/block")}
    posts = {(b.get("name"), st.get("post_call")) for b in byname.values() for st in b.iter("stay") if st.get("post_call")}
    assert posts == {("Rotor gain hover", post), ("Episodes", post)}
    glue_h = (d / MODDIR / "airflow_oa.h").read_text()
    for el in root.iter():
        for attr in ("fun", "cond", "until", "post_call"):
            for name in re.findall(r"\b(airflow_oa_\w+)\(", el.get(attr) or ""):
                assert re.search(rf"extern (bool|float) {name}\((void|uint8_t \w+(, uint8_t \w+)*)\);", glue_h), name
    for var in re.findall(r"\b(airflow_oa_\w+)\b(?!\()", "".join(el.get("fun") or "" for el in root.iter())):
        assert re.search(rf"extern \w+ {var};", glue_h), var  # a GCS setting


@pytest.mark.skipif(not os.environ.get("PAPARAZZI_HOME") or shutil.which("xmllint") is None,
                    reason="set PAPARAZZI_HOME to a Paparazzi tree (and install libxml2-utils) to validate "
                           "against its conf/flight_plans/flight_plan.dtd")
def test_task_flight_plan_validates_against_the_trees_dtd(task_out):
    dtd = os.path.join(os.environ["PAPARAZZI_HOME"], "conf", "flight_plans", "flight_plan.dtd")
    assert os.path.isfile(dtd), f"PAPARAZZI_HOME={os.environ['PAPARAZZI_HOME']} has no {dtd}"
    r = subprocess.run(["xmllint", "--noout", "--dtdvalid", dtd, str(_flight_plan(task_out))],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_task_settings_in_the_module_xml(task_out):
    """The GCS settings of where the obstacle is, each on a glue global with its airframe define's
    default: the ground's surface height, the ceiling's height, the wall's heading and distance."""
    task, d, params = task_out
    root = ET.parse(d / "conf/modules/airflow_oa.xml").getroot()
    vars_ = {s.get("var"): s for s in root.findall("settings/dl_settings/dl_settings/dl_setting")}
    want = {"ground": {"airflow_oa_obstacle_height"}, "ceiling": {"airflow_oa_ceiling_height"},
            "wall": {"airflow_oa_wall_heading", "airflow_oa_wall_distance"}}
    assert {v for v in vars_ if any(v in w for w in want.values())} == want[task]
    config_h = (d / MODDIR / "aoa_config.h").read_text()
    expect = {"ceiling": {"AIRFLOW_OA_CEILING_HEIGHT": CEILING_Z},
              "wall": {"AIRFLOW_OA_WALL_HEADING": params.task.heading,
                       "AIRFLOW_OA_WALL_DISTANCE": params.flight.arena_x_max}}.get(task, {})
    for name, value in expect.items():
        m = re.search(rf"#define {name} (\S+)f ", config_h)
        assert m and float(m.group(1)) == value, name
    if task == "wall":
        assert float(vars_["airflow_oa_wall_heading"].get("min")) == -180.0


def test_a_wall_task_needs_paparazzi_master(tmp_path):
    with pytest.raises(ValueError, match="--paparazzi master"):
        render(_task_params("wall"), tmp_path, paparazzi="v5")
