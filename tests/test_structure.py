"""The package structure: no import circles, nobody reads another module's private members,
every module imports on its own.

Imports are read from the source (ast), including the ones inside functions, so a circle that
only closes at run time is found too.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("codegen", "sim", "harness")


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = p
    return out


def imports_of(path: Path, name: str, known: set[str]) -> set[str]:
    """Project modules ``name`` imports (anywhere in the file)."""
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            cands = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            cands = [f"{base}.{a.name}" for a in node.names] + [base]
        else:
            continue
        for c in cands:
            while c and c not in known:
                c = c.rpartition(".")[0]
            if c and c != name:
                found.add(c)
    return found


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    # a package's __init__ importing its own submodules is no circle: drop parent -> child edges
    return {m: {d for d in imports_of(p, m, known) if not d.startswith(m + ".") and not m.startswith(d + ".")}
            for m, p in mods.items()}


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circles():
    assert cycles(graph()) == []


def test_layers_only_import_downwards():
    """codegen imports neither sim nor harness; sim does not import harness."""
    below = {"codegen": {"codegen"}, "sim": {"codegen", "sim"}, "harness": {"codegen", "sim", "harness"}}
    bad = [(m, d) for m, deps in graph().items() for d in deps if d.split(".")[0] not in below[m.split(".")[0]]]
    assert bad == []


def private_reads(path: Path) -> list[str]:
    """``x._name`` where x is not self / cls (dunders and the stdlib's sys._getframe aside)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__"):
            root = node.value
            while isinstance(root, (ast.Attribute, ast.Subscript, ast.Call)):
                root = root.value if not isinstance(root, ast.Call) else root.func
            if isinstance(root, ast.Name) and root.id in ("self", "cls"):
                if isinstance(node.value, ast.Name):
                    continue                      # self._x: the object's own member
            if isinstance(root, ast.Name) and root.id == "sys":
                continue
            out.append(f"{path.name}:{node.lineno} .{node.attr}")
    return out


def test_the_private_read_finder_finds_one(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("class A:\n    def f(self, o):\n        return self._a + o._b + self.core._c\n")
    assert sorted(r.split(" ")[1] for r in private_reads(f)) == ["._b", "._c"]


def test_no_reads_of_other_modules_private_members():
    assert [f"{m}: {r}" for m, p in modules().items() for r in private_reads(p)] == []


def test_every_module_imports_on_its_own():
    """Each module in a fresh interpreter (an import that works only after another one fails here)."""
    names = [m for m in modules() if not m.endswith("__main__")]
    code = ("import importlib, subprocess, sys\n"
            "bad = [m for m in sys.argv[1:] if subprocess.run([sys.executable, '-c', 'import ' + m],"
            " capture_output=True).returncode]\n"
            "print(' '.join(bad))\n")
    r = subprocess.run([sys.executable, "-c", code, *names], capture_output=True, text=True, cwd=ROOT, check=True)
    assert r.stdout.split() == []
