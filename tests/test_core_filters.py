"""The C Butterworth filters against scipy.signal (same coefficients) and a numpy float32
step-by-step emulation of Paparazzi's section (bit for bit)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from codegen.schema import load_params
from harness.module import Core

P = load_params("bebop1")
FS = P.episode.freq


@pytest.fixture(scope="module")
def lib():
    c = Core(1, P, log=False)
    return c.ffi, c.lib


def _lp4(ffi, lib, value=0.0):
    f = ffi.new("aoa_lp4_t *")
    lib.aoa_lp4_init(f, value)
    return f


def _coefs(sec):
    return (np.array([sec.b[0], sec.b[1], sec.b[0]], dtype=np.float64),
            np.array([1.0, sec.a[0], sec.a[1]], dtype=np.float64))


def test_butterworth4_coefficients_are_paparazzis(lib):
    ffi, lb = lib
    f = _lp4(ffi, lb)
    k = math.tan(math.pi * P.filters.imu_cutoff / FS)
    assert k == pytest.approx(0.01840985, rel=1e-6)  # SPEC 2
    for sec, q in ((f.lp1, 1.30651), (f.lp2, 0.51184)):
        poly = k * k + k / q + 1
        want = (2 * (k * k - 1) / poly, (k * k - k / q + 1) / poly, k * k / poly)
        got = (sec.a[0], sec.a[1], sec.b[0])
        assert np.array_equal(np.float32(got), np.float32(want))
        assert sec.b[1] == np.float32(2 * want[2])


def test_butterworth2_section_is_scipy_butter(lib):
    """Q = 0.7071 at noise_cutoff: the prewarped bilinear Butterworth of scipy.signal.butter, to 1e-6."""
    ffi, lb = lib
    b, a = signal.butter(2, P.filters.noise_cutoff, fs=FS)
    f = ffi.new("aoa_lp2_t *")
    lb.aoa_lp2_init(f, a[1], a[2], b[0], b[1], 0.0)
    np.testing.assert_allclose([f.a[0], f.a[1], f.b[0], f.b[1]], [a[1], a[2], b[0], b[1]], rtol=0, atol=1e-6)
    rng = np.random.default_rng(0)
    x = rng.standard_normal(1024).astype(np.float32)
    y = np.array([lb.aoa_lp2_update(f, float(v)) for v in x])
    bb, aa = _coefs(f)
    ref = signal.lfilter(bb, aa, x.astype(np.float64))
    # float32 state vs double: 1e-6 of the signal amplitude
    assert np.max(np.abs(y - ref)) < 1e-6 * np.max(np.abs(x))


def _emulate32(x, sections):
    """Paparazzi's update_second_order_low_pass in numpy float32, left to right."""
    y = x.astype(np.float32)
    for b0, b1, a0, a1 in sections:
        out = np.empty_like(y)
        i0 = i1 = o0 = o1 = y[0]
        for n, v in enumerate(y):
            o = b0 * v
            o = o + b1 * i0
            o = o + b0 * i1
            o = o - a0 * o0
            o = o - a1 * o1
            i1, i0, o1, o0 = i0, v, o0, o
            out[n] = o
        y = out
    return y


def test_butterworth4_matches_scipy_and_float32_emulation(lib):
    ffi, lb = lib
    rng = np.random.default_rng(1)
    t = np.arange(2048) / FS
    x = (np.sin(2 * np.pi * 1.0 * t) + 0.3 * rng.standard_normal(t.size)).astype(np.float32)
    f = _lp4(ffi, lb, float(x[0]))
    y = np.array([lb.aoa_lp4_update(f, float(v)) for v in x], dtype=np.float32)
    secs = [tuple(np.float32(c) for c in (s.b[0], s.b[1], s.a[0], s.a[1])) for s in (f.lp1, f.lp2)]
    np.testing.assert_array_equal(y, _emulate32(x, secs))  # bit for bit (-ffp-contract=off)
    # scipy in double with the same coefficients and Paparazzi's start (history = first sample)
    ref = x.astype(np.float64)
    for s in (f.lp1, f.lp2):
        bb, aa = _coefs(s)
        zi = signal.lfiltic(bb, aa, y=[ref[0], ref[0]], x=[ref[0], ref[0]])
        ref, _ = signal.lfilter(bb, aa, ref, zi=zi)
    # float32 direct form I at fc/fs = 0.006: rounding is amplified ~1/(1 + a0 + a1); relative to
    # the signal amplitude the difference stays below 1e-5 (the estimator removes the offset first)
    assert np.max(np.abs(y - ref)) < 1e-5 * np.max(np.abs(x))
