"""The answer to a design query: the design, its predicted and FE-verified response, the search record, timing."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import ParameterError
from .problem import TARGET_LABELS, DesignProblem


class UnreachableTargetError(ParameterError):
    """The target cannot be reached within the constraints.

    ``best_value`` (mm or N) is the best reachable value, at ``best_design`` (``H_program_kA_m``, ``h_N``);
    ``limited_by`` says what stops it; ``fe_confirmed`` whether ``best_value`` comes from an FE run.
    """

    def __init__(self, message, *, best_value=None, best_design=None, limited_by=None, fe_confirmed=False,
                 unit=""):
        super().__init__(message)
        self.best_value = best_value
        self.best_design = dict(best_design or {})
        self.limited_by = limited_by
        self.fe_confirmed = fe_confirmed
        self.unit = unit


@dataclass
class DesignResult:
    """A design and its FE verification. SI: fields in kA/m, lengths in mm, forces in N.

    H_program, H_op, h_N : the design (dimensionless field; h_N as a fraction of h).
    value_search         : the target value the search predicted (surrogate or FE, SI).
    value_fe             : the target value of the FE verification run (SI).
    verification         : that FE run in SI (:meth:`FEEvaluator.si_summary`): stage tips, maxima, margins.
    path                 : "surrogate+FE" or "FE" (with the reason when the surrogate was not used).
    limited_by           : for a maximum, what bounds it ("interior", "upper bound", a constraint name).
    curve                : evaluated points for the plot (see :mod:`gripper_twin.design.plot`).
    timing               : wall_s, search_s, verify_s, fe_runs, fe_cache_hits, fe_wall_s, surrogate_queries,
                           surrogate_s.
    """

    problem: DesignProblem
    H_program: float
    h_N: float
    H_op: float | None
    value_search: float
    value_fe: float
    verification: dict
    path: str
    limited_by: str | None = None
    curve: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    # ------------------------------------------------------------------ SI views
    @property
    def H_program_kA_m(self) -> float:
        return self.problem.scales.field_to_kA_m(self.H_program)

    @property
    def H_op_kA_m(self) -> float | None:
        return None if self.H_op is None else self.problem.scales.field_to_kA_m(self.H_op)

    @property
    def h_N_mm(self) -> float:
        return self.h_N * self.problem.thickness_mm

    @property
    def unit(self) -> str:
        return self.problem.unit_si

    @property
    def error_rel(self) -> float | None:
        """(FE verification − requested) / requested, for a requested value."""
        v = self.problem.value
        return None if v is None else (self.value_fe - v) / v

    @property
    def met(self) -> bool:
        e = self.error_rel
        ok = self.verification.get("constraints_satisfied", True) and self.verification.get("ok", False)
        return ok and (e is None or abs(e) <= self.problem.rtol)

    def plot(self, path):
        """PNG of the target against the unknown with the design marked (:func:`.plot.plot_design`)."""
        from .plot import plot_design

        return plot_design(self, path)

    def to_dict(self) -> dict:
        p = self.problem
        return {
            "target": p.target, "target_label": TARGET_LABELS[p.target], "unit": self.unit,
            "requested": p.value if p.value is not None else "max", "unknown": p.unknown,
            "design": {"H_program_kA_m": self.H_program_kA_m, "H_program": self.H_program, "h_N": self.h_N,
                       "h_N_mm": self.h_N_mm, "H_op_kA_m": self.H_op_kA_m, "H_op": self.H_op,
                       "length_mm": p.length_mm, "thickness_mm": p.thickness_mm, "width_mm": p.width_mm,
                       "G_MAE_MPa": p.G_MAE_MPa, "dimension": p.dimension},
            "value_search": self.value_search, "value_fe": self.value_fe, "error_rel": self.error_rel,
            "met": self.met, "limited_by": self.limited_by, "path": self.path,
            "constraints": p.describe_constraints(),
            "verification": self.verification, "timing": self.timing, "notes": list(self.notes),
            "curve": self.curve, "problem": p.to_dict(),
            "units": "SI: kA/m, mm, N, MPa; h_N as a fraction of the total thickness h",
        }

    def summary(self) -> str:
        p = self.problem
        u = self.unit
        lines = []
        req = "maximum" if p.value is None else f"{p.value:g} {u}"
        lines.append(f"design: {TARGET_LABELS[p.target]}, requested {req}; unknown {p.unknown}; {p.describe_constraints()}")
        d = f"  H_program = {self.H_program_kA_m:.3f} kA/m ({self.H_program:.5f} dimensionless), h_N = {self.h_N:.4f} " \
            f"({self.h_N_mm:.3f} mm of h = {p.thickness_mm:g} mm), l = {p.length_mm:g} mm; " + \
            (f"3-D finger, {p.width_mm:g} mm wide" if p.dimension == 3 else "2-D plane strain")
        if self.H_op is not None:
            d += f", H_op = {self.H_op_kA_m:.3f} kA/m"
        lines.append(d)
        err = "" if self.error_rel is None else f" ({100 * self.error_rel:+.3f} % vs requested)"
        lines.append(f"  predicted ({self.path}): {self.value_search:.5g} {u}; FE verification: {self.value_fe:.5g} {u}{err}")
        if self.limited_by and p.value is None:
            lines.append(f"  maximum limited by: {self.limited_by}")
        v = self.verification
        if v.get("ok"):
            tips = ", ".join(f"{k} {val:.3f}" for k, val in v["tip_uy_mm"].items())
            lines.append(f"  FE tip u_y (mm): {tips}")
            lines.append(f"  max e_ph,xx = {100 * v['max_phase_strain_xx']:.3f} %, max NiTi stress intensity = "
                         f"{v['max_stress_intensity_niti_MPa']:.2f} MPa"
                         + ("" if v.get("constraints_satisfied", True) else "  (CONSTRAINT VIOLATED)"))
        t = self.timing
        lines.append(f"  time: {t.get('wall_s', math.nan):.3f} s ({t.get('fe_runs', 0)} FE runs, "
                     f"{t.get('fe_cache_hits', 0)} cached, FE {t.get('fe_wall_s', 0.0):.2f} s; "
                     f"{t.get('surrogate_queries', 0)} surrogate queries in {1e3 * t.get('surrogate_s', 0.0):.2f} ms)")
        for n in self.notes:
            lines.append(f"  note: {n}")
        return "\n".join(lines)
