"""The modelling variants the `paper` study trains besides the paper's text.

name -> (profile changes section__key, K of Eq 21 or None for the default, what it is)
"""
from __future__ import annotations

VARIANTS = {
    "authors_guidance": ({"guidance__variant": "authors"}, None, "the authors' Python replica of the vertical loop"),
    "authors_z_expl": ({"episode__z_expl_min": 0.1, "episode__z_expl_max": 0.45}, None,
                       "exploring start z_expl ~ U(0.1, 0.45) as in the authors' module"),
    "k_half": ({}, "half", "Eq 21 with K = N/2 (the authors' critic)"),
    "save_climb": ({"episode__save_form": "climb"}, None, "save = climb at +1 m/s (authors' simulator)"),
    "eps_tick": ({"learning__eps_step": 0.001}, None,
                 "eps_step 0.001 per tick: Table 1's 0.01 per decision at ~51 decisions/s instead of 512"),
    "eps_state": ({"learning__eps_draw": "state_change"}, None,
                  "eps-greedy (0.01) drawn only when the state changes, not at every tick"),
}
