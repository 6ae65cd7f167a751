"""Write a validated vehicle profile back to TOML, and update keys of a profile.

`dumps(params)` gives the profile as TOML text: the sections and keys in the
order of codegen.schema.FIELDS, one key per line with a comment carrying the
key's unit and doc. The output depends only on the values (no dates, no
paths), so writing the same profile twice gives the same bytes, and
`load_params(write_params(p, path))` returns exactly the values of `p`
(floats are written with Python's shortest round-tripping repr).

`update_params(src, {(section, key): value}, out)` is what the fits'
`--out` uses: load `src` (a path or a name in params/), change the keys,
validate the result, and only then write it (atomically) to `out`.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping

from codegen.schema import FIELDS, SECTIONS, Field, ParamError, Params, load_params

HEADER = ("# Vehicle profile written by codegen.paramsfile; every key is declared\n"
          "# (type, unit, range, doc) in codegen/schema.py. Check it with\n"
          "# `python -m codegen check <file>`.\n")


def format_value(f: Field, value: Any) -> str:
    """One value as a TOML literal that reads back to the same Python value."""
    if f.kind is bool:
        return "true" if value else "false"
    if f.kind is str:
        return json.dumps(str(value))  # JSON string escapes are valid TOML basic-string escapes
    if f.kind is int:
        return str(int(value))
    x = float(value)
    if not math.isfinite(x):
        raise ParamError(f"{f.section}.{f.name} = {value!r}: TOML profiles hold finite numbers only")
    text = repr(x)
    if "e" in text and "." not in text.split("e")[0]:
        mant, _, exp = text.partition("e")
        text = f"{mant}.0e{exp}"  # TOML accepts 1e-05, but keep a float look for readers
    return text


def _comment(f: Field) -> str:
    unit = f.unit if f.unit else "-"
    extra = f" (one of {', '.join(f.choices)})" if f.choices else ""
    return f"# [{unit}] {f.doc}{extra}"


def dumps(params: Params, note: str = "") -> str:
    """The profile as TOML text, sections and keys in schema order, one comment per key."""
    data = params.to_dict()
    data.setdefault("task", params.task.to_dict())   # written out even when it is the ground (left out of to_dict)
    lines = [HEADER.rstrip("\n")]
    for text in note.splitlines():
        lines.append(f"# {text}".rstrip())
    for sec in (x for x in SECTIONS if x in data):
        lines.append("")
        lines.append(f"[{sec}]")
        fields = [f for f in FIELDS if f.section == sec]
        body = [f"{f.name} = {format_value(f, data[sec][f.name])}" for f in fields]
        width = max(len(b) for b in body) + 2
        for b, f in zip(body, fields):
            lines.append(f"{b.ljust(width)}{_comment(f)}")
    return "\n".join(lines) + "\n"


def write_params(params: Params, path: str | Path, note: str = "") -> Path:
    """Write `params` to `path` as TOML (atomically: a temporary file, then a rename)."""
    path = Path(path)
    text = dumps(params, note)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text)
        tmp.replace(path)
    except OSError:
        tmp.unlink(missing_ok=True)   # a full disk or a folder at `path`: no partial file left
        raise
    return path


def update_params(src: str | Path | Params, changes: Mapping[tuple[str, str], Any],
                  out_path: str | Path, note: str = "") -> Params:
    """Load `src`, set `changes[(section, key)] = value`, validate, write to `out_path`.

    Raises ParamError (and writes nothing) if a key is unknown or a new value
    is out of the schema's range. Returns the written profile.
    """
    base = src if isinstance(src, Params) else load_params(src)
    data = base.to_dict()
    known = {(f.section, f.name) for f in FIELDS}
    for (sec, key), value in changes.items():
        if (sec, key) not in known:
            raise ParamError(f"update_params: unknown key {sec}.{key}; see codegen/schema.py FIELDS")
        data[sec][key] = value
    new = Params(data, f"{base.source} (updated)")
    write_params(new, out_path, note)
    return new
