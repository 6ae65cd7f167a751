"""codegen.protocol is the one owner of the codes; the others agree with it."""
from __future__ import annotations

import numpy as np
import pytest

from codegen.messages import PPRZ_TYPES, message
from codegen.protocol import (CODE_TO_INDEX, INDEX_ACTION, INDEX_TO_CODE, MAX_BINS, MAX_STATES, N_ACTIONS, N_PREV,
                              Action, Column, CommandMode, Explore, decision_code, decision_parts, n_states)
from codegen.schema import ParamError, load_params

P = load_params("bebop1")


def test_decision_code_round_trip_and_range():
    s, a, f = np.meshgrid(np.arange(MAX_STATES), np.arange(N_ACTIONS), np.arange(len(Explore)), indexing="ij")
    code = decision_code(s, a, f)
    assert sorted(code.ravel().tolist()) == list(range(MAX_STATES * N_ACTIONS * len(Explore)))  # a bijection
    for got, want in zip(decision_parts(code), (s, a, f)):
        np.testing.assert_array_equal(got, want)
    assert code.max() < np.iinfo(np.int16).max      # the batch loop stores codes as int16


def test_action_codes_and_columns_are_inverse():
    np.testing.assert_array_equal(CODE_TO_INDEX[INDEX_TO_CODE], np.arange(N_ACTIONS))
    assert [int(Action[c.name]) for c in Column] == INDEX_TO_CODE.tolist() == [int(a) for a in INDEX_ACTION]
    assert CODE_TO_INDEX[int(Action.NONE)] == CODE_TO_INDEX[int(Action.ABORTED)] == -1


def test_number_of_states_comes_from_the_profile():
    assert n_states(P) == P.state.n_bins * N_PREV == 27
    assert n_states(P.replace(state__n_bins=5)) == 15


def test_state_limit_agrees_between_wire_and_schema():
    """RL_POLICY's explore mask has one bit per state, so the schema allows n_bins * 3 <= its width."""
    explore = next(f for f in message("RL_POLICY").fields if f.name == "explore")
    assert PPRZ_TYPES[explore.base][1] * 8 == MAX_STATES
    assert n_states(P.replace(state__n_bins=MAX_BINS)) <= MAX_STATES
    with pytest.raises(ParamError, match="n_bins"):
        P.replace(state__n_bins=MAX_BINS + 1)


def test_command_modes_are_the_c_cores():
    from harness.module import Core

    lib = Core(1, P).lib
    assert {m.name: int(m) for m in CommandMode} == {
        n[len("AOA_CMD_"):]: getattr(lib, n) for n in dir(lib) if n.startswith("AOA_CMD_")}
