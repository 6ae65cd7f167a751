"""The core's flash and RAM on a microcontroller, against the budget of issue 19 (`make mcu`, mk/mcu.mk).

    python -m codegen.mcu_size --dir build/mcu [--targets "cortex-m4 cortex-m0"] [--numeric float]
                               [--enforce] [--out build/mcu/size.json] [--copy-to FILE]

Reads what mk/mcu.mk built in DIR/TARGET/ and measured under qemu-system-arm:

- flash: the core objects (DIR/TARGET/core, the ones the replay runs) linked as a caller links them, from the
  entry points the Paparazzi glue calls (the aoa_* functions airflow_oa*.c call), with
  --gc-sections, libgcc (the soft-float helpers) and newlib-nano (memcpy, memset): text + data of
  that image, split by origin from its link map;
- RAM without the log ring: the state a caller allocates (sizeof aoa_t with AOA_LOG_RING 1, minus
  its one record), the core's own static data (none), and the deepest stack any core call used in
  the replay (mcu/stack_probe.c); beside it, not in the budget, one log record (the ring costs
  AOA_LOG_RING times it) and the signature verifier the glue allocates only with a signing key;
- the Cortex-M0 core's float helpers (__aeabi_f* / __aeabi_d* among its undefined symbols): none
  may remain in the fixed core (checked with --numeric fixed);
- the replay image's architecture (readelf -A): v6S-M for the Cortex-M0, so the run on the
  Cortex-M3 board executed ARMv6-M code only; and the replay's outputs against the host's.

Over budget, the report names what is over and with --enforce exits 1 (mk/mcu.mk enforces it for
NUMERIC=fixed, or MCU_ENFORCE=1).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

FLASH_BUDGET = 12 * 1024
RAM_BUDGET = 2 * 1024
MODES = (1, 0)  # inject 1 (paper mode), 0 (estimate mode): the replays mk/mcu.mk runs
ARCH = {"cortex-m0": "v6S-M", "cortex-m4": "v7E-M", "cortex-m4f": "v7E-M"}
# libgcc's soft float: the EABI names (__aeabi_fadd, __aeabi_d2f, __aeabi_ui2f, ...) and the GNU
# ones without an EABI alias (__floatdisf, __powisf2, ...)
FLOAT_HELPER = re.compile(r"^__(aeabi_([fd]|\w+2[fd]$)|\w*[sd]f\d?$)")
# an input section of a GNU ld map: " .text.name  0xADDR  0xSIZE  origin" (the name may wrap a line)
MAP_SECTION = re.compile(r"^ (\.[\w.$]+)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+)$", re.M)


def _run(cmd: list[str]) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        raise SystemExit(f"error: {' '.join(cmd)} failed:\n{r.stderr.strip()}")
    return r.stdout


def _tool(cc: str, name: str) -> str:
    return cc[:-3] + name if cc.endswith("gcc") else name


def glue_calls(core_dir: Path) -> list[str]:
    """The core functions the Paparazzi glue calls (airflow_oa*.c of the rendered module)."""
    names = set()
    for f in sorted(core_dir.glob("airflow_oa*.c")):
        names |= set(re.findall(r"\b(aoa_\w+)\s*\(", f.read_text()))
    return sorted(names)


def defined_functions(nm: str, objs: list[Path]) -> set[str]:
    out = _run([nm, "--defined-only", "-g", *map(str, objs)])
    return {ln.split()[2] for ln in out.splitlines() if len(ln.split()) == 3 and ln.split()[1] == "T"}


def link_core(cc: str, arch: list[str], objs: list[Path], roots: list[str], out: Path) -> Path:
    """The core as a caller links it: only what the roots reach, with libgcc and newlib-nano."""
    cmd = [cc, *arch, "--specs=nano.specs", "-nostartfiles", "-Wl,--gc-sections", f"-Wl,-Map={out}.map",
           f"-Wl,-e,{roots[0]}", *(f"-Wl,-u,{r}" for r in roots), *map(str, objs), "-o", str(out)]
    _run(cmd)
    return Path(f"{out}.map")


def flash_by_origin(map_text: str, core_objs: list[Path]) -> tuple[dict[str, int], dict[str, int]]:
    """Bytes of the linked image's allocated sections (text, rodata, data) by origin: the core's
    objects, libgcc, libc (newlib), anything else; and the core's part by object."""
    body = map_text[map_text.find("Linker script and memory map"):]
    body = re.sub(r"^ (\.[\w.$]+)\n\s+", r" \1 ", body, flags=re.M)  # rejoin wrapped names
    core = {p.name for p in core_objs}
    out = {"core": 0, "libgcc": 0, "libc": 0, "other": 0}
    per_obj = {p.stem: 0 for p in core_objs}
    for name, _addr, size, origin in MAP_SECTION.findall(body):  # placed sections only (after the marker)
        if int(size, 16) == 0 or not name.startswith((".text", ".rodata", ".data")):
            continue
        lib = re.search(r"lib(\w+)\.a\(", origin)
        key = ("core" if Path(origin).name in core else
               "libgcc" if lib and lib.group(1) == "gcc" else "libc" if lib and lib.group(1).startswith("c") else "other")
        out[key] += int(size, 16)
        if key == "core":
            per_obj[Path(origin).stem] += int(size, 16)
    return out, per_obj


def berkeley_size(size: str, elf: Path) -> dict[str, int]:
    text, data, bss = _run([size, str(elf)]).splitlines()[1].split()[:3]
    return {"text": int(text), "data": int(data), "bss": int(bss)}


def symbol_sizes(nm: str, obj: Path) -> dict[str, int]:
    out = {}
    for ln in _run([nm, "-S", str(obj)]).splitlines():
        parts = ln.split()
        if len(parts) == 4:
            out[parts[3]] = int(parts[1], 16)
    return out


def external_symbols(nm: str, objs: list[Path]) -> list[str]:
    """What the core's objects call outside themselves (libgcc helpers, memcpy, ...)."""
    undefined = {ln.split()[-1] for ln in _run([nm, "-u", *map(str, objs)]).splitlines()
                 if ln.split() and not ln.endswith(":")}
    defined = {ln.split()[-1] for ln in _run([nm, "--defined-only", *map(str, objs)]).splitlines()
               if len(ln.split()) == 3}
    return sorted(undefined - defined)


def float_helpers(nm: str, objs: list[Path]) -> list[str]:
    return [s for s in external_symbols(nm, objs) if FLOAT_HELPER.match(s)]


def stack_report(path: Path) -> dict[str, int]:
    """startup.c's --stack-report file: "stack_used N", "core_stack ENTRY N"."""
    if not path.is_file():
        raise SystemExit(f"error: {path} missing: the qemu replay did not run (run `make mcu`, not this alone)")
    out = {}
    for ln in path.read_text().split("\n"):
        parts = ln.split()
        if len(parts) == 2 and parts[0] == "stack_used":
            out["program"] = int(parts[1])
        elif len(parts) == 3 and parts[0] == "core_stack":
            out[parts[1]] = int(parts[2])
    return out


def cpu_arch(readelf: str, elf: Path) -> str:
    m = re.search(r"Tag_CPU_arch: (\S+)", _run([readelf, "-A", str(elf)]))
    return m.group(1) if m else "?"


def measure_target(d: Path, target: str, cc: str, overlay_core: Path) -> dict:
    nm, size, readelf = (_tool(cc, n) for n in ("nm", "size", "readelf"))
    arch = (d / "arch.txt").read_text().split()
    objs = sorted((d / "core").glob("aoa_*.o"))
    if not objs:
        raise SystemExit(f"error: no core objects in {d / 'core'}: run `make mcu`")
    defined = defined_functions(nm, objs)
    roots = [f for f in glue_calls(overlay_core) if f in defined]
    roots.sort(key=lambda f: f != "aoa_step")
    mapfile = link_core(cc, arch, objs, roots, d / "core.elf")
    image = berkeley_size(size, d / "core.elf")
    by_origin, by_object = flash_by_origin(mapfile.read_text(), objs)
    sym = symbol_sizes(nm, d / "size_probe.o")
    stacks = [stack_report(d / f"stack-inject{m}.txt") for m in MODES]
    entries = sorted({k for s in stacks for k in s if k != "program"})
    core_stack = {k: max(s.get(k, 0) for s in stacks) for k in entries}
    state = sym["mcu_probe_state"] - sym["mcu_probe_record"]
    step = sym["mcu_probe_step"]   # the state holds AOA_STEPS_MAX of them (RL_STEPS)
    steps = {"max": sym["mcu_probe_steps"] // step - 1, "record": step}
    steps["bytes"] = steps["max"] * step
    ram = {"state": state, "static": image["data"] + image["bss"], "stack": max(core_stack.values())}
    ram["total"] = sum(ram.values())
    replay = {}
    for m in MODES:
        host, mcu = (d.parent / f"host-inject{m}.txt").read_bytes(), (d / f"out-inject{m}.txt").read_bytes()
        replay[f"inject{m}"] = {"lines": mcu.count(b"\n"), "ticks": mcu.count(b"\nT "),
                                "sha256": hashlib.sha256(mcu).hexdigest()[:16], "equal_to_host": mcu == host}
    return {"flags": " ".join(arch), "entry_points": roots,
            "flash": {"total": image["text"] + image["data"], **by_origin}, "core_by_object": by_object,
            "ram": ram, "log_record": sym["mcu_probe_record"], "steps": steps, "sign_verifier": sym["mcu_probe_verifier"], "core_stack": core_stack,
            "program_stack": max(s.get("program", 0) for s in stacks),
            "external": external_symbols(nm, objs), "float_helpers": float_helpers(nm, objs), "arch": cpu_arch(readelf, d / "replay.elf"), "replay": replay}


def problems(rep: dict) -> tuple[list[str], list[str]]:
    """(over budget, failed checks), each a sentence naming the target and the number."""
    over, failed = [], []
    b = rep["budget"]
    for t, r in rep["targets"].items():
        f, ram = r["flash"], r["ram"]
        if f["total"] > b["flash"]:
            over.append(f"{t}: flash {f['total']} B > {b['flash']} B (core {f['core']}, libgcc {f['libgcc']}, "
                        f"libc {f['libc']})")
        if ram["total"] > b["ram"]:
            over.append(f"{t}: RAM without the log ring {ram['total']} B > {b['ram']} B (state {ram['state']}, "
                        f"static {ram['static']}, stack {ram['stack']})")
        if t in ARCH and r["arch"] != ARCH[t]:
            failed.append(f"{t}: the replay image is {r['arch']}, not {ARCH[t]}: a library of another "
                          "architecture was linked (check the -mcpu flags)")
        for mode, x in r["replay"].items():
            if not x["equal_to_host"]:
                failed.append(f"{t}: the {mode} replay differs from the host build")
        if rep["numeric"] == "fixed" and t == "cortex-m0" and r["float_helpers"]:
            failed.append(f"cortex-m0: the fixed core calls float helpers {', '.join(r['float_helpers'])}: a float "
                          "operation remains (arm-none-eabi-nm -u on DIR/cortex-m0/core/*.o shows which object)")
    return over, failed


def _steps(r: dict) -> str:
    s = r.get("steps")   # a report from before the fixed core kept its steps: none
    return "-" if s is None else f"{s['bytes']} ({s['max']} x {s['record']})"


def table(rep: dict) -> str:
    """The short table of the report (docs/mcu.md's generated block shows it)."""
    b = rep["budget"]
    lines = [f"| target (`{rep['numeric']}` core, gcc {rep['compiler']}, -Os) | flash B (core + libgcc + libc) "
             f"| RAM B without the log ring (state + static + stack) | of the state: RL_STEPS buffer "
             f"| + per log record | + signing verifier | M0 float helpers | qemu replay = host |",
             "|---|---|---|---|---|---|---|---|"]
    for t, r in rep["targets"].items():
        f, ram = r["flash"], r["ram"]
        same = all(x["equal_to_host"] for x in r["replay"].values())
        ticks = sum(x["ticks"] for x in r["replay"].values())
        helpers = str(len(r["float_helpers"])) if t == "cortex-m0" else "-"
        lines.append(f"| {t} | {f['total']} ({f['core']} + {f['libgcc']} + {f['libc']}) of {b['flash']} "
                     f"| {ram['total']} ({ram['state']} + {ram['static']} + {ram['stack']}) of {b['ram']} "
                     f"| {_steps(r)} | {r['log_record']} | {r['sign_verifier']} | {helpers} | {'yes' if same else 'NO'}, {ticks} ticks |")
    return "\n".join(lines)


def object_table(rep: dict) -> str:
    """The core's flash by object, one column per target."""
    ts = list(rep["targets"])
    objs = sorted({o for t in ts for o in rep["targets"][t]["core_by_object"]},
                  key=lambda o: -rep["targets"][ts[0]]["core_by_object"].get(o, 0))
    lines = ["| core object | " + " | ".join(f"{t} B" for t in ts) + " |", "|---" * (len(ts) + 1) + "|"]
    lines += [f"| {o} | " + " | ".join(str(rep["targets"][t]["core_by_object"].get(o, 0)) for t in ts) + " |"
              for o in objs]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m codegen.mcu_size", description=__doc__.splitlines()[0])
    ap.add_argument("--dir", required=True, help="mk/mcu.mk's output (MCU_DIR, default build/mcu)")
    ap.add_argument("--targets", default="cortex-m4 cortex-m0", help="the targets built there (space-separated)")
    ap.add_argument("--numeric", choices=("float", "fixed"), default="float", help="the core's numeric variant")
    ap.add_argument("--cc", default="arm-none-eabi-gcc", help="the cross compiler (its nm, size, readelf beside)")
    ap.add_argument("--flash-budget", type=int, default=FLASH_BUDGET, help=f"bytes (default {FLASH_BUDGET})")
    ap.add_argument("--ram-budget", type=int, default=RAM_BUDGET, help=f"bytes (default {RAM_BUDGET})")
    ap.add_argument("--enforce", action="store_true", help="exit 1 when a target is over budget")
    ap.add_argument("--out", help="write the JSON report here (default DIR/size.json)")
    ap.add_argument("--copy-to", help="also write it here when every check passes (the committed record)")
    args = ap.parse_args(argv)
    d = Path(args.dir)
    overlay_core = d / "overlay" / "sw" / "airborne" / "modules" / "airflow_oa"
    if not overlay_core.is_dir():
        print(f"error: {overlay_core} missing: run `make mcu` (it renders and builds there)", file=sys.stderr)
        return 2
    targets = args.targets.split()
    missing = [t for t in targets if not (d / t / "arch.txt").is_file()]
    if missing:
        print(f"error: {', '.join(missing)} not built in {d}: run `make mcu MCU_TARGETS=\"{args.targets}\"`",
              file=sys.stderr)
        return 2
    rep = {"numeric": args.numeric, "compiler": _run([args.cc, "-dumpversion"]).strip(),
           "budget": {"flash": args.flash_budget, "ram": args.ram_budget},
           "targets": {t: measure_target(d / t, t, args.cc, overlay_core) for t in targets}}
    over, failed = problems(rep)
    rep["over_budget"], rep["failed"] = over, failed
    text = json.dumps(rep, indent=1) + "\n"
    Path(args.out or d / "size.json").write_text(text)
    print(table(rep))
    for t, r in rep["targets"].items():
        print(f"{t}: the core calls {', '.join(r['external'])}")
    for msg in over:
        print(f"{'error' if args.enforce else 'warning'}: over budget: {msg}"
              + ("" if args.enforce else " (enforced for NUMERIC=fixed or MCU_ENFORCE=1)"))
    for msg in failed:
        print(f"error: {msg}")
    if failed or (over and args.enforce):
        return 1
    if args.copy_to:
        Path(args.copy_to).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
