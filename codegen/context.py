"""The one rendering context of the templates under codegen/templates/overlay/.

build_context(params) gathers the profile, the log columns, the messages, the
protocol enums and the constants derived from them (codegen.derived, written as
C float literals with flit), and merges in codegen.paparazzi_context's
extra_context (the Paparazzi-side templates' names). The layers: derived <-
module_config <- paparazzi_context <- context <- render, each importing only
downwards.
"""
from __future__ import annotations

from fractions import Fraction
from typing import Any

from codegen.columns import COLUMNS
from codegen.config_hash import WIRE, hashed
from codegen.crc32 import crc32_table
from codegen.derived import derived, flit
from codegen.messages import ACK_REASONS, HEADER_BYTES, MESSAGES, PPRZ_TYPES
from codegen.paparazzi_context import extra_context
from codegen.protocol import (ACTION_INDEX, INDEX_ACTION, LOG_INDEX_NONE, PROTOCOL_VERSION, Action, CommandMode,
                              Outcome, Phase, StatusFlag)


#: decimal exponents s of the logger's 10^s table (float32: 8 - d10, d10 in -45..38)
POW10_MIN, POW10_MAX = -31, 54


def pow10_table() -> list[dict[str, int]]:
    """10^s ~= T * 2^B with T in [2^31, 2^32), exact rounding (for the CSV float formatter)."""
    rows = []
    for s_ in range(POW10_MIN, POW10_MAX + 1):
        v = Fraction(10) ** s_
        b = (v.numerator.bit_length() - v.denominator.bit_length()) - 32
        while Fraction(2) ** (b + 32) <= v:
            b += 1
        while Fraction(2) ** (b + 31) > v:
            b -= 1
        t = round(v / Fraction(2) ** b)
        if t == 2**32:
            t //= 2
            b += 1
        rows.append({"s": s_, "t": t, "b": b})
    return rows


def _message_layout(msg) -> dict[str, Any]:
    """Byte offsets of the fields of a message payload (after the 4 header bytes): fixed_bytes
    counts every byte but the array's elements; a field after the (one) variable array has a C
    expression for its offset (after AOA_N_STATES elements); array_end is the offset just past
    the array's count byte, tail_bytes the bytes of the fields after the array."""
    off, tail, array_end = HEADER_BYTES, None, None
    fields = []
    for f in msg.fields:
        size = PPRZ_TYPES[f.base][1]
        where = off if tail is None else f"({off}u + AOA_N_STATES)"
        fields.append({"name": f.name, "type": f.base, "offset": where, "size": size, "array": f.is_array})
        if f.is_array:
            if tail is not None:
                raise ValueError(f"{msg.name}: at most one variable array")
            array_end, tail = off + 1, 0
        elif tail is not None:
            tail += size
        off += 1 if f.is_array else size
    return {"name": msg.name, "id": msg.id, "fields": fields, "fixed_bytes": off,
            "array_end": off if array_end is None else array_end, "tail_bytes": tail or 0}


#: C expression of each log column in aoa_step (in: sensors, m: the instance)
RECORD_EXPR: dict[str, str] = {
    "tick": "m->tick", "episode": "m->episode", "phase": "m->phase",
    "z": "in->z", "vz": "in->vz", "u": "in->u", "v": "in->v", "w": "in->w",
    "phi": "in->phi", "theta": "in->theta", "psi": "in->psi",
    "p": "in->p", "q": "in->q", "r": "in->r",
    "acc_x": "in->acc_x", "acc_y": "in->acc_y", "acc_z": "in->acc_z",
    "rpm_1": "in->rpm[0]", "rpm_2": "in->rpm[1]", "rpm_3": "in->rpm[2]", "rpm_4": "in->rpm[3]",
    "f_ext_z": "m->f_ext_z", "state": "m->state", "action": "m->action", "explore": "m->explore",
    "vz_cmd": "m->cmd.vz_sp", "throttle_cmd": "m->cmd.throttle",
    "f_ext_x": "m->f_ext_x", "f_ext_y": "m->f_ext_y", "tau_x": "m->tau_x", "tau_y": "m->tau_y", "tau_z": "m->tau_z",
}


def build_context(params, messages=MESSAGES, paparazzi: str = "master", numeric: str = "float") -> dict[str, Any]:
    """messages: codegen.messages.MESSAGES, or with_ids(...) of it; paparazzi: the target tree
    (codegen.paparazzi_context.TARGETS); numeric: "float" or "fixed" (codegen.fixedpoint)."""
    from codegen.fixedpoint import formats
    d = derived(params)
    policy = _message_layout(next(m for m in messages if m.name == "RL_POLICY"))
    policy["total_bytes"] = policy["fixed_bytes"] + d["n_states"]
    ctx: dict[str, Any] = {
        "params": params,
        "columns": COLUMNS,
        "messages": {m.name: m for m in messages},
        "policy_layout": policy,
        "ack_reasons": ACK_REASONS,
        "actions": list(Action),
        "action_index": {int(a): i for a, i in ACTION_INDEX.items()},
        "index_action": [int(a) for a in INDEX_ACTION],
        "phases": list(Phase),
        "outcomes": list(Outcome),
        "command_modes": list(CommandMode),
        "status_flags": list(StatusFlag),
        "log_index_none": LOG_INDEX_NONE,
        "crc32_table": crc32_table(),
        "protocol_version": PROTOCOL_VERSION,
        # the configuration hash's list (names and types only: the C file is the same for every profile)
        "config_hash": [{"c_name": h.c_name, "wire": h.wire, "ctype": WIRE[h.wire][1]} for h in hashed(params)],
        # the fixed core hashes its real tunables as its int32s (codegen.config_hash numeric="fixed")
        "config_hash_pairs": [({"c_name": h.c_name, "ctype": WIRE[h.wire][1]},
                               {"c_name": hf.c_name, "ctype": WIRE[hf.wire][1]})
                              for h, hf in zip(hashed(params), hashed(params, "fixed"))],
        "numeric": numeric, "qf": formats(params),
        "d": d,
        "lit": {"rpm_to_rad": flit(d["rpm_to_rad"])},   # the one derived literal a template writes
        "ctype": {"uint32": "uint32_t", "int32": "int32_t", "float": "aoa_real"},
        "record_expr": RECORD_EXPR,
        "pow10": pow10_table(), "pow10_min": POW10_MIN,
    }
    missing = [c.name for c in COLUMNS if c.name not in RECORD_EXPR]
    if missing:
        raise ValueError(f"log column(s) {missing} have no C expression; add them to "
                         "codegen.context.RECORD_EXPR")
    extra = extra_context(params, messages, paparazzi)
    clash = set(extra) & set(ctx)
    if clash:
        raise ValueError(f"codegen.paparazzi_context.extra_context redefines {sorted(clash)}")
    ctx.update(extra)
    return ctx
