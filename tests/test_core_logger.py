"""The C logger: float formatting (exact float32 round trip through Python's float()),
the CSV round trip through codegen.logio.read_log, ring overflow and write-error counters."""
from __future__ import annotations

import numpy as np

from codegen.columns import COLUMNS, NAMES
from codegen.logio import read_log
from codegen.schema import load_params
from harness.module import Core

P = load_params("bebop1")


def _fmt(core, x) -> str:
    buf = core.ffi.new("char[32]")
    n = core.lib.aoa_fmt_real(buf, float(x))
    assert n <= 16
    return core.ffi.unpack(buf, n).decode()


def test_float_format_round_trips_every_kind_of_float32():
    core = Core(1, P, log=False)
    rng = np.random.default_rng(0)
    bits = rng.integers(0, 2**32, 20000, dtype=np.uint64).astype(np.uint32)
    special = np.array([0, 1, 2, 0x007FFFFF, 0x00800000, 0x7F7FFFFF, 0x80000000, 0x3F800000, 0x3F7FFFFF,
                        0x4B000000, 0x4B7FFFFF, 0x3DCCCCCD, 0x358637BD, 0x3727C5AC], dtype=np.uint32)
    xs = np.concatenate([bits, special]).view(np.float32)
    decs = [float(v) for v in 10.0 ** np.arange(-44, 39)] + [7740.12, -9.81, 0.3, 1e-5, 123456789.0, 999999999.0]
    xs = np.concatenate([xs, np.array(decs, dtype=np.float32)])
    for x in xs:
        s = _fmt(core, x)
        if np.isnan(x):
            assert s == "nan"
            continue
        back = np.float32(float(s))
        assert back == x and np.signbit(back) == np.signbit(x), (x, s)
    assert _fmt(core, np.float32(np.inf)) == "inf" and _fmt(core, np.float32(-np.inf)) == "-inf"
    assert _fmt(core, 1.5) == "1.5" and _fmt(core, -0.25) == "-0.25" and _fmt(core, 100.0) == "100"


def test_integer_format():
    core = Core(1, P, log=False)
    buf = core.ffi.new("char[16]")
    for v in (0, 1, -1, 2**31 - 1, -2**31, 42):
        assert core.ffi.unpack(buf, core.lib.aoa_fmt_i32(buf, v)).decode() == str(v)
    for v in (0, 9, 10, 2**32 - 1):
        assert core.ffi.unpack(buf, core.lib.aoa_fmt_u32(buf, v)).decode() == str(v)


def test_csv_round_trip_through_read_log(tmp_path):
    core = Core(1, P, inject=True)
    rng = np.random.default_rng(4)
    n = 700
    sent = {c: [] for c in NAMES}
    fields = [c.name for c in COLUMNS if c.name in core.sensors.dtype.names]
    text = [core.header()]
    for t in range(n):
        s = core.sensors
        vals = rng.standard_normal(len(fields)) * 10.0 ** rng.integers(-8, 5, len(fields))
        for k, v in zip(fields, vals):
            s[k] = v
        s["rpm"] = rng.uniform(0, 9800, 4)
        s["z"] = 1.0 + 1e-4 * rng.standard_normal()
        s["f_ext_inject"] = rng.normal(-0.3, 0.3)
        core.step()
        for k in fields:
            sent[k].append(s[k][0])
        for j in range(4):
            sent[f"rpm_{j + 1}"].append(s["rpm"][0, j])
        sent["tick"].append(t)
        sent["f_ext_z"].append(core.out["f_ext_z"][0])
        sent["phase"].append(core.out["phase"][0])
        if t % 300 == 299:  # drained outside the tick, in blocks
            text.append(core.drain(0))
    text.append(core.drain(0))
    path = tmp_path / "ep.csv"
    path.write_text("".join(text))
    log = read_log(path, required=NAMES, min_rows=n)
    assert list(log) == list(NAMES)
    for k, v in sent.items():
        if v:
            np.testing.assert_array_equal(log[k].astype(np.float32), np.array(v, dtype=np.float32), err_msg=k)
    assert core.status(0)["log_dropped"] == 0


def test_ring_overflow_counted_and_write_errors_reported():
    core = Core(1, P, inject=True)
    ring = core.ffi.sizeof("aoa_t") and len(core.instance(0).ring)
    for _ in range(ring + 37):
        core.sensors["z"] = 1.0
        core.step()
    st = core.status(0)
    assert st["log_dropped"] == 37
    rows = core.drain(0).splitlines()
    assert len(rows) == ring and rows[0].split(",")[0] == "0"
    core.lib.aoa_log_write_error(core.instance(0))
    assert core.status(0)["log_errors"] == 1
    core.step()  # the loop keeps running
    assert core.drain(0).count("\n") == 1


def test_format_respects_capacity():
    core = Core(1, P, inject=True)
    for _ in range(10):
        core.step()
    buf = core.ffi.new("char[]", 2000)
    n = core.lib.aoa_log_format(core.instance(0), buf, 2000)
    assert 0 < n < 2000 and core.ffi.unpack(buf, n).decode().endswith("\n")
    assert core.lib.aoa_log_format(core.instance(0), buf, 10) == 0  # too small for a row: nothing lost
    assert core.out["log_count"][0] == 10 - core.ffi.unpack(buf, n).decode().count("\n")
