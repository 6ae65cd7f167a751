"""Parameter fits from measurement logs (van Dam & van Kampen 2020, sections III.B-D).

Modules, one fit each (command line: `python -m codegen fit <name> --help`):

- ground_effect: Eq 18 by non-linear least squares (Trust Region Reflective,
  physical bounds) on a descent log; Fig 4.
- rotor_gains:   k_i/m from a hover, Eq 10 (equal gains) and Eq 11 (equal thrust).
- drag:          kD_z from an up-and-down flight, Eq 12 with F_ext = 0, linear LS.
- inertia:       Ixx/m, Iyy/m from a roll and a pitch manoeuvre, Eq 15/16, tau_ext = 0.
- yaw_gains:     l_i/Izz from a yaw manoeuvre, Eq 17, tau_ext,z = 0.

This module holds what they share: the result record, FitError, the
4th-order Butterworth low-pass of section III.C and small signal helpers.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from scipy import signal

from codegen.logio import LogError

G = 9.81  # m/s^2, as in the paper
RPM_TO_RAD_S = 2.0 * np.pi / 60.0
ROTORS = ("rpm_1", "rpm_2", "rpm_3", "rpm_4")


class FitError(RuntimeError):
    """A fit did not converge or its equations are singular; nothing is written."""


@dataclass
class FitResult:
    """What a fit found: the profile keys it determines, with standard errors."""

    name: str
    values: dict[tuple[str, str], float]
    stderr: dict[tuple[str, str], float]
    n: int
    rms: float
    rms_unit: str
    extra: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def check(self) -> None:
        """Refuse (FitError) a result that is not finite: values, standard errors or residual RMS
        that overflowed or are NaN mean the solver did not really converge on this data."""
        bad = [f"{s}.{k} = {v!r}" for (s, k), v in self.values.items() if not np.isfinite(v)]
        bad += [f"the standard error of {s}.{k} is {v!r}" for (s, k), v in self.stderr.items() if not np.isfinite(v)]
        if not np.isfinite(self.rms):
            bad.append(f"the residual RMS is {self.rms!r}")
        if bad:
            raise FitError(f"{self.name}: no usable fit ({'; '.join(bad[:3])}): the data do not determine "
                           "the parameters; check the log's columns and units — nothing written")

    def report(self) -> str:
        lines = [f"{self.name}: {self.n} samples, residual RMS {self.rms:.4g} {self.rms_unit}"]
        names = [f"{s}.{k}" for s, k in self.values] + list(self.extra)
        width = max(len(n) for n in names)
        for (sec, key), v in self.values.items():
            se = self.stderr.get((sec, key), float("nan"))
            lines.append(f"  {f'{sec}.{key}':{width}s} = {v:.6g}  +- {se:.2g}")
        for k, v in self.extra.items():
            lines.append(f"  {k:{width}s} = {v:.6g}")
        lines.extend(f"  note: {n}" for n in self.notes)
        return "\n".join(lines)


def lowpass(x: np.ndarray, fs: float, fc: float = 3.0, order: int = 4) -> np.ndarray:
    """Butterworth low-pass (section III.C: 4th order, 3 Hz), applied forward and backward.

    Offline the filter is run zero-phase (scipy sosfiltfilt), so the filtered
    signals keep their timing; every signal of a fit is filtered the same way.
    fc <= 0 disables the filter.
    """
    x = np.asarray(x, dtype=float)
    if fc <= 0:
        return x.copy()
    if fc >= fs / 2:
        raise ValueError(f"filter cut-off {fc} Hz must be below the Nyquist frequency {fs / 2} Hz")
    sos = signal.butter(order, fc, btype="low", fs=fs, output="sos")
    padlen = min(3 * (2 * len(sos) + 1) * 10, len(x) - 1)
    return signal.sosfiltfilt(sos, x, padlen=max(padlen, 0))


def derivative(x: np.ndarray, fs: float) -> np.ndarray:
    """Time derivative by central differences (of an already filtered signal)."""
    return np.gradient(np.asarray(x, dtype=float), 1.0 / fs)


def omegas(log: Mapping[str, np.ndarray]) -> np.ndarray:
    """Rotor speeds in rad/s, shape (4, n), from the rpm_1..rpm_4 columns."""
    return np.vstack([np.asarray(log[c], dtype=float) for c in ROTORS]) * RPM_TO_RAD_S


def require_rows(path: str, n: int, minimum: int, what: str) -> None:
    """Refuse a log with too few usable samples for a fit."""
    if n < minimum:
        raise LogError(f"{path}: only {n} usable samples for the {what} fit, at least {minimum} needed "
                       "(log a longer manoeuvre or widen the selected window)")


def trim(n: int, fs: float, seconds: float) -> slice:
    """Indices left after dropping `seconds` at each end (filter edge transients)."""
    k = int(round(seconds * fs))
    if 2 * k >= n:
        return slice(0, 0)
    return slice(k, n - k)
