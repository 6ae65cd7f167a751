"""Action codes, state indexing and episode phases shared by sim, C module and critic.

See docs/contracts.md. Codes follow the authors' original module.
"""
from __future__ import annotations

import enum

N_ACTIONS = 3
N_PREV = 3


class Action(enum.IntEnum):
    """Wire / log codes of the actions."""
    NONE = 0       # no decision this tick (agent inactive or frozen)
    NO_ACTION = 1  # follow the flight plan for one tick
    SAVE = 2       # full thrust for save_ticks, ends the episode
    HOVER = 3      # zero vertical speed for hover_ticks
    ABORTED = 4    # the safety controller ended the episode


class CommandMode(enum.IntEnum):
    """Vertical command the core hands to the glue (aoa_command_t.mode)."""
    NONE = 0      # module passive: flight plan / guidance default
    CLIMB = 1     # climb mode at vz_sp (up positive)
    HOVER = 2     # hold height z_sp
    THROTTLE = 3  # direct throttle in [0, 1]


#: column index of each action in Q tables and policies
ACTION_INDEX = {Action.NO_ACTION: 0, Action.SAVE: 1, Action.HOVER: 2}
INDEX_ACTION = (Action.NO_ACTION, Action.SAVE, Action.HOVER)


class Phase(enum.IntEnum):
    """Episode state machine of the on-board module (owned by the safety controller)."""
    IDLE = 0        # before rotor-gain initialisation / not armed
    INIT = 1        # 2 s hover, rotor-gain initialisation (Eq 10)
    WAIT_POLICY = 2 # hovering at the start point until a valid policy arrives
    DESCEND = 3     # flight-plan descent, agent not yet initialised (z > z_expl)
    ACTIVE = 4      # agent deciding every tick
    HOVERING = 5    # agent frozen in a hover action
    SAVING = 6      # agent frozen in a save action
    RETURN = 7      # episode over, climbing back to the start point


class Outcome(enum.IntEnum):
    """How an episode ended (Eq 19, 20)."""
    RUNNING = 0
    CORRECT_SAVE = 1  # save at z <= z_ge
    FALSE_SAVE = 2    # save at z > z_ge
    CRASH = 3         # z <= z_term (the safety controller intervened)
    TIMEOUT = 4       # 10 s without save or crash
    ABORTED = 5       # invalid or lost height: the safety controller stopped the episode


def n_states(n_bins: int) -> int:
    return n_bins * N_PREV


def state_index(bin_: int, prev_index: int) -> int:
    """s = bin * 3 + prev_index (docs/contracts.md)."""
    return bin_ * N_PREV + prev_index


def log_file_name(index: int) -> str:
    """Name of an episode's log file on the drone's flash (announced in RL_EPISODE.log_index)."""
    return f"ep{int(index)}.csv"
