"""Solve a :class:`~.problem.DesignProblem`: choose the search path, run it, verify with the FE solver.

Paths:

* **surrogate + FE** (unknown = programming field, the shipped paper finger h_N = 0.1, l = 10 h, a
  deflection or stroke target): the search runs on the surrogate (a vectorised scan of 161 fields, then
  Brent, ~10 ms), then one FE run at the design verifies it. If the FE value misses the requested one by
  more than ``rtol``, secant steps on the FE runs (the first with the surrogate's slope) correct the field.
  The surrogate knows nothing of the phase-strain and stress limits: a design that violates one, a target
  outside the table's field range, or a correction that does not converge hands over to the FE-only
  search, which reuses the FE runs made so far.
* **FE only** (everything else): coarse scan, monotone bracket + Brent (:func:`.search.find_root`) or
  bounded Brent around the best scan point (:func:`.search.maximize`); for both unknowns a 2-D grid and
  coordinate refinement. The FE run at the design point *is* the verification.

An unreachable target raises :class:`~.result.UnreachableTargetError` (a ParameterError), whose one-line
message states the best reachable value (FE-confirmed), where it is, and what limits it.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..errors import ParameterError
from .evaluate import FEEvaluator, SurrogateEvaluator, surrogate_applicability
from .problem import TARGET_LABELS, DesignProblem
from .result import DesignResult, UnreachableTargetError
from .search import (Eval, NoSolution, Objective, Objective2D, find_root, least_x_reaching, maximize,
                     maximize_2d)

FIELD_XTOL = 1e-6        # dimensionless programming field (≈ 9e-4 kA/m at G = 1 MPa): root finding
FIELD_XATOL = 1e-4       # dimensionless field: maximisation (≈ 0.09 kA/m)
HN_XTOL = 1e-5           # h_N: root finding
SURROGATE_SCAN = 161     # surrogate scan points over the field range
MAX_CORRECTIONS = 3      # FE secant corrections of a surrogate design


class _Fallback(Exception):
    pass


def design(target: str = "residual", value=None, **kw) -> DesignResult:
    """Convenience: ``solve(DesignProblem(target=target, value=value, **kw))``."""
    return solve(DesignProblem(target=target, value=value, **kw))


def solve(problem: DesignProblem) -> DesignResult:
    """Answer one design query (see the module docstring); raises UnreachableTargetError when it cannot."""
    return _Solver(problem).run()


class _Solver:
    def __init__(self, problem: DesignProblem):
        self.p = problem
        self.fe = FEEvaluator(problem)
        self.sur: SurrogateEvaluator | None = None
        self.notes: list[str] = []
        self.t0 = time.perf_counter()
        self.search_s = 0.0
        self.verify_s = 0.0
        # the search stops once the value is within ftol; the verification must meet rtol
        self.ftol = None if problem.value is None else 0.2 * problem.rtol * problem.value

    # ------------------------------------------------------------------ dispatch
    def run(self) -> DesignResult:
        u = self.p.unknown
        if u == "field":
            return self._field()
        if u == "hN":
            return self._hN()
        return self._both()

    # ------------------------------------------------------------------ unknown: programming field
    def _field(self) -> DesignResult:
        p = self.p
        usable, why = surrogate_applicability(p)
        if p.use_surrogate is True and not usable:
            raise ParameterError(f"use_surrogate=True, but the shipped surrogate does not cover this design: {why}")
        fobj = Objective(lambda H: self.fe.eval(H, p.h_N))
        if usable:
            try:
                return self._field_surrogate(fobj)
            except _Fallback as f:
                self.notes.append(f"surrogate path abandoned ({f}); FE-only search")
                path = f"FE (after the surrogate: {f})"
        else:
            path = f"FE ({why})"
        return self._field_fe(fobj, path)

    def _field_fe(self, fobj: Objective, path: str) -> DesignResult:
        p = self.p
        lo, hi = p.H_min, p.H_max
        xs = np.linspace(lo, hi, int(p.n_scan or 4))
        t = time.perf_counter()
        limited = None
        try:
            if p.maximise:
                r = maximize(fobj, xs, xatol=FIELD_XATOL, lo=lo, hi=hi)
                limited = r.limited_by
            else:
                r = find_root(fobj, xs, p.value, xtol=FIELD_XTOL, ftol=self.ftol, lo=lo, hi=hi, prefer="low")
                self._note_alternatives(r, "H_program", lambda x: f"{p.scales.field_to_kA_m(x):.1f} kA/m")
        except NoSolution as e:
            self.search_s += time.perf_counter() - t
            raise self._unreachable(e) from None
        self.search_s += time.perf_counter() - t
        pt = r.point
        return self._result(pt.payload, pt.value, path, limited, self._curve_1d("field", fobj))

    def _field_surrogate(self, fobj: Objective) -> DesignResult:
        p = self.p
        sv = self.sur = SurrogateEvaluator(p)
        lo, hi = p.H_min, p.H_max
        s_lo, s_hi = sv.H_range
        shi = min(hi, s_hi)
        t = time.perf_counter()
        xs = np.linspace(lo, shi, SURROGATE_SCAN)
        sobj = Objective(sv.eval)
        sobj.prefill(xs, [Eval(v) for v in sv.values(xs)])
        beyond = hi > shi + 1e-12
        limited = None
        if p.maximise:
            r = maximize(sobj, xs, xatol=1e-7, lo=lo, hi=shi)
            if r.limited_by == "upper bound" and beyond:
                self.search_s += time.perf_counter() - t
                raise _Fallback(f"the maximum lies at the end of the surrogate's field range "
                                f"({p.scales.field_to_kA_m(s_hi):.1f} kA/m < {p.max_field_kA_m:g} kA/m)")
            limited = r.limited_by
        else:
            try:
                r = find_root(sobj, xs, p.value, xtol=1e-10, ftol=1e-9 * p.value, lo=lo, hi=shi)
            except NoSolution as e:
                self.search_s += time.perf_counter() - t
                if beyond:
                    raise _Fallback(f"target not reached within the surrogate's field range "
                                    f"(<= {p.scales.field_to_kA_m(s_hi):.1f} kA/m)") from None
                q = fobj(e.best.x)  # confirm the best reachable value with the FE solver
                if q.ok and ((e.direction == "above") == (q.value >= p.value)):
                    raise _Fallback("the FE run at the surrogate's best point reaches the target") from None
                e.best = q if q.ok else e.best
                raise self._unreachable(e, surrogate_value=sobj(q.x).value) from None
        self.search_s += time.perf_counter() - t
        x = r.point.x
        # FE verification (+ secant corrections when it misses by more than rtol)
        t = time.perf_counter()
        q = fobj(x)
        if not q.ok:
            self.verify_s += time.perf_counter() - t
            raise _Fallback(f"the FE run at the surrogate's design failed: {q.error}")
        if not p.maximise:
            hist = [q]
            e0 = (q.value - p.value) / p.value
            while abs(q.value - p.value) > p.rtol * p.value:
                if len(hist) > MAX_CORRECTIONS:
                    self.verify_s += time.perf_counter() - t
                    raise _Fallback(f"{MAX_CORRECTIONS} FE corrections did not meet rtol = {p.rtol:g}")
                a, b = hist[-2:] if len(hist) >= 2 else (None, hist[-1])
                if a is not None and b.x != a.x and b.value != a.value:
                    slope = (b.value - a.value) / (b.x - a.x)
                else:
                    slope = sv.slope(min(max(b.x, s_lo), s_hi))
                if not (math.isfinite(slope) and slope != 0.0):
                    raise _Fallback("zero slope while correcting the surrogate's design")
                xn = min(max(b.x - (b.value - p.value) / slope, lo), hi)
                if xn == b.x:
                    raise _Fallback("the correction hits the end of the field range")
                q = fobj(xn)
                hist.append(q)
                if not q.ok:
                    self.verify_s += time.perf_counter() - t
                    raise _Fallback(f"an FE correction run failed: {q.error}")
            if len(hist) > 1:
                self.notes.append(f"the first FE verification missed the requested value by {100 * e0:+.3f} % "
                                  f"(surrogate vs FE with these FE settings); {len(hist) - 1} secant correction(s) "
                                  f"on FE runs brought it to {100 * (q.value - p.value) / p.value:+.3f} %")
        self.verify_s += time.perf_counter() - t
        if not fobj.feasible(q):
            raise _Fallback(f"the design violates the {q.limiting} limit, which the surrogate does not model")
        v_sur = float(sv.values(min(max(q.x, s_lo), s_hi))[0])
        curve = self._curve_1d("field", fobj)
        curve["surrogate"] = {"x": [p.scales.field_to_kA_m(v) for v in xs.tolist()],
                              "value": [sobj(v).value for v in xs]}
        return self._result(q.payload, v_sur, "surrogate+FE", limited, curve)

    # ------------------------------------------------------------------ unknown: NiTi thickness
    def _hN(self) -> DesignResult:
        p = self.p
        Hp = p.H_program_fixed
        lo, hi = p.hN_bounds
        obj = Objective(lambda h: self.fe.eval(Hp, h))
        xs = np.geomspace(lo, hi, int(p.n_scan or 9))
        t = time.perf_counter()
        limited = None
        try:
            if p.maximise:
                r = maximize(obj, xs, xatol=p.xatol_hN, lo=lo, hi=hi)
                limited = r.limited_by
            else:
                r = find_root(obj, xs, p.value, xtol=HN_XTOL, ftol=self.ftol, lo=lo, hi=hi, prefer="low")
                self._note_alternatives(r, "h_N", lambda x: f"{x:.4f}")
        except NoSolution as e:
            self.search_s += time.perf_counter() - t
            raise self._unreachable(e) from None
        self.search_s += time.perf_counter() - t
        pt = r.point
        return self._result(pt.payload, pt.value, "FE (unknown h_N: the surrogate has h_N = 0.1 only)", limited,
                            self._curve_1d("hN", obj))

    # ------------------------------------------------------------------ both unknowns
    def _both(self) -> DesignResult:
        p = self.p
        lo, hi = p.H_min, p.H_max
        nx = int(p.n_scan or 4)
        # a zero programming field programs nothing: the field grid starts one step above it
        xs = np.linspace(lo, hi, nx) if lo > 0 else np.linspace(hi / nx, hi, nx)
        ys = np.geomspace(*p.hN_bounds, int(p.n_scan + 3 if p.n_scan else 7))
        obj = Objective2D(lambda H, h: self.fe.eval(H, h))
        t = time.perf_counter()
        limited = None
        try:
            if p.maximise:
                r = maximize_2d(obj, xs, ys, xatol=5 * FIELD_XATOL, yatol=p.xatol_hN)
                limited = r.limited_by.replace("x:", "H_program:").replace("y:", "h_N:")
            else:
                r = least_x_reaching(obj, xs, ys, p.value, xtol=10 * FIELD_XTOL, yatol=5 * p.xatol_hN,
                                     ftol=self.ftol, lo=lo)
                self.notes.append("both unknowns with a value: the least programming field that reaches it, "
                                  "at the NiTi thickness that maximises the target at that field (to 5 xatol_hN: the maximum is flat)")
        except NoSolution as e:
            self.search_s += time.perf_counter() - t
            raise self._unreachable(e) from None
        self.search_s += time.perf_counter() - t
        sc = p.scales
        curve = {"kind": "2d", "x_name": "H_program_kA_m", "y_name": "h_N",
                 "grid_x": [sc.field_to_kA_m(v) for v in r.grid_x], "grid_y": list(r.grid_y),
                 "grid_value": [[q.value if q.ok else None for q in row] for row in r.grid],
                 "grid_feasible": [[bool(q.feasible(obj.ctol)) for q in row] for row in r.grid],
                 "points": [{"x": sc.field_to_kA_m(q.xy[0]), "y": q.xy[1], "value": q.value if q.ok else None,
                             "feasible": bool(q.feasible(obj.ctol))} for q in obj._cache.values()],
                 "target": p.value}
        return self._result(r.point.payload, r.point.value, "FE (two unknowns)", limited, curve)

    # ------------------------------------------------------------------ helpers
    def _note_alternatives(self, r, name, fmt):
        others = [b for b in r.brackets if b != r.bracket]
        if others:
            self.notes.append(f"the target is also reached for {name} in " +
                              ", ".join(f"[{fmt(a)}, {fmt(b)}]" for a, b in others) +
                              f"; the lowest {name} was chosen")

    def _curve_1d(self, unknown: str, obj: Objective) -> dict:
        p = self.p
        sc = p.scales
        X = (lambda x: sc.field_to_kA_m(x)) if unknown == "field" else (lambda x: x)
        pts = [{"x": X(q.x), "value": q.value if q.ok else None, "feasible": bool(obj.feasible(q)),
                "limiting": q.limiting, "error": q.error} for q in obj.points]
        return {"kind": "1d", "x_name": "H_program_kA_m" if unknown == "field" else "h_N", "fe": pts,
                "target": p.value}

    def _result(self, fe_point, value_search, path, limited, curve) -> DesignResult:
        p = self.p
        v = self.fe.si_summary(fe_point)
        if path.startswith("FE"):
            self.notes.append("FE-only search: the FE run at the design point is its verification")
        if v.get("ok") and not v.get("constraints_satisfied", True):
            self.notes.append("the FE verification violates a constraint (the constraint margin is not monotone "
                              "inside the bracket); see verification.constraint_margins")
        H_op = fe_point.H_op
        timing = {"wall_s": time.perf_counter() - self.t0, "search_s": self.search_s, "verify_s": self.verify_s,
                  "fe_runs": self.fe.runs, "fe_cache_hits": self.fe.cache_hits, "fe_wall_s": self.fe.fe_wall_s,
                  "surrogate_queries": self.sur.queries if self.sur else 0,
                  "surrogate_s": self.sur.wall_s if self.sur else 0.0,
                  "fe_settings": {"mesh": str(p.model_for(fe_point.h_N).solver.mesh), "steps": p.fe_steps[0],
                                  "field_steps": p.fe_steps[1], "dofs": fe_point.dofs}}
        curve["chosen"] = {"x": p.scales.field_to_kA_m(fe_point.H_program) if curve.get("x_name") == "H_program_kA_m"
                           else fe_point.h_N, "y": fe_point.h_N, "value_fe": v.get("value"), "value_search": value_search}
        return DesignResult(problem=p, H_program=fe_point.H_program, h_N=fe_point.h_N, H_op=H_op,
                            value_search=float(value_search), value_fe=float(v.get("value", math.nan)),
                            verification=v, path=path, limited_by=limited, curve=curve, timing=timing,
                            notes=list(self.notes))

    def _unreachable(self, e: NoSolution, surrogate_value: float | None = None) -> UnreachableTargetError:
        p = self.p
        sc = p.scales
        u = p.unit_si
        what = f"{TARGET_LABELS[p.target]} = {p.value:g} {u}" if p.value is not None else TARGET_LABELS[p.target]
        Hfix = sc.field_to_kA_m(p.H_program_fixed)
        space = {"field": f"the programming field in [{p.field_min_kA_m:g}, {p.max_field_kA_m:g}] kA/m at h_N = {p.h_N:g}",
                 "hN": f"h_N in [{p.hN_bounds[0]:g}, {p.hN_bounds[1]:g}] at H_program = {Hfix:.4g} kA/m",
                 "both": f"programming fields up to {p.max_field_kA_m:g} kA/m and h_N in "
                         f"[{p.hN_bounds[0]:g}, {p.hN_bounds[1]:g}]"}[p.unknown]
        where_finger = f"l = {p.length_mm:g} mm, h = {p.thickness_mm:g} mm" + \
            (f", 3-D finger {p.width_mm:g} mm wide" if p.dimension == 3 else "")
        best = e.best
        if best is None or not best.ok or best.payload is None:
            msg = (f"{what} is unreachable: no design with {space} ({where_finger}) satisfies the constraints "
                   f"({p.describe_constraints()})")
            return UnreachableTargetError(msg, limited_by=e.limited_by, unit=u)
        fp = best.payload
        design = {"H_program_kA_m": sc.field_to_kA_m(fp.H_program), "h_N": fp.h_N, "h_N_mm": fp.h_N * p.thickness_mm}
        limit = self._describe_limit(e.limited_by)
        sur = "" if surrogate_value is None else f"; surrogate {surrogate_value:.4g} {u}"
        msg = (f"{what} is unreachable with {space} ({where_finger}; {p.describe_constraints()}): the best "
               f"reachable is {best.value:.4g} {u} (FE{sur}) at H_program = {design['H_program_kA_m']:.4g} kA/m, "
               f"h_N = {fp.h_N:.4g} ({design['h_N_mm']:.3g} mm), limited by {limit}")
        return UnreachableTargetError(msg, best_value=best.value, best_design=design, limited_by=e.limited_by,
                                      fe_confirmed=True, unit=u)

    def _describe_limit(self, why: str) -> str:
        p = self.p
        field_unknown = p.unknown in ("field", "both")
        return {
            "upper bound": f"the maximum field ({p.max_field_kA_m:g} kA/m)" if field_unknown
            else f"the upper bound h_N = {p.hN_bounds[1]:g}",
            "lower bound": f"the lowest field ({p.field_min_kA_m:g} kA/m)" if field_unknown
            else f"the lower bound h_N = {p.hN_bounds[0]:g}",
            "phase_strain": f"the phase-strain limit e_ph,xx <= {100 * (p.max_phase_strain or 0):g} %",
            "stress_MPa": f"the stress limit {p.max_stress_MPa} MPa",
            "interior maximum": "the response's own maximum over the unknown (it is not monotone)",
            "interior minimum": "the response's own minimum over the unknown (it is not monotone)",
            "failed FE run": "FE runs beyond it that do not converge",
            "infeasible": "the constraints",
        }.get(why, why)
