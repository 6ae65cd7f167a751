"""The modelling variants the `paper` study trains besides the paper's text.

name -> (profile changes section__key, what it is)

Removed: ``authors_guidance`` (guidance__variant = authors, the authors' Python replica of the
vertical loop). Its D-only loop cannot hold the 0.3 m/s descent against the ground effect: a
vehicle that never acts stalls at about 0.053 m, above z_term, and never crashes (it timed out
with reward 0; since the core's frozen-height check of issue 11 the stalled height aborts the
episode, outcome ABORTED), where the paper's reference level for never acting is a crash, -2000
(section V.B). Judged against the paper it would not measure what the paper's never-acting
baseline does, so it is not one of the study's variants; the replica stays in sim.vertical_loop
for the plant tests.
"""
from __future__ import annotations

VARIANTS = {
    "authors_z_expl": ({"episode__z_expl_min": 0.1, "episode__z_expl_max": 0.45},
                       "exploring start z_expl ~ U(0.1, 0.45) as in the authors' module"),
    "k_half": ({"learning__alpha_k": "half"}, "Eq 21 with K = N/2 (the authors' critic)"),
    "save_climb": ({"episode__save_form": "climb"}, "save = climb at +1 m/s (authors' simulator)"),
    "eps_tick": ({"learning__eps_step": 0.001},
                 "eps_step 0.001 per tick: Table 1's 0.01 per decision at ~51 decisions/s instead of 512"),
    "eps_state": ({"learning__eps_draw": "state_change"},
                  "eps-greedy (0.01) drawn only when the state changes, not at every tick"),
    "q_cut": ({"learning__trace_cut": "greedy"},
              "critic cuts traces after actions not greedy by Q at update time, not by the logged flags"),
    "prune_traces": ({"learning__trace_min": 1e-4}, "critic prunes traces below 1e-4 (the authors' code)"),
}
