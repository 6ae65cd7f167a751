"""The Paparazzi side of the rendering context, and pprzlink-style C headers.

`extra_context(params)` returns one name, ``pprz``, merged into the context of
every template under codegen/templates/overlay/ (see codegen/context.py). It
holds what the Paparazzi templates (module XML, messages fragment, flight
plan, glue C) need beyond the core's context: the module's tunables
(codegen.module_config, for the XML doc), its GCS settings, the messages grouped by pprzlink class
with their C types, the list of generated C sources for the module's makefile
section, and the flight-plan numbers. Everything is derived from codegen's
declarations (codegen.messages, the profile), so nothing is written twice.

`pprzlink_headers()` renders what pprzlink's C generator would produce for the
module's messages (send prototypes, message ids, payload getters), so the glue
can be compiled outside a Paparazzi tree against paparazzi_api/:

    python -m codegen.paparazzi_context --pprzlink-out build/bebop/gen
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from codegen.columns import NAMES as COLUMN_NAMES
from codegen.messages import HEADER_BYTES, MESSAGES, PPRZ_TYPES, Message
from codegen.module_config import defines

MODULE = "airflow_oa"
#: module directory under sw/airborne/modules/
MODULE_DIR = "airflow_oa"
TEMPLATE_ROOT = Path(__file__).resolve().parent / "templates" / "overlay"
SOURCE_DIR = Path("sw") / "airborne" / "modules" / MODULE_DIR

#: log drain frequency [Hz]: freq/LOG_FREQ rows per write, well inside the core's ring
LOG_FREQ = 4

#: pprzlink msg_class ids as in Paparazzi's conf/messages.xml
MSG_CLASS_IDS = {"telemetry": 1, "datalink": 2}

#: pprzlink field type -> C type
C_TYPES = {"uint8": "uint8_t", "int8": "int8_t", "uint16": "uint16_t", "int16": "int16_t",
           "uint32": "uint32_t", "int32": "int32_t", "float": "float"}


@dataclass(frozen=True)
class Setting:
    """A GCS setting (<dl_setting>) on a global variable of the glue."""
    var: str
    ctype: str
    init: str         # C initialiser (a Define name or literal)
    min: str
    max: str
    step: str
    shortname: str
    unit: str = ""
    values: str = ""  # e.g. "OFF|ON"
    doc: str = ""


def _settings() -> tuple[Setting, ...]:
    return (
        Setting("airflow_oa_enabled", "uint8_t", "AIRFLOW_OA_ENABLED", "0", "1", "1", "enabled",
                values="OFF|ON", doc="0: never touch vertical guidance (the flight plan keeps it)"),
        Setting("airflow_oa_log_enabled", "uint8_t", "AIRFLOW_OA_LOG_ENABLED", "0", "1", "1", "log",
                values="OFF|ON", doc="write the episode CSV logs"),
        Setting("airflow_oa_obstacle_height", "float", "AIRFLOW_OA_OBSTACLE_HEIGHT", "-2.0", "2.0", "0.01",
                "obstacle_z", unit="m", doc="ENU height of the obstacle surface"),
    )


def _fields(msg: Message) -> list[dict[str, Any]]:
    out = []
    for f in msg.fields:
        out.append({"name": f.name, "type": f.type, "base": f.base, "ctype": C_TYPES[f.base],
                    "is_array": f.is_array, "unit": f.unit, "doc": f.doc, "enum": f.values})
    return out


def _msg(msg: Message) -> dict[str, Any]:
    return {"name": msg.name, "id": msg.id, "msg_class": msg.msg_class, "doc": msg.doc,
            "link": msg.link, "fields": _fields(msg)}


def _module_files(ext: str) -> list[str]:
    """Names of the module's .c or .h files, rendered (*.j2) or copied."""
    d = TEMPLATE_ROOT / SOURCE_DIR
    if not d.is_dir():
        return []
    return sorted({p.name.removesuffix(".j2") for p in [*d.glob(f"*{ext}.j2"), *d.glob(f"*{ext}")]})


def generated_sources() -> list[str]:
    """File names of every .c of the module (the makefile section lists them all)."""
    return _module_files(".c")


def generated_headers() -> list[str]:
    return _module_files(".h")


def extra_context(params) -> dict[str, Any]:
    """The Paparazzi templates' names, all under one key ``pprz``."""
    ep, gd = params.episode, params.guidance
    classes = []
    for cls in ("telemetry", "datalink"):
        msgs = [_msg(m) for m in MESSAGES if m.msg_class == cls]
        if msgs:
            classes.append({"name": cls, "id": MSG_CLASS_IDS[cls], "messages": msgs})
    return {"pprz": {
        "module": MODULE,
        "dir": MODULE_DIR,
        "freq": ep.freq,
        "log_freq": LOG_FREQ,
        "episode_column": COLUMN_NAMES.index("episode"),
        "defines": defines(params),
        "settings": _settings(),
        "msg_classes": classes,
        "telemetry": [_msg(m) for m in MESSAGES if m.msg_class == "telemetry"],
        "datalink": [_msg(m) for m in MESSAGES if m.msg_class == "datalink"],
        "sources": generated_sources(),
        "headers": generated_headers(),
        "flight_plan": {
            "start_height": float(ep.start_height),
            "init_hover_time": float(ep.init_hover_time),
            "descent_speed": float(gd.descent_speed),
            "vehicle": params.vehicle.name,
        },
    }}


# --------------------------------------------------------------------------
# pprzlink-style C headers for building the glue outside a Paparazzi tree
# --------------------------------------------------------------------------

def _send_proto(msg: Message) -> str:
    args = ["struct transport_tx *trans", "struct link_device *dev", "uint8_t ac_id"]
    for f in msg.fields:
        c = C_TYPES[f.base]
        if f.is_array:
            args += [f"uint8_t nb_{f.name}", f"{c} *_{f.name}"]
        else:
            args.append(f"{c} *_{f.name}")
    return f"extern void pprz_msg_send_{msg.name}({', '.join(args)});"


def _getters(msg: Message) -> list[str]:
    lines, off = [], HEADER_BYTES
    for f in msg.fields:
        c = C_TYPES[f.base]
        size = PPRZ_TYPES[f.base][1]
        if f.is_array:
            lines += [
                f"static inline uint8_t pprzlink_get_{msg.name}_{f.name}_length(void *_payload)",
                f"{{ return ((uint8_t *)_payload)[{off}]; }}",
                f"static inline {c} *pprzlink_get_DL_{msg.name}_{f.name}(uint8_t *_payload)",
                f"{{ return ({c} *)(void *)(_payload + {off + 1}); }}",
                f"#define DL_{msg.name}_{f.name}_length(_payload) pprzlink_get_{msg.name}_{f.name}_length(_payload)",
                f"#define DL_{msg.name}_{f.name}(_payload) pprzlink_get_DL_{msg.name}_{f.name}(_payload)",
            ]
            off += 1  # variable arrays come last
        else:
            lines += [
                f"static inline {c} pprzlink_get_DL_{msg.name}_{f.name}(uint8_t *_payload)",
                f"{{ {c} v; memcpy(&v, _payload + {off}, {size}); return v; }}",
                f"#define DL_{msg.name}_{f.name}(_payload) pprzlink_get_DL_{msg.name}_{f.name}(_payload)",
            ]
            off += size
    return lines


def pprzlink_headers(messages: tuple[Message, ...] = MESSAGES) -> dict[str, str]:
    """pprzlink/messages.h (telemetry) and pprzlink/dl_protocol.h (datalink) for the module's messages.

    Same names and signatures as pprzlink v2's C generator (pprz_msg_send_<MSG>,
    PPRZ_MSG_ID_<MSG>, DL_<MSG>, DL_<MSG>_<field>(payload)); the payload offsets
    follow codegen.messages (4 header bytes, then the fields packed in order).
    """
    guard = "This file is generated by codegen.paparazzi_context from codegen/messages.py. Do not edit."
    tele = [f"/* {guard} */", "#ifndef PPRZLINK_MESSAGES_H", "#define PPRZLINK_MESSAGES_H", "",
            "#include <stdint.h>", '#include "pprzlink/pprzlink_device.h"',
            '#include "pprzlink/pprzlink_transport.h"', ""]
    dl = [f"/* {guard} */", "#ifndef PPRZLINK_DL_PROTOCOL_H", "#define PPRZLINK_DL_PROTOCOL_H", "",
          "#include <stdint.h>", "#include <string.h>", '#include "pprzlink/pprzlink_device.h"',
          '#include "pprzlink/pprzlink_transport.h"', ""]
    tele.append(f"#define DL_telemetry_CLASS_ID {MSG_CLASS_IDS['telemetry']}")
    dl.append(f"#define DL_datalink_CLASS_ID {MSG_CLASS_IDS['datalink']}")
    for m in messages:
        out = tele if m.msg_class == "telemetry" else dl
        out += ["", f"/* {m.name}: {m.doc} */", f"#define DL_{m.name} {m.id}", f"#define PPRZ_MSG_ID_{m.name} {m.id}",
                _send_proto(m)]
        out += _getters(m)
    tele += ["", "#endif /* PPRZLINK_MESSAGES_H */", ""]
    dl += ["", "#endif /* PPRZLINK_DL_PROTOCOL_H */", ""]
    return {"pprzlink/messages.h": "\n".join(tele), "pprzlink/dl_protocol.h": "\n".join(dl)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen.paparazzi_context",
                                 description="Write pprzlink-style C headers for the module's messages "
                                             "(to build the glue against paparazzi_api/ outside Paparazzi).")
    ap.add_argument("--pprzlink-out", required=True, metavar="DIR",
                    help="directory that receives pprzlink/messages.h and pprzlink/dl_protocol.h")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    root = Path(args.pprzlink_out)
    for rel, text in pprzlink_headers().items():
        dest = root / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        data = text.encode()
        if not dest.is_file() or dest.read_bytes() != data:
            dest.write_bytes(data)
        print(dest)
    return 0


if __name__ == "__main__":
    sys.exit(main())
