"""The one declaration of the episode/measurement log columns.

The C logger (generated from this list), the simulator's measurement flights
and every Python reader use these names in this order. Units follow the
paper: body frame z down, heights up positive (SPEC of the repo: docs/method.md).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Column:
    name: str
    ctype: str  # "uint32", "int32" or "float"
    unit: str
    doc: str


COLUMNS: tuple[Column, ...] = (
    Column("tick", "uint32", "1/512 s", "control-loop tick since module start"),
    Column("episode", "uint32", "-", "episode number (0 before the first)"),
    Column("phase", "int32", "-", "episode state-machine phase (codegen.protocol.Phase)"),
    Column("z", "float", "m", "height above the obstacle from the positioning system, up positive"),
    Column("vz", "float", "m/s", "vertical speed, up positive"),
    Column("u", "float", "m/s", "body speed x"),
    Column("v", "float", "m/s", "body speed y"),
    Column("w", "float", "m/s", "body speed z (down positive)"),
    Column("phi", "float", "rad", "roll"),
    Column("theta", "float", "rad", "pitch"),
    Column("psi", "float", "rad", "yaw"),
    Column("p", "float", "rad/s", "body rate x"),
    Column("q", "float", "rad/s", "body rate y"),
    Column("r", "float", "rad/s", "body rate z"),
    Column("acc_x", "float", "m/s^2", "accelerometer specific force x"),
    Column("acc_y", "float", "m/s^2", "accelerometer specific force y"),
    Column("acc_z", "float", "m/s^2", "accelerometer specific force z (about -9.81 at hover)"),
    Column("rpm_1", "float", "rpm", "rotor 1 speed"),
    Column("rpm_2", "float", "rpm", "rotor 2 speed"),
    Column("rpm_3", "float", "rpm", "rotor 3 speed"),
    Column("rpm_4", "float", "rpm", "rotor 4 speed"),
    Column("f_ext_z", "float", "N/kg", "state signal F_ext,z/m (Eq 12 estimate, or injected in paper mode)"),
    Column("state", "int32", "-", "RL state index bin*3 + prev_action (-1 when the agent is inactive)"),
    Column("action", "int32", "-", "action code chosen this tick (0 none/frozen, 1 no-action, 2 save, 3 hover, 4 aborted)"),
    Column("explore", "int32", "-", "0 greedy, 1 episode-long exploratory, 2 eps-greedy"),
    Column("vz_cmd", "float", "m/s", "vertical speed command to guidance, up positive"),
    Column("throttle_cmd", "float", "-", "direct throttle command in [0, 1] (save), else -1"),
    # the other estimates (Eq 13-17; 0 in paper mode and in the fixed core), after the older layout's
    # columns: readers select by name, so a log without them still reads
    Column("f_ext_x", "float", "N/kg", "F_ext,x/m estimate (Eq 13)"),
    Column("f_ext_y", "float", "N/kg", "F_ext,y/m estimate (Eq 14)"),
    Column("tau_x", "float", "rad/s^2", "external roll torque per roll inertia estimate (Eq 15)"),
    Column("tau_y", "float", "rad/s^2", "external pitch torque per pitch inertia estimate (Eq 16)"),
    Column("tau_z", "float", "rad/s^2", "external yaw torque per yaw inertia estimate (Eq 17)"),
)

NAMES: tuple[str, ...] = tuple(c.name for c in COLUMNS)
