"""Install the rendered overlay into a Paparazzi tree, and remove it again.

    python -m codegen.paparazzi_install install --overlay build/bebop/overlay --home ~/paparazzi
    python -m codegen.paparazzi_install check   --overlay build/bebop/overlay --home ~/paparazzi
    python -m codegen.paparazzi_install remove  --home ~/paparazzi

(`make module PAPARAZZI_HOME=...` and `make module-remove PAPARAZZI_HOME=...` run these.)

install: checks first, writes nothing if a check fails (exit 2, one line naming the problem):
the tree has sw/airborne and conf; the module's messages (the overlay's
conf/messages_airflow_oa.xml) merge into the tree's conf/messages.xml, which is created from
the tree's pprzlink sw/ext/pprzlink/message_definitions/v1.0/messages.xml when absent (as
Paparazzi's own Makefile does): no id of ours may be taken by another message of its class
there (the refusal names that message and the free ids), and no message of ours may already
be there under another definition. Then it copies the overlay's files, inserts our messages
between marker comments into their <msg_class>, records what it wrote in
conf/airflow_oa.installed, and prints the airframe lines to add. Running it again with the
same overlay changes nothing.

remove: deletes the files the record lists (and directories left empty), takes our messages
out of conf/messages.xml (and deletes that file if install created it and nothing else in it
changed), and deletes the record.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

FRAGMENT = Path("conf/messages_airflow_oa.xml")
MESSAGES_XML = Path("conf/messages.xml")
PPRZLINK_XML = Path("sw/ext/pprzlink/message_definitions/v1.0/messages.xml")
RECORD = Path("conf/airflow_oa.installed")
BEGIN = "<!-- airflow_oa: begin (codegen.paparazzi_install; removed by make module-remove) -->"
END = "<!-- airflow_oa: end -->"


class InstallError(Exception):
    """A check failed: nothing was written."""


def _fragment(overlay: Path) -> dict[str, list[tuple[str, int, str]]]:
    """{class: [(name, id, xml text of the <message>)]} of the overlay's messages fragment."""
    text = (overlay / FRAGMENT).read_text()
    out: dict[str, list[tuple[str, int, str]]] = {}
    for cls in re.finditer(r'<msg_class name="(\w+)"[^>]*>(.*?)</msg_class>', text, re.S):
        for m in re.finditer(r'( *)<message name="(\w+)" id="(\d+)".*?</message>', cls.group(2), re.S):
            out.setdefault(cls.group(1), []).append((m.group(2), int(m.group(3)), m.group(0)))
    if not out:
        raise InstallError(f"{overlay / FRAGMENT} holds no <message>; render the overlay again")
    return out


def _strip_ours(text: str) -> str:
    """conf/messages.xml without our marked blocks."""
    return re.sub(rf"\n[ \t]*{re.escape(BEGIN)}.*?{re.escape(END)}", "", text, flags=re.S)


def _classes(text: str, where: str) -> dict[str, dict[int, str]]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise InstallError(f"{where} is not valid XML ({exc}); restore it from pprzlink") from None
    return {c.get("name"): {int(m.get("id")): m.get("name") for m in c.findall("message")}
            for c in root.findall("msg_class")}


def _check_ids(base: str, frag: dict, where: str) -> None:
    classes = _classes(base, where)
    for cls, msgs in frag.items():
        if cls not in classes:
            raise InstallError(f"{where} has no <msg_class name=\"{cls}\">; is it a Paparazzi messages.xml?")
        taken = classes[cls]
        names = set(taken.values())
        for name, mid, _ in msgs:
            if name in names:
                raise InstallError(f"{where} already defines {name} (not from this installer); remove it "
                                   "there or run `make module-remove` first")
            if mid in taken:
                free = [i for i in range(1, 256) if i not in taken]
                raise InstallError(
                    f"{cls} id {mid} of {name} is taken by {taken[mid]} in {where}; free {cls} ids there: "
                    f"{', '.join(map(str, free[:24]))}{' ...' if len(free) > 24 else ''}; choose others with "
                    f"make module PAPARAZZI_HOME=... MSG_IDS=\"{name}=<id>\" (python -m codegen generate --msg-id)")


def _merge(base: str, frag: dict) -> str:
    """base with our messages inserted, marked, at the end of their <msg_class>."""
    text = base
    for cls, msgs in frag.items():
        m = re.search(rf'<msg_class name="{cls}"[^>]*>.*?(\n?[ \t]*)</msg_class>', text, re.S)
        block = "\n    " + BEGIN + "\n" + "\n".join(body for _, _, body in msgs) + "\n    " + END
        at = m.start(1)
        text = text[:at] + block + text[at:]
    return text


def _write(path: Path, data: bytes) -> bool:
    """Write if different; True if written."""
    if path.is_file() and path.read_bytes() == data:
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return True


def _tree(home: Path) -> None:
    if not (home / "sw" / "airborne").is_dir() or not (home / "conf").is_dir():
        raise InstallError(f"PAPARAZZI_HOME={home} is not a Paparazzi tree (no sw/airborne, conf)")


def plan(overlay: Path, home: Path) -> tuple[dict[Path, bytes], bool]:
    """Every check, then what install would write: ({tree path: bytes}, messages.xml created)."""
    _tree(home)
    if not (overlay / FRAGMENT).is_file():
        raise InstallError(f"{overlay} is not a rendered overlay (no {FRAGMENT}); run make module")
    frag = _fragment(overlay)
    target = home / MESSAGES_XML
    created = False
    if target.is_file():
        base = _strip_ours(target.read_text())
        where = str(target)
    elif (home / PPRZLINK_XML).is_file():
        base, where, created = (home / PPRZLINK_XML).read_text(), str(home / PPRZLINK_XML), True
    else:
        raise InstallError(f"neither {target} nor {home / PPRZLINK_XML} exists: is pprzlink checked out "
                           "(git submodule update --init sw/ext/pprzlink)?")
    _check_ids(base, frag, where)
    files = {home / p.relative_to(overlay): p.read_bytes()
             for p in sorted(overlay.rglob("*")) if p.is_file()}
    files[target] = _merge(base, frag).encode()
    return files, created


def install(overlay: Path, home: Path) -> list[Path]:
    """Check, then install; returns the paths written (empty when everything was already there)."""
    files, created = plan(overlay, home)
    record = home / RECORD
    old = json.loads(record.read_text()) if record.is_file() else {}
    written = [p for p, data in files.items() if _write(p, data)]
    rel = sorted(str(p.relative_to(home)) for p in files if p != home / MESSAGES_XML)
    entry = {"files": rel, "created_messages_xml": bool(old.get("created_messages_xml") or created)}
    if old != entry:
        _write(record, (json.dumps(entry, indent=1) + "\n").encode())
        written.append(record)
    return written


def remove(home: Path) -> list[Path]:
    """Undo install; returns the paths removed or rewritten."""
    _tree(home)
    record = home / RECORD
    if not record.is_file():
        return []
    entry = json.loads(record.read_text())
    changed = []
    for rel in entry["files"]:
        p = home / rel
        if p.is_file():
            p.unlink()
            changed.append(p)
            d = p.parent
            while d != home and d.is_dir() and not any(d.iterdir()):
                d.rmdir()
                d = d.parent
    target = home / MESSAGES_XML
    if target.is_file():
        text = _strip_ours(target.read_text())
        src = home / PPRZLINK_XML
        if entry.get("created_messages_xml") and src.is_file() and text == src.read_text():
            target.unlink()
        else:
            target.write_text(text)
        changed.append(target)
    record.unlink()
    changed.append(record)
    return changed


def airframe_lines(overlay: Path) -> str:
    tele = [name for name, _, _ in _fragment(overlay).get("telemetry", []) if name == "RL_STATUS"]
    plans = sorted((overlay / "conf" / "flight_plans").glob("airflow_oa_*.xml"))  # the task's (codegen.render)
    plan = plans[0].name if plans else "airflow_oa_training.xml"
    return "\n".join([
        "Add to the airframe file (docs/paparazzi.md):",
        '  <module name="airflow_oa">',
        '    <define name="AIRFLOW_OA_LOG_PATH" value="\\"/data/ftp/internal_000/airflow_oa\\""/>',
        "  </module>",
        "to the telemetry file, in the mode you fly:",
        *[f'  <message name="{t}" period="0.5"/>' for t in tele],
        f"and use the flight plan conf/flight_plans/{plan} (set lat0/lon0).",
    ])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen.paparazzi_install",
                                 description="Install the rendered airflow_oa overlay into a Paparazzi tree "
                                             "(files + conf/messages.xml), check only, or remove it.")
    ap.add_argument("command", choices=["install", "check", "remove"])
    ap.add_argument("--overlay", default="build/bebop/overlay", help="the rendered overlay (make module)")
    ap.add_argument("--home", required=True, help="the Paparazzi tree (PAPARAZZI_HOME)")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    overlay, home = Path(args.overlay), Path(args.home)
    try:
        if args.command == "check":
            plan(overlay, home)
            print(f"ok: the overlay's messages merge into {home / MESSAGES_XML}")
        elif args.command == "install":
            written = install(overlay, home)
            print(f"installed into {home}: {len(written)} file(s) written" +
                  (" (already installed: nothing changed)" if not written else ""))
            print(airframe_lines(overlay))
        else:
            removed = remove(home)
            print(f"removed from {home}: {len(removed)} file(s)" if removed else
                  f"nothing to remove: {home / RECORD} does not exist")
    except InstallError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
