"""Measurement data: CSV files whose header names each column's quantity and unit.

Columns: one input (``field_kA_m``, ``field_mT`` (B = mu0 H), or ``temperature_K``), one response
(``tip_deflection_mm``, ``deflection_over_length``, ``tip_rotation_deg``, ``force_N``) and optionally ``sigma``
(the response's standard deviation, in the response's unit). Inputs are kept in SI (fields in kA/m, K).
Every bad file raises a one-line :class:`ParameterError` naming the file and what is allowed.
"""
from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..units import MU0

INPUTS = {"field_kA_m": "field", "field_mT": "field", "temperature_K": "temperature"}
RESPONSES = ("tip_deflection_mm", "deflection_over_length", "tip_rotation_deg", "force_N")
_NO_UNIT = {"field": "field_kA_m or field_mT", "temperature": "temperature_K", "tip_deflection": "tip_deflection_mm",
            "deflection": "tip_deflection_mm or deflection_over_length", "tip_rotation": "tip_rotation_deg",
            "rotation": "tip_rotation_deg", "force": "force_N"}


@dataclass(frozen=True)
class Dataset:
    """One experiment's measurements: ``x`` the input in SI (kA/m for a field, K for a temperature),
    ``y`` the response in its unit, ``sigma`` its standard deviation (None: not given)."""

    path: str
    input: str          # "field" | "temperature"
    response: str       # one of RESPONSES
    x: np.ndarray
    y: np.ndarray
    sigma: np.ndarray | None
    sha256: str

    def __len__(self) -> int:
        return len(self.y)

    @property
    def x_unit(self) -> str:
        return "kA/m" if self.input == "field" else "K"


def _column_error(path: str, name: str) -> ParameterError:
    if name in _NO_UNIT:
        return ParameterError(f"{path}: column {name!r} has no unit; write it as {_NO_UNIT[name]}")
    return ParameterError(f"{path}: unknown column {name!r}; allowed: one input of {', '.join(INPUTS)}, one response "
                          f"of {', '.join(RESPONSES)}, optional sigma")


def read_csv(path) -> Dataset:
    """Read one data file (see the module docstring)."""
    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"data file {str(p)!r} does not exist")
    raw = p.read_bytes()
    try:
        rows = [r for r in csv.reader(raw.decode("utf-8-sig").splitlines()) if r and any(c.strip() for c in r)
                and not r[0].lstrip().startswith("#")]
    except UnicodeDecodeError:
        raise ParameterError(f"{p}: not UTF-8 text") from None
    if not rows:
        raise ParameterError(f"{p}: empty; expected a header such as 'field_kA_m, tip_deflection_mm'")
    header = [c.strip() for c in rows[0]]
    for h in header:
        if h not in INPUTS and h not in RESPONSES and h != "sigma":
            raise _column_error(str(p), h)
    ins = [h for h in header if h in INPUTS]
    outs = [h for h in header if h in RESPONSES]
    if len(ins) != 1 or len(outs) != 1 or len(set(header)) != len(header):
        raise ParameterError(f"{p}: header {', '.join(header)}: need exactly one input ({', '.join(INPUTS)}) and "
                             f"one response ({', '.join(RESPONSES)}), optional sigma")
    vals = []
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(header):
            raise ParameterError(f"{p}: line {i} has {len(r)} values, the header {len(header)}")
        try:
            v = [float(c) for c in r]
        except ValueError:
            raise ParameterError(f"{p}: line {i}: not a number in {r!r}") from None
        if not all(math.isfinite(x) for x in v):
            raise ParameterError(f"{p}: line {i}: NaN or infinite value in {r!r}; every value must be finite")
        vals.append(v)
    if not vals:
        raise ParameterError(f"{p}: no data rows below the header")
    a = np.array(vals)
    x = a[:, header.index(ins[0])]
    if ins[0] == "field_mT":   # B = mu0 H
        x = x * 1e-3 / MU0 / 1e3
    sigma = None
    if "sigma" in header:
        sigma = a[:, header.index("sigma")]
        if not np.all(sigma > 0):
            raise ParameterError(f"{p}: sigma must be > 0 on every row")
    return Dataset(path=str(p), input=INPUTS[ins[0]], response=outs[0], x=x, y=a[:, header.index(outs[0])],
                   sigma=sigma, sha256=hashlib.sha256(raw).hexdigest())


def write_csv(path, input_col: str, x, response: str, y, sigma=None) -> Path:
    """Write a data file in the format :func:`read_csv` reads (atomically)."""
    from ..io import atomic_write_text

    head = [input_col, response] + (["sigma"] if sigma is not None else [])
    lines = [", ".join(head)]
    for i in range(len(x)):
        row = [x[i], y[i]] + ([sigma[i]] if sigma is not None else [])
        lines.append(", ".join(f"{v:.10g}" for v in row))
    atomic_write_text(Path(path), "\n".join(lines) + "\n")
    return Path(path)
