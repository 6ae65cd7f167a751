"""The fixed-point core (codegen --numeric fixed, docs/fixed_point.md): its Q-formats against the
declared ranges, its primitives against exact rational arithmetic (hypothesis), the C primitives
equal to their Python twin bit for bit (real gcc), no float instruction in its objects, the float
core unchanged, and the fixed core flying the same episodes as the float one."""
from __future__ import annotations

import re
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from codegen import fixedpoint as fp
from codegen.render import render
from codegen.schema import load_params, signal_ranges

P = load_params("bebop1")
F = fp.formats(P)
Q = F["real"]
CORE = Path("sw/airborne/modules/airflow_oa")


def _q_range(kind: str, f: int = Q) -> tuple[int, int]:
    lo, hi, _ = signal_ranges(P)[kind]
    return fp.q_of(lo, f), fp.q_of(hi, f)


@pytest.mark.parametrize("profile", ["bebop1", "bebop2"])
def test_each_format_is_the_finest_that_keeps_its_range_with_one_bit_of_headroom(profile):
    p = load_params(profile)
    f = fp.formats(p)
    for kind, (lo, hi, _) in signal_ranges(p).items():
        q, m = f["format_of"][kind], max(abs(lo), abs(hi))
        assert m * 2.0 ** (q + 1) <= 2**31 - 1, kind            # fits, twice over
        if kind not in fp.REAL_RANGES:
            assert m * 2.0 ** (q + 2) > 2**31 - 1, kind         # and no finer one would
    assert max(abs(signal_ranges(p)[k][1]) for k in fp.REAL_RANGES) * 2.0 ** (f["real"] + 2) > 2**31 - 1
    for v in f["int64_bounds"].values():
        assert v < 62.0                                           # every product inside int64 with margin


def test_the_tunables_of_the_profile_are_within_half_an_lsb_in_their_formats():
    for alias, t in fp.tunable_errors(P, F).items():
        if alias == "AOA_SIGNAL_MAX":
            assert t["saturated"]        # 1e6 is beyond the range on purpose: every value is inside it
            continue
        assert not t["saturated"], alias
        assert abs(t["error"]) <= 2.0 ** -(t["format"] + 1), alias


def test_a_range_that_does_not_fit_names_the_range_to_narrow():
    with pytest.raises(ValueError, match="zero width"):
        fp.frac_bits(0.0, 0.0)


# ---- the primitives against exact arithmetic (the Python twin of aoa_fixed.h) ----

def _exact_round_half_up(x: Fraction) -> int:
    return int((x + Fraction(1, 2)).__floor__())


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(fp.REAL_RANGES), st.sampled_from(("rate", "speed", "attitude", "throttle", "height")), st.data())
def test_a_product_of_declared_signals_never_overflows_and_is_the_rounded_exact_product(ka, kb, data):
    a = data.draw(st.integers(*_q_range(ka)))
    b = data.draw(st.integers(*_q_range(kb)))
    assert abs(a * b) + 2**Q < 2**63                               # the int64 intermediate
    r = fp.mul(a, b, Q)
    exact = _exact_round_half_up(Fraction(a * b, 2**Q))
    assert r == fp.sat32(exact)
    if abs(exact) < 2**31 - 1:
        assert abs(Fraction(r, 2**Q) - Fraction(a, 2**Q) * Fraction(b, 2**Q)) <= Fraction(1, 2**(Q + 1))


@settings(max_examples=300, deadline=None)
@given(st.integers(-(2**31 - 1), 2**31 - 1), st.integers(-(2**31 - 1), 2**31 - 1))
def test_sums_saturate_at_the_edges_instead_of_wrapping(a, b):
    s = fp.add(a, b)
    assert s == max(-(2**31 - 1), min(2**31 - 1, a + b))
    assert fp.add(2**31 - 1, abs(b)) == 2**31 - 1
    assert fp.sub(-(2**31 - 1), abs(b)) == -(2**31 - 1)
    assert fp.sub(a, b) == max(-(2**31 - 1), min(2**31 - 1, a - b))


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(tuple(signal_ranges(P))), st.floats(0.0, 1.0))
def test_a_value_inside_its_range_converts_within_half_an_lsb_and_beyond_it_saturates(kind, u):
    lo, hi, _ = signal_ranges(P)[kind]
    q = F["format_of"][kind]
    x = lo + (hi - lo) * u
    v = fp.q_of(x, q)
    assert abs(v) < 2**31 - 1
    assert abs(Fraction(v, 2**q) - Fraction(x)) <= Fraction(1, 2**(q + 1))
    assert fp.q_of(4.0 * max(abs(lo), abs(hi)), q - 0) <= 2**31 - 1
    assert fp.q_of(2.0**(31 - q), q) == 2**31 - 1 and fp.q_of(-(2.0**(31 - q)), q) == -(2**31 - 1)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-2**30, 2**30), min_size=5, max_size=5))
def test_a_filter_section_stays_inside_int64_for_any_state_of_its_range(xs):
    from codegen.derived import derived
    for sec in derived(P)["lp4"]:
        c = {k: fp.q_of(sec[k], F["coef"]) for k in ("a0", "a1", "b0", "b1")}
        acc = c["b0"] * xs[0] + c["b1"] * xs[1] + c["b0"] * xs[2] - c["a0"] * xs[3] - c["a1"] * xs[4]
        assert abs(acc) < 2**63 - 2**(F["coef"] - 1)


# ---- the C primitives are the Python twin (real gcc) ----

DRIVER = r"""
#include <stdio.h>
#include "aoa_types.h"
int main(void)
{
  long long a, b; unsigned s, t; int op; float x;
  while (scanf("%d", &op) == 1) {
    if (op == 0 && scanf("%lld %lld %u", &a, &b, &s) == 3) printf("%d\n", aoa_q_mul((int32_t)a, (int32_t)b, s));
    if (op == 1 && scanf("%lld %lld", &a, &b) == 2) printf("%d %d\n", aoa_q_add((int32_t)a, (int32_t)b), aoa_q_sub((int32_t)a, (int32_t)b));
    if (op == 2 && scanf("%lld %u %u", &a, &s, &t) == 3) printf("%d\n", aoa_q_conv((int32_t)a, s, t));
    if (op == 3 && scanf("%a", &x) == 1) printf("%d\n", aoa_real_from_float(x));
    if (op == 5 && scanf("%lld %lld", &a, &b) == 2) printf("%lld %lld\n", (long long)aoa_q_div(a, b), a / b);
    if (op == 6 && scanf("%lld %u", &a, &s) == 2) printf("%u\n", aoa_q_to_f32_bits((int32_t)a, s));
    if (op == 4 && scanf("%lld", &a) == 1) { aoa_lp4_t f; int k; aoa_lp4_init(&f, 0); for (k = 0; k < 40; k++) printf("%d ", aoa_lp4_update(&f, (int32_t)(k < 20 ? a : -a))); printf("\n"); }
  }
  return 0;
}
"""


@pytest.fixture(scope="module")
def fixed_tree(tmp_path_factory):
    out = tmp_path_factory.mktemp("fixed")
    render(P, out, only="aoa_*", numeric="fixed")
    return out / CORE


@pytest.fixture(scope="module")
def twin_exe(fixed_tree, tmp_path_factory):
    d = tmp_path_factory.mktemp("twin")
    (d / "twin.c").write_text(DRIVER.replace('#include "aoa_types.h"', '#include "aoa_types.h"\n#include "aoa_filters.h"'))
    exe = d / "twin"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", f"-I{fixed_tree}", str(d / "twin.c"),
                    "-o", str(exe)], check=True)
    return exe


def test_the_c_primitives_equal_the_python_twin_bit_for_bit(twin_exe):
    from codegen.derived import derived
    rng = np.random.default_rng(19)
    lines, want = [], []
    edges = [0, 1, -1, 2**31 - 1, -(2**31 - 1), 2**30, -2**30, 12345, -54321]
    pairs = [(a, b) for a in edges for b in edges] + [tuple(map(int, rng.integers(-2**31 + 1, 2**31, 2)))
                                                    for _ in range(600)]
    for a, b in pairs:
        for s in (1, 16, 30, 47):
            lines.append(f"0 {a} {b} {s}")
            want.append(str(fp.mul(a, b, s)))
        lines.append(f"1 {a} {b}")
        want.append(f"{fp.add(a, b)} {fp.sub(a, b)}")
        s, t = int(rng.integers(1, 31)), int(rng.integers(1, 31))
        lines.append(f"2 {a} {s} {t}")
        want.append(str(fp.sat32(a * 2**(t - s)) if t >= s else fp.sat32(fp.rshift(a, s - t))))
    for x in list(rng.normal(0, 300, 500).astype(np.float32)) + [np.float32(v) for v in
                                                                 (0.5 / 65536, -0.5 / 65536, 1e6, -1e6, 32767.99, 0.0)]:
        lines.append(f"3 {float(x).hex()}")
        want.append(str(fp.q_of(float(x), Q)))
    for x in ("nan", "inf", "-inf"):
        lines.append(f"3 {x}")
        want.append(str(fp.Q_BAD))
    # aoa_q_div (Eq 10 without libgcc's int64 division) against Python's exact integers and C's /
    nums = [0, 1, -1, 2**62, -(2**62), 2**63 - 1, -(2**63 - 1), 7, -7] + [int(v) for v in rng.integers(-2**63 + 1, 2**63 - 1, 400)]
    dens = [1, 2, 3, 7, 2**31 - 1, 2**33 + 5, 2**61] + [int(v) for v in rng.integers(1, 2**40, 60)]
    for n in nums:
        for d in dens[:7] + [dens[7 + int(rng.integers(0, 60))]]:
            lines.append(f"5 {n} {d}")
            want.append(f"{fp.div(n, d)} {fp.div(n, d)}")
    # aoa_q_to_f32_bits (RL_STEPS' height): ties, carries into the exponent, the edges
    for x in [0, 1, -1, 2**31 - 1, -(2**31 - 1), fp.Q_BAD, 2**24 - 1, 2**24 + 1, 2**25 + 2, 2**25 + 6, 2**26 - 1,
              -(2**25 + 2)] + [int(v) for v in rng.integers(-2**31 + 1, 2**31, 300)]:
        for q in (0, 16, Q, 30):
            lines.append(f"6 {x} {q}")
            want.append(str(fp.f32_bits(x, q)))
    secs = derived(P)["lp4"]
    for a in (1, 2**20, 2**30, -(2**29), 12345):
        # the coefficients as aoa_config.h writes them: float32 literals, in Q AOA_QC
        c = [{k: fp.q_of(float(np.float32(sec[k])), F["coef"]) for k in ("a0", "a1", "b0", "b1")} for sec in secs]
        sts = [{"a": [x["a0"], x["a1"]], "b": [x["b0"], x["b1"]], "i": [0, 0], "o": [0, 0]} for x in c]
        lines.append(f"4 {a}")
        want.append(" ".join(str(fp.lp2_update(sts[1], fp.lp2_update(sts[0], a if k < 20 else -a, F["coef"]),
                                               F["coef"])) for k in range(40)) + " ")
    res = subprocess.run([str(twin_exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    got = res.stdout.split("\n")[:-1]
    assert len(got) == len(want)
    bad = [(ln, g, w) for ln, g, w in zip(lines, got, want) if g != w]
    assert not bad, bad[:5]


@settings(max_examples=500, deadline=None)
@given(st.integers(-2**31 + 1, 2**31 - 1), st.sampled_from([0, 8, 16, Q, 30]))
def test_the_float32_bits_of_a_q_value_are_numpys_rounding_of_it(x, q):
    """fp.f32_bits (the twin of aoa_q_to_f32_bits) against numpy: x / 2^q is exact in a double,
    its float32 rounded to nearest even."""
    assert fp.f32_bits(x, q) == int(np.float32(x / 2.0**q).view(np.uint32))


EXHAUSTIVE = r"""
#include <stdio.h>
#include <string.h>
#include "aoa_types.h"
static long bad;
static void check(int32_t x, unsigned q)
{
  float f = (float)((double)x / (double)(1LL << q));  /* the FPU's conversion: to nearest, ties to even */
  uint32_t u;
  memcpy(&u, &f, 4);
  if (u != aoa_q_to_f32_bits(x, q) && bad++ < 3) printf("x %d q %u: %08x, the FPU %08x\n", x, q, aoa_q_to_f32_bits(x, q), u);
}
int main(void)
{
  static const unsigned qs[3] = {16, AOA_QR, 30};
  long long x;
  int k;
  for (x = -(1LL << 27); x <= (1LL << 27); x++) check((int32_t)x, AOA_QR);  /* every height up to 64 m, and rounding */
  for (k = 0; k < 3; k++)
    for (x = -2147483647LL; x <= 2147483647LL; x += 97) check((int32_t)x, qs[k]);  /* the whole int32 range */
  printf("%ld bad\n", bad);
  return 0;
}
"""


def test_the_height_to_float32_conversion_is_the_fpus_for_every_value_of_a_range(fixed_tree, tmp_path):
    """aoa_q_to_f32_bits (integers only: no soft-float call on an M0) against the host FPU's
    double -> float conversion, for every Q AOA_QR value in +-2^27 and every 97th int32 in three formats."""
    (tmp_path / "x.c").write_text(EXHAUSTIVE)
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", f"-I{fixed_tree}", str(tmp_path / "x.c"),
                    "-o", str(tmp_path / "x")], check=True)
    res = subprocess.run([str(tmp_path / "x")], capture_output=True, text=True, check=True)
    assert res.stdout == "0 bad\n", res.stdout


def test_no_float_instruction_remains_in_the_fixed_core(fixed_tree, tmp_path):
    """-mgeneral-regs-only: gcc refuses any float or SSE value in the fixed core; objdump confirms."""
    for c in sorted(fixed_tree.glob("aoa_*.c")):
        obj = tmp_path / (c.stem + ".o")
        subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-mgeneral-regs-only",
                        "-DAOA_INTEGER_ONLY", "-DAOA_ACTOR_HOOK=1", f"-I{fixed_tree}", "-c", str(c), "-o", str(obj)],
                       check=True)
        asm = subprocess.run(["objdump", "-d", str(obj)], capture_output=True, text=True, check=True).stdout
        assert not re.search(r"%xmm|%ymm|cvt|\bfld|\bfst", asm), c.name
    # and the float core does use them (the check can fail)
    flt = tmp_path / "float"
    render(P, flt, only="aoa_*")
    r = subprocess.run(["gcc", "-std=c99", "-O2", "-mgeneral-regs-only", f"-I{flt / CORE}", "-c",
                        str(flt / CORE / "aoa_estimator.c"), "-o", str(tmp_path / "e.o")], capture_output=True)
    assert r.returncode != 0


def test_the_numeric_option_changes_one_define_and_the_define_alone_selects_the_core(tmp_path, fixed_tree):
    flt = tmp_path / "float"
    render(P, flt, only="aoa_*")
    a = {p.name: p.read_text() for p in (flt / CORE).iterdir()}
    b = {p.name: p.read_text() for p in fixed_tree.iterdir()}
    assert a.keys() == b.keys()
    diff = [n for n in a if a[n] != b[n]]
    assert diff == ["aoa_qformat.h"]
    assert "#define AOA_FIXED 0" in a["aoa_qformat.h"] and "#define AOA_FIXED 1" in b["aoa_qformat.h"]
    for tree, flag, name in ((flt / CORE, "-DAOA_FIXED=1", "f1"), (fixed_tree, "", "f2")):
        subprocess.run(["gcc", "-std=c99", "-O2", *([flag] if flag else []), f"-I{tree}", "-c",
                        str(tree / "aoa_estimator.c"), "-o", str(tmp_path / f"{name}.o")], check=True)
    dis = [subprocess.run(["objdump", "-d", "--no-show-raw-insn", str(tmp_path / f"{n}.o")], capture_output=True,
                          text=True).stdout.split("\n", 3)[3] for n in ("f1", "f2")]
    assert dis[0] == dis[1]


def test_the_eps_threshold_from_the_bits_equals_the_float_one(tmp_path):
    flt = tmp_path / "float"
    render(P, flt, only="aoa_*")
    (tmp_path / "t.c").write_text('#include <stdio.h>\n#include <string.h>\n#include "aoa_rng.h"\n'
                                  'int main(void){ float p; unsigned u; while (scanf("%a", &p) == 1) {'
                                  ' memcpy(&u, &p, 4); printf("%u %u\\n", aoa_rng_thr(p), aoa_rng_thr_bits(u)); }'
                                  ' return 0; }\n')
    subprocess.run(["gcc", "-std=c99", "-O2", f"-I{flt / CORE}", str(tmp_path / "t.c"), "-o", str(tmp_path / "t")],
                   check=True)
    rng = np.random.default_rng(3)
    ps = [0.0, -0.0, 1.0, 2.0**-24, 2.0**-25, 0.5, 1e-30, 0.999999940395] + list(rng.random(2000))
    ps += list(rng.random(500) * 1e-5)
    res = subprocess.run([str(tmp_path / "t")], input="\n".join(float(np.float32(p)).hex() for p in ps) + "\n",
                         capture_output=True, text=True, check=True)
    for ln, p in zip(res.stdout.split("\n"), ps):
        a, b = ln.split()
        assert a == b, p


@pytest.fixture(scope="module")
def fixed_ext():
    from sim.extension import NUMERIC_DEFINES, build
    return build(P, {**NUMERIC_DEFINES["fixed"], "AOA_LOG_RING": 1})


def test_the_fixed_core_reports_the_configuration_hash_codegen_computes_for_it(fixed_ext):
    from codegen.config_hash import config_hash
    ffi, lib = fixed_ext
    assert ffi.typeof("aoa_real").cname == "int32_t"
    assert lib.aoa_config_hash() == config_hash(P, "fixed")
    assert config_hash(P, "fixed") != config_hash(P)


def test_the_fixed_logger_writes_each_value_to_six_decimals(fixed_ext):
    ffi, lib = fixed_ext
    buf = ffi.new("char[32]")
    rng = np.random.default_rng(5)
    for v in list(rng.integers(-2**31 + 1, 2**31, 300)) + [0, 1, -1, 2**31 - 1, -(2**31 - 1), 65536, -32768]:
        n = lib.aoa_fmt_real(buf, int(v))
        text = ffi.string(buf, n).decode()
        assert re.fullmatch(r"-?\d+(\.\d{1,6})?", text), text
        assert abs(float(text) - int(v) / 2**Q) <= 0.5e-6 + 1e-12, text
    assert ffi.string(buf, lib.aoa_fmt_real(buf, fp.Q_BAD)) == b"nan"


def test_a_policy_through_the_fixed_uplink_keeps_its_eps(fixed_ext):
    from harness.module import Core, policy_payload
    ffi, lib = fixed_ext
    core = Core(1, P, ext=fixed_ext)
    n = P.state.n_bins * 3
    for eps, ok in ((0.25, 0), (1.0, 0), (1.5, 1), (float("nan"), 1), (-0.1, 1)):
        seq = core.instance(0).last_seq + 1 if core.instance(0).has_seq else 1
        r = core.uplink(0, policy_payload(1, seq, 0, [1] * n, eps_step=eps))
        assert (r != 0) == bool(ok), eps
        if not ok:
            pol = core.instance(0).pending
            assert pol.eps_step == fp.q_of(eps, Q)
            assert pol.eps_thr == int(np.float32(eps) * 16777216.0)


def test_the_fixed_core_flies_the_float_cores_episodes():
    """A few agents of bench/bench_fixed_point.py in both worlds: the issue's figures (docs/fixed_point.md
    has them over more than 100 episodes each)."""
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import bench_fixed_point as b
    for world, agents in (("paper", 6), ("full", 3)):
        r = b.compare(P, world, agents, 1, 1, 7)
        assert r["episodes"] == 2 * agents
        assert r["max_fext_diff"] <= b.LIMITS["max_fext_diff"], world
        assert r["same_bin"] >= b.LIMITS["same_bin"] and r["same_action"] >= b.LIMITS["same_action"], world
        assert r["same_outcome"] >= b.LIMITS["same_outcome"], world


def test_the_generate_command_renders_the_fixed_core_and_refuses_an_unknown_variant(tmp_path):
    import sys
    run = [sys.executable, "-m", "codegen", "generate", "--params", "bebop1", "--out", str(tmp_path / "o")]
    subprocess.run(run + ["--numeric", "fixed"], check=True, capture_output=True)
    assert "#define AOA_FIXED 1" in (tmp_path / "o" / CORE / "aoa_qformat.h").read_text()
    r = subprocess.run(run + ["--numeric", "double"], capture_output=True, text=True)
    assert r.returncode != 0 and "--numeric" in r.stderr and "fixed" in r.stderr
    with pytest.raises(ValueError, match="one of float, fixed"):
        render(P, tmp_path / "p", only="aoa_*", numeric="double")
