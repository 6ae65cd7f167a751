"""`make module PAPARAZZI_HOME=...` on a miniature Paparazzi tree (codegen/paparazzi_install.py).

The tree has sw/airborne, conf/ and a pprzlink messages.xml (sw/ext/pprzlink/message_definitions/
v1.0/) but no conf/messages.xml, as after a fresh clone. Checked: the merge creates conf/messages.xml
from pprzlink's, with our messages in their classes and every stock message unchanged; a second
run changes no byte and no mtime; a tree where one of our ids is taken is refused, naming the
colliding message and free ids, before anything is written; MSG_IDS= picks other ids; removal
restores the tree exactly.
"""
from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from codegen.messages import MESSAGES, message
from codegen.paparazzi_install import main as install_main

ROOT = Path(__file__).resolve().parent.parent
PPRZLINK_XML = Path("sw/ext/pprzlink/message_definitions/v1.0/messages.xml")

pytestmark = pytest.mark.skipif(shutil.which("arm-linux-gnueabi-gcc") is None,
                                reason="arm-linux-gnueabi-gcc not installed (`make setup`)")


def _stock_messages(taken: dict[str, dict[int, str]]) -> str:
    """A pprzlink-style messages.xml with some ids taken ({class: {id: name}})."""
    out = ['<?xml version="1.0"?>', '<!DOCTYPE protocol SYSTEM "messages.dtd">', "<protocol>"]
    for cls, cid in (("telemetry", 1), ("datalink", 2), ("ground", 3)):
        out.append(f'  <msg_class name="{cls}" id="{cid}">')
        for i, name in sorted(taken.get(cls, {}).items()):
            out += [f'    <message name="{name}" id="{i}">', '      <field name="x" type="uint8"/>', "    </message>"]
        out.append("  </msg_class>")
    out += ["</protocol>", ""]
    return "\n".join(out)


def _tree(root: Path, taken: dict[str, dict[int, str]]) -> Path:
    tree = root / "paparazzi"
    (tree / "sw" / "airborne" / "modules").mkdir(parents=True)
    (tree / "conf" / "modules").mkdir(parents=True)
    (tree / "conf" / "modules" / "gps.xml").write_text("<module name='gps'/>\n")
    (tree / PPRZLINK_XML).parent.mkdir(parents=True)
    (tree / PPRZLINK_XML).write_text(_stock_messages(taken))
    return tree


def _snapshot(tree: Path) -> dict[str, tuple[bytes, int]]:
    return {p.relative_to(tree).as_posix(): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(tree.rglob("*")) if p.is_file()}


def _make(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", f"BEBOP_DIR={tmp_path / 'bebop'}", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)


#: stock ids near ours: 191 and 193 (ours are 192, 194, 195 and datalink 240)
STOCK = {"telemetry": {191: "STOCK_A", 193: "STOCK_B"}, "datalink": {239: "STOCK_UP"}}


def test_install_merges_is_idempotent_and_removes_cleanly(tmp_path):
    tree = _tree(tmp_path, STOCK)
    before = _snapshot(tree)
    r = _make(tmp_path, "module", f"PAPARAZZI_HOME={tree}")
    assert r.returncode == 0, r.stdout + r.stderr
    assert '<message name="RL_STATUS" period="0.5"/>' in r.stdout     # the lines to add are printed
    assert '<module name="airflow_oa">' in r.stdout
    merged = ET.parse(tree / "conf/messages.xml").getroot()
    classes = {c.get("name"): {m.get("name"): int(m.get("id")) for m in c.findall("message")}
               for c in merged.findall("msg_class")}
    for m in MESSAGES:
        assert classes[m.msg_class][m.name] == m.id
    for cls, msgs in STOCK.items():
        assert {n: i for i, n in msgs.items()}.items() <= classes[cls].items()
    # our fields arrive as declared in codegen/messages.py
    pol = merged.find("msg_class[@name='datalink']/message[@name='RL_POLICY']")
    assert [(f.get("name"), f.get("type")) for f in pol.findall("field")] == \
        [(f.name, f.type) for f in message("RL_POLICY").fields]
    assert (tree / "sw/airborne/modules/airflow_oa/airflow_oa.c").is_file()
    assert (tree / "conf/modules/airflow_oa.xml").is_file()
    installed = _snapshot(tree)

    r = _make(tmp_path, "module-install", f"PAPARAZZI_HOME={tree}")     # again: nothing changes
    assert r.returncode == 0 and "nothing changed" in r.stdout, r.stdout + r.stderr
    assert _snapshot(tree) == installed

    r = _make(tmp_path, "module-remove", f"PAPARAZZI_HOME={tree}")
    assert r.returncode == 0, r.stdout + r.stderr
    after = _snapshot(tree)
    assert {k: v[0] for k, v in after.items()} == {k: v[0] for k, v in before.items()}
    assert not (tree / "sw/airborne/modules/airflow_oa").exists()


def test_a_taken_id_is_refused_before_anything_is_written(tmp_path):
    tree = _tree(tmp_path, {"telemetry": {194: "GVF_IK"}, "datalink": {}})
    before = _snapshot(tree)
    r = _make(tmp_path, "module", f"PAPARAZZI_HOME={tree}")
    assert r.returncode != 0
    err = r.stderr
    assert "telemetry id 194 of RL_STATUS is taken by GVF_IK" in err, err
    assert "free telemetry ids there: 1, 2, 3" in err and "MSG_IDS" in err
    assert _snapshot(tree) == before                                    # nothing written
    assert not (tmp_path / "bebop" / "obj").exists()                   # nor compiled

    # with another id it goes in, and the overlay's C and XML carry that id
    r = _make(tmp_path, "module", f"PAPARAZZI_HOME={tree}", "MSG_IDS=RL_STATUS=196")
    assert r.returncode == 0, r.stdout + r.stderr
    tele = ET.parse(tree / "conf/messages.xml").getroot().find("msg_class[@name='telemetry']")
    assert {m.get("name"): m.get("id") for m in tele.findall("message")}["RL_STATUS"] == "196"
    gen = (tmp_path / "bebop/gen/pprzlink/telemetry/RL_STATUS.h").read_text()
    assert "#define PPRZ_MSG_ID_RL_STATUS 196" in gen


def test_an_existing_foreign_definition_is_refused(tmp_path):
    tree = _tree(tmp_path, {"telemetry": {200: "RL_STATUS"}})
    r = _make(tmp_path, "module-render")
    assert r.returncode == 0, r.stderr
    rc = install_main(["check", "--overlay", str(tmp_path / "bebop/overlay"), "--home", str(tree)])
    assert rc == 2 and not (tree / "conf/messages.xml").exists()


def test_bad_trees_and_options_are_refused_with_one_line(tmp_path, capsys):
    assert install_main(["install", "--overlay", str(tmp_path), "--home", str(tmp_path)]) == 2
    assert "not a Paparazzi tree" in capsys.readouterr().err
    tree = _tree(tmp_path, {})
    (tree / PPRZLINK_XML).unlink()
    r = _make(tmp_path, "module-render")
    assert r.returncode == 0
    assert install_main(["install", "--overlay", str(tmp_path / "bebop/overlay"), "--home", str(tree)]) == 2
    assert "git submodule update" in capsys.readouterr().err
    from codegen.render import main as gen_main
    assert gen_main(["--out", str(tmp_path / "x"), "--msg-id", "RL_STATUS=300"]) == 2
    assert gen_main(["--out", str(tmp_path / "x"), "--msg-id", "RL_STATUS=240,RL_EPISODE=240"]) == 2
    assert gen_main(["--out", str(tmp_path / "x"), "--msg-id", "NOPE=3"]) == 2
    err = capsys.readouterr().err
    assert "not in 1..255" in err and "both have telemetry id 240" in err and "no message 'NOPE'" in err
    assert not (tmp_path / "x").exists()
