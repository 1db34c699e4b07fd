"""The hard-case harness: what a case is (:class:`HardCase`), how it is run (:func:`execute`, timed, never
raising a ConvergenceError) and judged (:func:`run_case`: outcome, finiteness, the refusal's fields, the
case's physics checks), and the markdown table of the results. The matrix of cases is
:mod:`gripper_twin.bench.hardcases`.

The contract every case tests: the solver either converges to a result that is finite everywhere and shows the
expected physics, or it raises :class:`~gripper_twin.errors.ConvergenceError` with ``stage``, ``step``,
``load`` and ``residual_history`` populated. A case passes when its outcome is the expected one and all its
checks hold.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import ConvergenceError, ParameterError
from ..fe.params import Model
from ..fe.program import Program
from ..fe.results import ProgramResult
from ..fe.solver import Cantilever

__all__ = ["Check", "HardCase", "Outcome", "Row", "RefRefused", "Context", "execute", "finite_problems",
           "refusal_problems", "run_case", "run_cases", "markdown_table"]


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str = ""


@dataclass(frozen=True)
class HardCase:
    """One hard input and what it must produce.

    expect: "converge" (must converge and pass ``check``), "refuse" (must raise a populated ConvergenceError
    and pass ``refusal``), "either" (both outcomes are legitimate, e.g. beyond the SVK stability limit; a
    converged result must still pass ``check``). refs: companion runs ``label -> (Model, Program)`` that the
    check compares with (they must converge). check(ctx) and refusal(error, outcome) return lists of
    :class:`Check`.
    """

    name: str
    what: str
    model: Model
    program: Program
    expect: str = "converge"
    check: Callable[["Context"], list] | None = None
    refs: tuple = ()
    refusal: Callable[[ConvergenceError, Outcome], list] | None = None
    keep_states: bool = False

    def __post_init__(self):
        if self.expect not in ("converge", "refuse", "either"):
            raise ParameterError(f"expect = {self.expect!r}; allowed: 'converge', 'refuse', 'either'")


@dataclass
class Outcome:
    """One run: its result or its ConvergenceError, with counters read from the Cantilever."""

    result: ProgramResult | None
    error: ConvergenceError | None
    newton: int
    cuts: int
    wall_s: float
    dofs: int
    tip_uy: float  # final tip deflection, or the last converged one when refused
    rotations: list = field(default_factory=list)  # tip rotation (rad) after every converged (sub-)step
    min_stretch: list = field(default_factory=list)  # smallest MAE principal stretch after every converged (sub-)step


@dataclass
class Row:
    case: str
    expected: str
    outcome: str         # "converged" | "refused"
    passed: bool
    newton: int
    cuts: int
    wall_s: float
    tip_uy: float
    dofs: int
    reason: str          # refusal reason / failed checks / key numbers
    checks: list = field(default_factory=list)
    what: str = ""

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["checks"] = [c.__dict__ for c in self.checks]
        return d


class RefRefused(Exception):
    pass


@dataclass
class Context:
    """What a check sees: the primary result and its companion runs."""

    res: ProgramResult
    outcomes: dict

    def ref(self, label: str) -> ProgramResult:
        o = self.outcomes[label]
        if o.result is None:
            raise RefRefused(f"companion run {label!r} refused: {o.error.reason}")
        return o.result


# ------------------------------------------------------------------------------------------ running

def execute(model: Model, program: Program, keep_states: bool = False) -> Outcome:
    """Run one program; never raises ConvergenceError (it is returned in the outcome)."""
    cant = Cantilever(model)
    last = {}
    rotations, stretch = [], []

    def remember(state, info):
        last["state"] = state
        rotations.append(cant.tip_kinematics(state.u)[2])
        stretch.append(info["min_stretch_mae"])

    t0 = time.perf_counter()
    try:
        res = cant.run(program, keep_states=keep_states, on_step=remember)
        err = None
    except ConvergenceError as e:
        res, err = None, e
    wall = time.perf_counter() - t0
    if res is not None:
        uy = list(res.stages.values())[-1].tip_uy
    else:
        uy = cant.tip_kinematics(last["state"].u)[1] if last else 0.0
    return Outcome(res, err, cant.counters.newton, cant.counters.cuts, wall, cant.ndof, float(uy), rotations, stretch)


def finite_problems(res: ProgramResult) -> list[str]:
    """Names of the returned quantities that are NaN or infinite (none expected)."""
    bad = set()
    for r in res.history:
        for k, v in r.__dict__.items():
            if isinstance(v, float) and not math.isfinite(v):
                bad.add(f"history.{k}")
    f = res.fields
    for k in ("points", "displacement", "stress_intensity", "phase_strain_xx"):
        if not np.all(np.isfinite(getattr(f, k))):
            bad.add(f"fields.{k}")
    if not np.all(np.isfinite(res.final_state.u)):
        bad.add("final_state.u")
    for k, v in res.final_state.niti.__dict__.items():
        if v.dtype.kind == "f" and not np.all(np.isfinite(v)):
            bad.add(f"final_state.niti.{k}")
    phi = res.final_state.niti.phi
    if phi.size and not (phi.min() >= 0.0 and phi.max() <= 1.0):
        bad.add("phi outside [0, 1]")
    return sorted(bad)


def refusal_problems(err: ConvergenceError, program: Program) -> list[str]:
    """What is missing from a ConvergenceError (stage, step, load, residual history, reason)."""
    out = []
    if err.stage not in {s.name for s in program.segments}:
        out.append(f"stage {err.stage!r} is not a segment of the program")
    if not isinstance(err.step, int) or err.step < 0:
        out.append(f"step = {err.step!r}")
    if not err.load or not all(math.isfinite(err.load.get(k, math.nan)) for k in ("H", "Theta")):
        out.append(f"load = {err.load!r}")
    if not err.residual_history or not all(math.isfinite(v) for v in err.residual_history):
        out.append(f"residual_history = {err.residual_history!r}")
    if not err.reason:
        out.append("no reason")
    if err.stage and err.stage not in str(err):
        out.append("message does not name the stage")
    return out


def run_case(case: HardCase, cache: dict | None = None) -> Row:
    """Run a case (and its companion runs, shared through ``cache``) and judge it."""
    cache = {} if cache is None else cache

    def get(model, program, keep=False):
        key = (model, program, keep)
        if key not in cache:
            cache[key] = execute(model, program, keep)
        return cache[key]

    main = get(case.model, case.program, case.keep_states)
    checks: list[Check] = []
    if main.error is not None:
        outcome = "refused"
        probs = refusal_problems(main.error, case.program)
        checks.append(Check("error populated", not probs, "; ".join(probs)))
        if case.expect == "converge":
            checks.append(Check("converges", False, f"{main.error.reason} in {main.error.stage!r}, step {main.error.step + 1}"))
        elif case.refusal is not None:
            checks.extend(case.refusal(main.error, main))
        e = main.error
        where = f" at ({e.where[0]:.3f}, {e.where[1]:.3f})" if e.where else ""
        reason = f"{e.reason}{where} (segment {e.stage!r}, step {e.step + 1}, H = {e.load.get('H', math.nan):.4g})"
        if main.min_stretch:
            reason += f"; last converged min MAE stretch {main.min_stretch[-1]:.3f}"
    else:
        outcome = "converged"
        probs = finite_problems(main.result)
        checks.append(Check("finite", not probs, ", ".join(probs)))
        if case.expect == "refuse":
            checks.append(Check("refuses", False, "converged where a refusal was expected"))
        if case.check is not None:
            outcomes = {label: get(m, p) for label, (m, p) in case.refs}
            try:
                checks.extend(case.check(Context(main.result, outcomes)))
            except RefRefused as e:
                checks.append(Check("companion runs converge", False, str(e)))
        reason = ""
    failed = [c for c in checks if not c.ok]
    if failed:
        reason = "; ".join(f"FAILED {c.name}: {c.detail}" for c in failed) + (f" [{reason}]" if reason else "")
    elif outcome == "converged":
        reason = "; ".join(c.detail for c in checks if c.detail)
    return Row(case=case.name, expected=case.expect, outcome=outcome, passed=not failed, newton=main.newton,
               cuts=main.cuts, wall_s=main.wall_s, tip_uy=main.tip_uy, dofs=main.dofs, reason=reason,
               checks=checks, what=case.what)


def run_cases(cases, progress=None) -> list[Row]:
    cache: dict = {}
    rows = []
    for c in cases:
        rows.append(run_case(c, cache))
        if progress is not None:
            progress(rows[-1])
    return rows


def markdown_table(rows: list[Row]) -> str:
    lines = ["| case | expected | outcome | pass | Newton it. | cuts | time / s | tip u_y / h | dofs | reason / key numbers |",
             "|---|---|---|---|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r.case} | {r.expected} | {r.outcome} | {'yes' if r.passed else '**NO**'} | {r.newton} | {r.cuts} | "
                     f"{r.wall_s:.1f} | {r.tip_uy:.5g} | {r.dofs} | {r.reason.replace('|', chr(92) + '|')} |")
    return "\n".join(lines)


