"""A minimal TOML writer for the project's flat files (tables of scalars and lists; the standard library only reads).

Floats are written with ``repr`` so that ``tomllib`` reads back the same number; strings as TOML basic strings.
"""
from __future__ import annotations

import json
import math


def toml_value(v) -> str:
    """One TOML value: bool, int, finite float, str, or a list of those."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write the non-finite number {v!r} to a TOML file")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # JSON string escapes are valid TOML basic-string escapes
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write a {type(v).__name__} to a TOML file")


def _key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "-_" for c in k) else json.dumps(k)


def toml_dumps(tables: dict, comments: dict | None = None, header: str = "") -> str:
    """TOML text of ``{top-level scalars..., table: {key: value | {sub-table}}}``.

    ``comments`` maps a table name (or "table.key") to a comment written above it; ``header`` (lines) goes
    first, each prefixed with "# ".
    """
    comments = comments or {}
    out = [f"# {line}".rstrip() for line in header.splitlines()]
    if out:
        out.append("")
    scalars = {k: v for k, v in tables.items() if not isinstance(v, dict)}
    for k, v in scalars.items():
        out.append(f"{_key(k)} = {toml_value(v)}")
    if scalars:
        out.append("")

    def table(name: str, d: dict):
        if name in comments:
            out.extend(f"# {line}".rstrip() for line in comments[name].splitlines())
        out.append(f"[{name}]")
        subs = {}
        for k, v in d.items():
            if isinstance(v, dict):
                subs[k] = v
                continue
            c = comments.get(f"{name}.{k}")
            out.append(f"{_key(k)} = {toml_value(v)}" + (f"  # {c}" if c else ""))
        out.append("")
        for k, v in subs.items():
            table(f"{name}.{_key(k)}", v)

    for k, v in tables.items():
        if isinstance(v, dict):
            table(_key(k), v)
    return "\n".join(out).rstrip("\n") + "\n"
