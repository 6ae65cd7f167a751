"""Paparazzi's second-order low-pass section (filters/low_pass_filter.h): the one owner of its
coefficients, used by the generated C filters (codegen.context) and by the simulator
(sim.filters, sim.noise).

    tau = 1 / (2 pi fc),  K = tan(Ts / (2 tau)),  poly = K^2 + K/Q + 1
    a0 = 2 (K^2 - 1) / poly,  a1 = (K^2 - K/Q + 1) / poly,  b0 = K^2 / poly,  b1 = 2 b0

Butterworth2 is one section with Q_BUTTER2; Butterworth4 two in cascade with Q_BUTTER4 (the
values in Paparazzi's code). Everything in double precision.
"""
from __future__ import annotations

import math

#: Paparazzi's quality factors: Butterworth2, and the two sections of Butterworth4
Q_BUTTER2: float = 0.7071
Q_BUTTER4: tuple[float, float] = (1.30651, 0.51184)


def butter_section(cutoff_hz: float, freq_hz: float, q: float) -> dict[str, float]:
    """One Paparazzi second-order low-pass section: {a0, a1, b0, b1, K}."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    k = math.tan((1.0 / freq_hz) / (2.0 * tau))
    poly = k * k + k / q + 1.0
    b0 = k * k / poly
    return {"a0": 2.0 * (k * k - 1.0) / poly, "a1": (k * k - k / q + 1.0) / poly,
            "b0": b0, "b1": 2.0 * b0, "K": k}
