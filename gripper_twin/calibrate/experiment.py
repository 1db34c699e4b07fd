"""What was done to the finger in one experiment, as an FE load program with one segment end per data row.

* field sweep (default for a field input): at constant temperature (``THETA_HOT`` = 313 K, austenite) the
  field, at 90° to the finger axis, steps quasi-statically from 0 through the data's field values in
  ascending order; each value is one segment, so every point starts from the previous solution.
* blocked force (a field input with a ``force_N`` response): the same sweep with the end face held where it
  is undeformed; the force is the face's reaction (the force on the object, as in ``fe.grip``).
* program file: the rows are the ends of the program's segments, in order (their number must match and each
  row's input must equal the segment-end field or temperature).

The program is rebuilt for every parameter set: a fitted shear modulus changes the field unit sqrt(G/mu0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..fe.program import THETA_HOT, LoadState, Program, Segment, load_program, ramp
from .data import Dataset


@dataclass(frozen=True)
class Experiment:
    """One data set and what produced it: ``kind`` "sweep" | "blocked" | "program"."""

    data: Dataset
    kind: str = "sweep"
    program_path: str | None = None
    field_angle_deg: float = 90.0
    temperature_K: float = THETA_HOT
    steps: int = 2          # load steps from 0 to the largest field (spread over the segments, >= 1 each)

    @property
    def order(self) -> np.ndarray:
        """The rows in the order the FE visits them."""
        return np.arange(len(self.data)) if self.kind == "program" else np.argsort(self.data.x, kind="stable")


def experiment_for(data: Dataset, program_path: str | None = None, steps: int = 2) -> Experiment:
    """The default experiment of a data set (see the module docstring)."""
    if program_path:
        return Experiment(data, "program", program_path, steps=steps)
    if data.input != "field":
        raise ParameterError(f"{data.path}: a {data.input} input needs --program (what was done to the finger: "
                             "e.g. the field and temperature path); the default experiment is a field sweep")
    return Experiment(data, "blocked" if data.response == "force_N" else "sweep", steps=steps)


def build_program(exp: Experiment, scales, width_m) -> Program:
    """The dimensionless :class:`Program` of ``exp`` at ``scales`` (rebuilt when the fitted G changes them)."""
    if exp.kind == "program":
        prog = load_program(exp.program_path, scales, width_m)
        _check_rows(exp, prog, scales)
        return prog
    xs = exp.data.x[exp.order]
    H = np.array([scales.field_from_kA_m(v) for v in xs])
    top = max(float(np.max(np.abs(H))), 1e-300)
    hold = ("tip",) if exp.kind == "blocked" else ()
    segs, prev = [], 0.0
    for i, h in enumerate(H):
        n = max(1, math.ceil(exp.steps * abs(h - prev) / top))
        segs.append(Segment(f"p{i}", n, H=float(h), field_angle=exp.field_angle_deg, hold=hold))
        prev = h
    return Program(tuple(segs), LoadState(H=0.0, field_angle=exp.field_angle_deg, Theta=exp.temperature_K))


def _check_rows(exp: Experiment, prog: Program, scales) -> None:
    d = exp.data
    if len(prog.segments) != len(d):
        raise ParameterError(f"{d.path}: {len(d)} rows but the program {exp.program_path} has {len(prog.segments)} "
                             "segments; each row is the end of one segment, in order")
    state = prog.initial
    for i, seg in enumerate(prog.segments):
        state = ramp(state, seg, 1.0)
        want = scales.field_to_kA_m(state.H) if d.input == "field" else state.Theta
        if not math.isclose(want, d.x[i], rel_tol=1e-6, abs_tol=1e-3):
            raise ParameterError(f"{d.path}: row {i + 1} has {d.input} {d.x[i]:g} {d.x_unit} but segment "
                                 f"{seg.name!r} of {exp.program_path} ends at {want:g} {d.x_unit}")
