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
module's messages, laid out as it lays them out (send prototypes and message ids
under DOWNLINK, payload getters), so the glue can be compiled outside a
Paparazzi tree against paparazzi_api/:

    python -m codegen.paparazzi_context --pprzlink-out build/bebop/gen
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from codegen.columns import NAMES as COLUMN_NAMES
from codegen.derived import LOG_RING, derived
from codegen.messages import DOWNLINK_SIGN_LINK, MESSAGES, PPRZ_TYPES, SIGNATURE_FIELDS, STEPS_PER_PART, Message
from codegen.module_config import defines, wall_edge_distance
from codegen.obstacle_law import ceiling_height

MODULE = "airflow_oa"
#: module directory under sw/airborne/modules/
MODULE_DIR = "airflow_oa"
TEMPLATE_ROOT = Path(__file__).resolve().parent / "templates" / "overlay"
SOURCE_DIR = Path("sw") / "airborne" / "modules" / MODULE_DIR

#: log drain frequency [Hz]: freq/LOG_FREQ rows per write, well inside the core's ring
LOG_FREQ = 4
#: RL_STATUS period in the rendered telemetry file [s]
STATUS_PERIOD = 0.5

#: The Paparazzi names the overlay uses that differ between the supported trees: current master
#: and the 5.x series the paper flew (5.13, section VI.A.1). docs/paparazzi_versions.md says how each
#: was checked; tests/test_paparazzi_names.py keeps each target's rendering free of the other's.
TARGETS: dict[str, dict[str, str]] = {
    "master": {
        "abi_h": "modules/core/abi.h", "gps_h": "modules/gps/gps.h",
        "datalink_h": "modules/datalink/datalink.h", "downlink_h": "modules/datalink/downlink.h",
        "telemetry_h": "modules/datalink/telemetry.h",
        "imu_accel": "IMU_ACCEL", "msg_size": "DATALINK_MSG_SIZE", "v_mode": "guidance_v.mode",
        "set_z": "guidance_v_set_z", "set_vz": "guidance_v_set_vz", "set_th": "guidance_v_set_th", "set_cast": "",
        "climb_vspeed": "nav.climb_vspeed", "descend_vspeed": "nav.descend_vspeed",
        "autopilot_h": "autopilot.h", "ap_mode": "autopilot_get_mode()",
        "electrical_h": "modules/energy/electrical.h",
        "flight_plan_h": "modules/nav/common_flight_plan.h",
        "waypoints_h": "modules/nav/waypoints.h",  # waypoint_set_alt / _set_enu / _get_alt (a task's plan)
        "nav_guided": "1",  # the Episodes block's navigation runs NAV_VERTICAL_MODE_GUIDED
        "ext_pose": "1",    # ins_ext_pose (EXTERNAL_POSE) as a height source besides gps_datalink
        # @: any module providing it; @ins: gps_datalink + an INS, or ins_ext_pose (no GPS module)
        "depends": "guidance_rotorcraft,@imu,@ins",
    },
    "v5": {
        "abi_h": "subsystems/abi.h", "gps_h": "subsystems/gps.h",
        "datalink_h": "subsystems/datalink/datalink.h", "downlink_h": "subsystems/datalink/downlink.h",
        "telemetry_h": "subsystems/datalink/telemetry.h",
        "imu_accel": "IMU_ACCEL_INT32", "msg_size": "MSG_SIZE", "v_mode": "guidance_v_mode",
        "set_z": "guidance_v_set_guided_z", "set_vz": "guidance_v_set_guided_vz",
        "set_th": "guidance_v_set_guided_th", "set_cast": "(void)",  # they return whether GUIDED took it
        "climb_vspeed": "nav_climb_vspeed", "descend_vspeed": "nav_descend_vspeed",
        "autopilot_h": "firmwares/rotorcraft/autopilot.h", "ap_mode": "autopilot_mode",
        "electrical_h": "subsystems/electrical.h",
        "flight_plan_h": "subsystems/navigation/common_flight_plan.h",
        "waypoints_h": "subsystems/navigation/waypoints.h",  # the same names as master's (5.8 and later)
        "nav_guided": "",  # 5.x: the module switches guidance_v to GUIDED, under the same rule
        "ext_pose": "",    # 5.x has no ins_ext_pose: gps_datalink only
        "depends": "",  # imu and gps are subsystems in 5.x, not modules a module can depend on
    },
}

#: the flight plan of each task (conf/flight_plans/<name>.xml): codegen renders the one of the
#: profile's task, the only one the rendered module can fly (docs/flight_plans.md)
FLIGHT_PLANS = {"ground": "airflow_oa_training", "ceiling": "airflow_oa_ceiling", "wall": "airflow_oa_wall"}
#: the wall task's flight height (ENU, m): a choice, out of the ground's effect (Eq 18) and below
#: the arena's land height
WALL_FLIGHT_HEIGHT = 1.5


def task_context(params) -> dict[str, Any]:
    """The task's numbers for the flight plan and the glue: the obstacle, its default position,
    the start point (the start distance from it), the approach direction."""
    tk, ep, fl = params.task, params.episode, params.flight
    out: dict[str, Any] = {"obstacle": tk.obstacle, "heading": float(tk.heading), "z_ge": float(ep.z_ge),
                           "z_term": float(ep.z_term)}
    if tk.obstacle == "ceiling":
        ceiling = ceiling_height(params)
        start = round(ceiling - ep.start_height, 3)
        low = round(ceiling - fl.climb_height_max, 3)   # a save descends until this far below the ceiling
        if not min(start, low) > ep.z_ge:
            raise ValueError(f"ceiling task: the start point would be {start} m high and a save would descend to "
                             f"{low} m (ceiling.height {ceiling} m - episode.start_height {ep.start_height} m, - "
                             f"flight.climb_height_max {fl.climb_height_max} m), inside the ground's effect "
                             f"(episode.z_ge {ep.z_ge} m); raise ceiling.height or lower those distances")
        out.update(ceiling_height=ceiling, start_height=start)
    elif tk.obstacle == "wall":
        h = math.radians(tk.heading)
        wall = wall_edge_distance(params)
        sx, sy = (wall - ep.start_height) * math.cos(h), (wall - ep.start_height) * math.sin(h)
        if not (fl.arena_x_min <= sx <= fl.arena_x_max and fl.arena_y_min <= sy <= fl.arena_y_max):
            raise ValueError(f"wall task: the start point ({sx:.2f}, {sy:.2f}) m, episode.start_height "
                             f"{ep.start_height} m from the arena's edge along task.heading {tk.heading} deg, is "
                             f"outside the arena; lower the start height or enlarge flight.arena_*")
        out.update(wall_distance=wall, flight_height=WALL_FLIGHT_HEIGHT, psi_deg=round(90.0 - tk.heading, 6),
                   start_x=round(sx, 3) + 0.0, start_y=round(sy, 3) + 0.0,  # + 0.0: no "-0.0"
                   wall_x=round(wall * math.cos(h), 3) + 0.0, wall_y=round(wall * math.sin(h), 3) + 0.0)
    return out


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


def _task_settings(params) -> tuple[Setting, ...]:
    """Where the obstacle is: the ground's surface height, the ceiling's height, or the wall's
    heading and distance (module_config.task_defines: their airframe defines)."""
    obstacle = params.task.obstacle
    if obstacle == "ceiling":
        return (Setting("airflow_oa_ceiling_height", "float", "AIRFLOW_OA_CEILING_HEIGHT", "0.5", "10.0", "0.01",
                        "ceiling_z", unit="m", doc="ENU height of the ceiling; distance = this - ENU z"),)
    if obstacle == "wall":
        return (Setting("airflow_oa_wall_heading", "float", "AIRFLOW_OA_WALL_HEADING", "-180.0", "180.0", "1.0",
                        "wall_hdg", unit="deg", doc="approach direction, from local east toward north (task.heading)"),
                Setting("airflow_oa_wall_distance", "float", "AIRFLOW_OA_WALL_DISTANCE", "0.0", "20.0", "0.01",
                        "wall_dist", unit="m", doc="the wall's plane, this far from the local origin along the "
                                                   "heading; distance = this - position . heading"))
    return (Setting("airflow_oa_obstacle_height", "float", "AIRFLOW_OA_OBSTACLE_HEIGHT", "-2.0", "2.0", "0.01",
                    "obstacle_z", unit="m", doc="ENU height of the obstacle surface"),)


def _settings(params) -> tuple[Setting, ...]:
    fl = params.flight
    return (
        Setting("airflow_oa_enabled", "uint8_t", "AIRFLOW_OA_ENABLED", "0", "1", "1", "enabled",
                values="OFF|ON", doc="0: never touch vertical guidance (the flight plan keeps it)"),
        Setting("airflow_oa_log_enabled", "uint8_t", "AIRFLOW_OA_LOG_ENABLED", "0", "1", "1", "log",
                values="OFF|ON", doc="write the episode CSV logs"),
        *_task_settings(params),
        Setting("airflow_oa_episode_budget", "uint16_t", f"{fl.episode_budget}u", "0", "65535", "1", "budget",
                doc="episodes per flight, then airflow_oa_episodes_finished() (0: no limit; flight.episode_budget)"),
        Setting("airflow_oa_no_position_timeout", "float", f"{fl.no_position_timeout!r}f", "0.05", "60", "0.05",
                "no_pos_s", unit="s", doc="give up after this long without a valid, fresh position"),
        Setting("airflow_oa_no_rpm_timeout", "float", f"{fl.no_rpm_timeout!r}f", "0.05", "60", "0.05",
                "no_rpm_s", unit="s", doc="give up after this long with every rotor speed 0"),
        Setting("airflow_oa_no_policy_timeout", "float", f"{fl.no_policy_timeout!r}f", "1", "600", "1",
                "no_policy_s", unit="s", doc="give up after this long at the start point without a policy"),
        Setting("airflow_oa_gave_up", "uint8_t", "AIRFLOW_OA_GAVE_UP_NO", "0", "3", "1", "gave_up",
                values="NO|POSITION|ROTORS|POLICY", doc="why the module gave up (AIRFLOW_OA_GAVE_UP_*; 0: it did not)"),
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


def extra_context(params, messages: tuple[Message, ...] = MESSAGES, paparazzi: str = "master") -> dict[str, Any]:
    """The Paparazzi templates' names, all under one key ``pprz``."""
    if paparazzi not in TARGETS:
        raise ValueError(f"paparazzi={paparazzi!r}: supported trees are {', '.join(TARGETS)}")
    ep, gd = params.episode, params.guidance
    classes = []
    for cls in ("telemetry", "datalink"):
        msgs = [_msg(m) for m in messages if m.msg_class == cls]
        if msgs:
            classes.append({"name": cls, "id": MSG_CLASS_IDS[cls], "messages": msgs})
    return {"pprz": {
        "module": MODULE,
        "dir": MODULE_DIR,
        "freq": ep.freq,
        "log_freq": LOG_FREQ,
        "status_period": STATUS_PERIOD,
        "episode_column": COLUMN_NAMES.index("episode"),
        "defines": defines(params),
        "settings": _settings(params),
        "msg_classes": classes,
        "telemetry": [_msg(m) for m in messages if m.msg_class == "telemetry"],
        "datalink": [_msg(m) for m in messages if m.msg_class == "datalink"],
        "target": {"name": paparazzi, **TARGETS[paparazzi]},
        "datalink_class_id": MSG_CLASS_IDS["datalink"],
        "sign_fields": [f.name for f in SIGNATURE_FIELDS],
        "steps_per_part": STEPS_PER_PART,
        "downlink_sign_link": DOWNLINK_SIGN_LINK,
        "sources": generated_sources(),
        # the log writer (a thread, files): only with the float core's log ring (the module XML)
        "log_sources": ["airflow_oa_log_writer.c"],
        "log_ring": LOG_RING,
        "steps_max": derived(params)["steps_max"],
        "headers": generated_headers(),
        "flight_plan": {
            "start_height": float(ep.start_height),
            "init_hover_time": float(ep.init_hover_time),
            "descent_speed": float(gd.descent_speed),
            "vehicle": params.vehicle.name,
            "arena": {k: float(getattr(params.flight, f"arena_{k}")) for k in ("x_min", "x_max", "y_min", "y_max")},
            "land_height": float(params.flight.land_height),
            "kill_height": float(params.flight.kill_height),
            "datalink_timeout": float(params.flight.datalink_timeout),
            "file": FLIGHT_PLANS[params.task.obstacle],
        },
        "task": task_context(params),
    }}


# --------------------------------------------------------------------------
# pprzlink-style C headers for building the glue outside a Paparazzi tree
# --------------------------------------------------------------------------

#: pprzlink protocol version -> bytes of its payload header (2.0: sender, receiver, class/component,
#: msg id; 1.0: sender, msg id)
PPRZLINK_HEADER_BYTES = {"2.0": 4, "1.0": 2}


def _send_args(msg: Message) -> list[str]:
    args = ["struct transport_tx *trans", "struct link_device *dev", "uint8_t ac_id"]
    for f in msg.fields:
        c = C_TYPES[f.base]
        if f.is_array:
            args += [f"uint8_t nb_{f.name}", f"{c} *_{f.name}"]
        else:
            args.append(f"{c} *_{f.name}")
    return args


def _getters(msg: Message, header: int) -> list[str]:
    lines, off = [], header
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


def _message_header(m: Message, header: int) -> str:
    """pprzlink/<class>/<MSG>.h as pprzlink's C generator lays it out: id and send function only
    with DOWNLINK (else a no-op under the generator's other name, so an unguarded send does not
    compile, as in a real tree), the payload getters always."""
    guard = f"_VAR_MESSAGES_{m.msg_class}_{m.name}_H_"
    args = _send_args(m)
    return "\n".join([
        f"/* {m.name}: {m.doc} (generated by codegen.paparazzi_context from codegen/messages.py) */",
        f"#ifndef {guard}", f"#define {guard}", "",
        "#include <stdint.h>", "#include <string.h>", '#include "pprzlink/pprzlink_device.h"',
        '#include "pprzlink/pprzlink_transport.h"', "",
        "#if DOWNLINK",
        f"#define DL_{m.name} {m.id}", f"#define PPRZ_MSG_ID_{m.name} {m.id}",
        f"extern void pprz_msg_send_{m.name}({', '.join(args)});",
        "#else",
        f"static inline void pprz_send_msg_{m.name}("
        + ", ".join(a + " __attribute__((unused))" for a in args) + ") {}",
        "#endif", "",
        *_getters(m, header), "",
        f"#endif /* {guard} */", ""])


#: datalink messages of the tree that the glue reads, besides its own: name -> the fields it reads,
#: in their order at the start of the payload (pprzlink master's messages.xml; EXTERNAL_POSE is what
#: ins_ext_pose takes from the motion capture, ac_id first). Written as stand-ins for building
#: outside Paparazzi only; in a tree pprzlink generates them with the rest.
TREE_DATALINK = {"EXTERNAL_POSE": (("ac_id", "uint8"),)}


def _tree_message_header(name: str, fields, header: int) -> str:
    guard = f"_VAR_MESSAGES_datalink_{name}_H_"
    lines = [f"/* {name}: the fields the glue reads (stand-in; codegen.paparazzi_context.TREE_DATALINK) */",
             f"#ifndef {guard}", f"#define {guard}", "", "#include <stdint.h>", "#include <string.h>", ""]
    off = header
    for fname, ftype in fields:
        c, size = C_TYPES[ftype], PPRZ_TYPES[ftype][1]
        lines += [f"static inline {c} pprzlink_get_DL_{name}_{fname}(uint8_t *_payload)",
                  f"{{ {c} v; memcpy(&v, _payload + {off}, {size}); return v; }}",
                  f"#define DL_{name}_{fname}(_payload) pprzlink_get_DL_{name}_{fname}(_payload)"]
        off += size
    return "\n".join([*lines, "", f"#endif /* {guard} */", ""])


def pprzlink_headers(messages: tuple[Message, ...] = MESSAGES, protocol: str = "2.0") -> dict[str, str]:
    """The module's messages as pprzlink's C generator writes them (gen_messages.py --lang C):
    pprzlink/messages.h and pprzlink/dl_protocol.h including pprzlink/<class>/<MSG>.h.

    Same names and signatures (pprz_msg_send_<MSG>, PPRZ_MSG_ID_<MSG>, DL_<MSG>,
    DL_<MSG>_<field>(payload), pprzlink_get_<MSG>_<array>_length), payload offsets after the
    header of the pprzlink protocol version (PPRZLINK_HEADER_BYTES).
    """
    if protocol not in PPRZLINK_HEADER_BYTES:
        raise ValueError(f"protocol={protocol!r}: pprzlink {' or '.join(PPRZLINK_HEADER_BYTES)}")
    header = PPRZLINK_HEADER_BYTES[protocol]
    note = "/* Generated by codegen.paparazzi_context (pprzlink {p} layout) from codegen/messages.py. */"
    out: dict[str, str] = {}
    for top, cls, guard in (("messages.h", "telemetry", "PPRZLINK_MESSAGES_H"),
                            ("dl_protocol.h", "datalink", "PPRZLINK_DL_PROTOCOL_H")):
        msgs = [m for m in messages if m.msg_class == cls]
        lines = [note.format(p=protocol), f"#ifndef {guard}", f"#define {guard}", ""]
        if protocol == "2.0":  # the 1.0 generator writes no class id
            lines += [f"#define DL_{cls}_CLASS_ID {MSG_CLASS_IDS[cls]}", ""]
        lines += [f'#include "{cls}/{m.name}.h"' for m in msgs]
        if cls == "datalink":
            lines += [f'#include "datalink/{n}.h"' for n in TREE_DATALINK]
        lines += ["", f"#endif /* {guard} */", ""]
        out[f"pprzlink/{top}"] = "\n".join(lines)
        for m in msgs:
            out[f"pprzlink/{cls}/{m.name}.h"] = _message_header(m, header)
    for n, fields in TREE_DATALINK.items():
        out[f"pprzlink/datalink/{n}.h"] = _tree_message_header(n, fields, header)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen.paparazzi_context",
                                 description="Write pprzlink-style C headers for the module's messages "
                                             "(to build the glue against paparazzi_api/ outside Paparazzi).")
    ap.add_argument("--pprzlink-out", required=True, metavar="DIR",
                    help="directory that receives pprzlink/messages.h and pprzlink/dl_protocol.h")
    ap.add_argument("--protocol", default="2.0", choices=sorted(PPRZLINK_HEADER_BYTES),
                    help="pprzlink protocol version of the payload layout")
    ap.add_argument("--msg-id", action="append", metavar="NAME=ID", help="as for python -m codegen generate")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    from codegen.messages import parse_id_options, with_ids
    try:
        messages = with_ids(parse_id_options(args.msg_id))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    root = Path(args.pprzlink_out)
    for rel, text in pprzlink_headers(messages, args.protocol).items():
        dest = root / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        data = text.encode()
        if not dest.is_file() or dest.read_bytes() != data:
            dest.write_bytes(data)
        print(dest)
    return 0


if __name__ == "__main__":
    sys.exit(main())
