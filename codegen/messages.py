"""The one declaration of the module's Paparazzi/Ivy messages.

From this list codegen renders the pprzlink messages fragment (XML), the C
uplink parser and telemetry senders, and the harness builds its Ivy encoder
and decoder. Field types are pprzlink's. The binary layout is pprzlink v2's
datalink payload as Paparazzi hands it to a module's datalink callback:
byte 0 sender id, byte 1 receiver id, byte 2 class/component, byte 3 message
id, then the fields packed little-endian in order; a variable array is a
uint8 length followed by its elements. On the Ivy bus a message is one ASCII
line, fields separated by spaces, arrays comma-separated.
"""
from __future__ import annotations

from dataclasses import dataclass

#: pprzlink type name -> (struct format char, size in bytes)
PPRZ_TYPES: dict[str, tuple[str, int]] = {
    "uint8": ("B", 1), "int8": ("b", 1), "uint16": ("H", 2), "int16": ("h", 2),
    "uint32": ("I", 4), "int32": ("i", 4), "float": ("f", 4),
}

HEADER_BYTES = 4  # sender, receiver, class/component, msg id (pprzlink v2)


@dataclass(frozen=True)
class MsgField:
    name: str
    type: str          # pprzlink scalar type, or "<type>[]" / "<type>[N]" for arrays
    unit: str = ""
    doc: str = ""
    values: str = ""   # pprzlink "values" attribute (enum names, '|' separated)

    @property
    def base(self) -> str:
        return self.type.split("[", 1)[0]

    @property
    def is_array(self) -> bool:
        return "[" in self.type


@dataclass(frozen=True)
class Message:
    name: str
    id: int
    msg_class: str     # "telemetry" or "datalink"
    doc: str
    fields: tuple[MsgField, ...]
    link: str = ""     # datalink: "forwarded" (through the ground link agent)


ACK_REASONS: tuple[str, ...] = (
    "OK", "WRONG_AC_ID", "BAD_LENGTH", "BAD_COUNT", "BAD_ACTION", "STALE_SEQUENCE",
    "BAD_FLOAT", "BAD_MSG_ID", "BUSY", "MALFORMED",
)

#: ids that stock pprzlink leaves free in each class (message_definitions/v1.0/messages.xml of
#: paparazzi/pprzlink, commit 01ef108; commit 968fe0c agrees from 172 on): the module's messages
#: take free ones, so messages_airflow_oa.xml merges into a stock conf/messages.xml
PPRZLINK_FREE_IDS: dict[str, frozenset[int]] = {
    "telemetry": frozenset([95, 135, 139, 158, 172, *range(181, 193), 194, 195, 196, 199, 212]),
    "datalink": frozenset(range(1, 256)) - frozenset([*range(1, 18), *range(20, 36), 40, *range(50, 58), 60,
                                                       96, 97, 100, 101, *range(149, 160)]),
}

MESSAGES: tuple[Message, ...] = (
    Message("RL_EPISODE", 181, "telemetry", "one finished episode (sent once at its end)", (
        MsgField("episode", "uint16", "", "episode number"),
        MsgField("outcome", "uint8", "", "how it ended", "RUNNING|CORRECT_SAVE|FALSE_SAVE|CRASH|TIMEOUT|ABORTED"),
        MsgField("ticks", "uint16", "1/512 s", "episode length"),
        MsgField("z_end", "float", "m", "height at the end"),
        MsgField("policy_seq", "uint16", "", "sequence number of the policy flown"),
        MsgField("log_index", "uint16", "", "log file number: episode log is ep<log_index>.csv; "
                 "0 (codegen.protocol.LOG_INDEX_NONE): the log could not be written"),
    )),
    Message("RL_STATUS", 182, "telemetry", "module status, periodic", (
        MsgField("phase", "uint8", "", "episode state machine phase",
                 "IDLE|INIT|WAIT_POLICY|DESCEND|ACTIVE|HOVERING|SAVING|RETURN"),
        MsgField("episode", "uint16"),
        MsgField("f_ext_z", "float", "N/kg", "state signal"),
        MsgField("state", "int8", "", "RL state index, -1 inactive"),
        MsgField("k_over_m", "float", "(m/s^2)/(rad/s)^2", "rotor gain from the initialisation"),
        MsgField("log_errors", "uint16", "", "failed or short log writes"),
        MsgField("log_dropped", "uint32", "", "log rows lost to a full ring buffer"),
        MsgField("uplink_rejected", "uint16", "", "rejected RL_POLICY messages"),
        MsgField("flags", "uint8", "", "sensor checks (codegen.protocol.StatusFlag): bit 0 profile k/m kept, "
                 "bit 1 height rejected, bit 2 height frozen"),
    )),
    Message("RL_POLICY_ACK", 183, "telemetry", "answer to an RL_POLICY", (
        MsgField("seq", "uint16", "", "sequence number of the RL_POLICY answered"),
        MsgField("reason", "uint8", "", "0 accepted, else why it was rejected", "|".join(ACK_REASONS)),
    )),
    Message("RL_POLICY", 240, "datalink", "the policy for the next episode, sent by the ground critic", (
        MsgField("ac_id", "uint8", "", "aircraft id"),
        MsgField("seq", "uint16", "", "sequence number, increases with every new policy"),
        MsgField("episode", "uint16", "", "episode this policy is for"),
        MsgField("flags", "uint8", "", "bit 0: evaluation (greedy, no exploring start)"),
        MsgField("eps_step", "float", "", "per-tick eps-greedy probability"),
        MsgField("explore", "uint32", "", "bit s set: policy[s] is an episode-long exploratory action"),
        MsgField("policy", "uint8[]", "", "action code (1 no-action, 2 save, 3 hover) per state s = bin*3 + prev"),
    ), link="forwarded"),
)


def message(name: str) -> Message:
    for m in MESSAGES:
        if m.name == name:
            return m
    raise KeyError(f"no message {name!r}; known: {', '.join(m.name for m in MESSAGES)}")
