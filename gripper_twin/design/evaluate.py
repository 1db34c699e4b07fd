"""Evaluations of a design point: FE runs (cached) and surrogate queries, both giving SI target values.

:class:`FEEvaluator` runs the paper's programming protocol (:func:`gripper_twin.fe.paper_program`) for a
programming field and NiTi fraction, followed for the stroke target by a segment ramping the field to H_op
("operate") and for the force target by the segment of :func:`gripper_twin.fe.grip.grip_force` (end face
held, field ramped to H_op: "grip"). Every run records the NiTi's largest axial phase strain and von Mises
stress intensity over the whole history, which the constraints check. Runs are cached process-wide by
(model, program), so two design queries on the same finger share FE runs (:func:`clear_cache`).

:class:`SurrogateEvaluator` answers the residual, in-field and stroke targets of the shipped paper finger
(h_N = 0.1, l = 10 h, the paper's materials; in 3-D at the 3-D table's 10 mm width) from
:class:`gripper_twin.surrogate.Surrogate`:
residual = query(Hp, 1, 0), in field = query(Hp, 1, Hp), stroke = query(Hp, 1, H_op) − query(Hp, 1, 0).
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
from collections import OrderedDict
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import ConvergenceError
from ..fe.program import Program, Segment, paper_program
from .problem import DesignProblem
from .search import Eval

_CACHE: "OrderedDict[str, FEPoint]" = OrderedDict()
_CACHE_MAX = 4096


def clear_cache() -> None:
    """Forget every cached FE run (for timing a design query from scratch)."""
    _CACHE.clear()


@dataclass
class FEPoint:
    """One FE run at a design point (dimensionless: lengths in h, stresses in G_MAE, force per width in G·h)."""

    H_program: float
    h_N: float
    kind: str                      # "program", "operate" (stroke) or "grip" (force)
    H_op: float | None
    ok: bool
    error: str | None = None
    tip: dict = field(default_factory=dict)   # stage -> (ux, uy, rotation)
    stroke: float | None = None
    force: float | None = None                # |f| per unit width on the held end face
    force_xy: tuple | None = None
    max_phase_strain_xx: float = math.nan
    max_stress_niti: float = math.nan         # von Mises stress intensity, NiTi, whole history
    max_stress_all: float = math.nan          # both layers
    wall_s: float = 0.0
    dofs: int = 0
    newton_iterations: int = 0
    cached: bool = False

    def value(self, target: str) -> float:
        """Dimensionless target value (nan when the run failed)."""
        if not self.ok:
            return math.nan
        if target == "residual":
            return self.tip["field_off"][1]
        if target == "in_field":
            return self.tip["cooled"][1]
        if target == "stroke":
            return self.stroke
        if target == "force":
            return self.force
        raise KeyError(target)

    def to_dict(self) -> dict:
        return asdict(self)


class FEEvaluator:
    """FE runs for one :class:`DesignProblem` (its FE settings, target and operating field)."""

    def __init__(self, problem: DesignProblem):
        self.problem = problem
        self._cantilevers: dict = {}
        self.runs = 0
        self.cache_hits = 0
        self.fe_wall_s = 0.0

    @property
    def kind(self) -> str:
        return {"stroke": "operate", "force": "grip"}.get(self.problem.target, "program")

    def program(self, H_program: float) -> Program:
        steps, fsteps = self.problem.fe_steps
        base = paper_program(H=float(H_program), steps=steps, field_steps=fsteps)
        kind = self.kind
        if kind == "program":
            return base
        H_op = self.problem.H_op(H_program)
        if kind == "operate":
            seg = Segment("operate", fsteps, H=H_op)
        else:  # the same segment as gripper_twin.fe.grip.grip_force(patch="tip")
            seg = Segment("grip", fsteps, H=H_op, hold=("tip",), contact_length=1.0)
        return Program(base.segments + (seg,), base.initial)

    def _cantilever(self, h_N: float):
        """The FE finger at ``h_N``: the 2-D ``Cantilever`` or, for ``dimension = 3``, ``Finger3D``
        (:func:`gripper_twin.fe.make_finger`)."""
        from ..fe.finger3d import make_finger

        k = round(float(h_N), 13)
        c = self._cantilevers.get(k)
        if c is None:
            if len(self._cantilevers) > 8:
                self._cantilevers.clear()
            c = self._cantilevers[k] = make_finger(self.problem.model_for(h_N))
        return c

    def run(self, H_program: float, h_N: float) -> FEPoint:
        model = self.problem.model_for(h_N)
        prog = self.program(H_program)
        key = json.dumps({"model": model.to_dict(), "program": prog.to_dict()}, sort_keys=True, default=str)
        hit = _CACHE.get(key)
        if hit is not None:
            self.cache_hits += 1
            _CACHE.move_to_end(key)
            return FEPoint(**{**asdict(hit), "cached": True})
        kind = self.kind
        H_op = None if kind == "program" else self.problem.H_op(H_program)
        t0 = time.perf_counter()
        c = self._cantilever(h_N)
        smax = [0.0]

        def track(state, info):  # NiTi stress intensity at every converged (sub)step
            if c.g_niti.n_elements:
                smax[0] = max(smax[0], float(c.stress_fields(state)["niti_sigma_i"].max()))

        try:
            res = c.run(prog, on_step=track)
        except ConvergenceError as e:
            pt = FEPoint(float(H_program), float(h_N), kind, H_op, False, error=str(e).splitlines()[0][:300],
                         wall_s=time.perf_counter() - t0, dofs=int(c.ndof))
        else:
            tip = {k: (r.tip_ux, r.tip_uy, r.tip_rotation) for k, r in res.stages.items()}
            pt = FEPoint(float(H_program), float(h_N), kind, H_op, True, tip=tip,
                         max_phase_strain_xx=float(res.max_phase_strain_xx), max_stress_niti=smax[0],
                         max_stress_all=max(r.max_stress_intensity for r in res.history),
                         wall_s=time.perf_counter() - t0, dofs=int(res.dofs), newton_iterations=int(res.newton_iterations))
            if kind == "operate":
                pt.stroke = tip["operate"][1] - tip["field_off"][1]
            elif kind == "grip":
                fx, fy = res.reactions["grip"]["held"]
                pt.force_xy = (-fx, -fy)
                pt.force = math.hypot(fx, fy)
        self.runs += 1
        self.fe_wall_s += pt.wall_s
        _CACHE[key] = pt
        if len(_CACHE) > _CACHE_MAX:
            _CACHE.popitem(last=False)
        return pt

    # ------------------------------------------------------------------ SI values and constraint margins
    def margins(self, pt: FEPoint) -> dict:
        p = self.problem
        m = {}
        if p.max_phase_strain is not None:
            m["phase_strain"] = (p.max_phase_strain - pt.max_phase_strain_xx) / p.max_phase_strain
        if p.max_stress_MPa is not None:
            s = p.scales.stress_to_MPa(pt.max_stress_niti)
            m["stress_MPa"] = (p.max_stress_MPa - s) / p.max_stress_MPa
        return m

    def eval(self, H_program: float, h_N: float) -> Eval:
        pt = self.run(H_program, h_N)
        if not pt.ok:
            return Eval(math.nan, {}, pt, pt.error)
        return Eval(self.problem.to_si(pt.value(self.problem.target)), self.margins(pt), pt)

    def si_summary(self, pt: FEPoint) -> dict:
        """The FE run in SI: stage tips (mm), stroke (mm), force (N), maxima, constraint margins."""
        p = self.problem
        sc = p.scales
        d = {"ok": pt.ok, "error": pt.error, "H_program_kA_m": sc.field_to_kA_m(pt.H_program), "h_N": pt.h_N,
             "h_N_mm": pt.h_N * p.thickness_mm, "program": pt.kind,
             "H_op_kA_m": None if pt.H_op is None else sc.field_to_kA_m(pt.H_op), "wall_s": pt.wall_s,
             "cached": pt.cached, "dofs": pt.dofs}
        if pt.ok:
            d["tip_uy_mm"] = {k: sc.length_to_mm(v[1]) for k, v in pt.tip.items()}
            d["tip_rotation_deg"] = {k: math.degrees(v[2]) for k, v in pt.tip.items()}
            if pt.stroke is not None:
                d["stroke_mm"] = sc.length_to_mm(pt.stroke)
            if pt.force is not None:
                d["force_N"] = sc.force_to_N(pt.force, p.width_mm * 1e-3)
                d["force_per_width_N_per_m"] = sc.force_per_width_to_N_per_m(pt.force)
            d["max_phase_strain_xx"] = pt.max_phase_strain_xx
            d["max_stress_intensity_niti_MPa"] = sc.stress_to_MPa(pt.max_stress_niti)
            d["value"] = p.to_si(pt.value(p.target))
            d["unit"] = p.unit_si
            m = self.margins(pt)
            d["constraint_margins"] = m
            d["constraints_satisfied"] = all(v >= -1e-3 for v in m.values())
        return d


# ------------------------------------------------------------------------------------------ surrogate

_SURROGATES: dict = {}


def shipped_surrogate(dimension: int = 2):
    """The shipped paper-finger surrogate (loaded once per process): the 2-D table (plane strain) or the 3-D
    one (``models/paper_finger_3d``, the 10 mm finger)."""
    if dimension not in _SURROGATES:
        from ..surrogate import Surrogate, default_table_path, load

        _SURROGATES[dimension] = Surrogate(load(default_table_path(dimension)))
    return _SURROGATES[dimension]


def surrogate_applicability(problem: DesignProblem) -> tuple[bool, str]:
    """(usable, why not): the shipped table's finger and materials, a field unknown, a supported target."""
    if problem.use_surrogate is False:
        return False, "surrogate disabled"
    if problem.unknown != "field":
        return False, f"the surrogate has h_N fixed at 0.1; unknown = {problem.unknown!r} needs the FE solver"
    if problem.target == "force":
        return False, "the surrogate has no blocked-force output"
    try:
        s = shipped_surrogate(problem.dimension)
    except Exception as e:  # noqa: BLE001 - a missing or corrupt table only disables the fast path
        return False, f"surrogate table unavailable: {str(e).splitlines()[0]}"
    d = s.table.spec.design
    if d.dimension == 3 and abs(problem.width - d.width) > 1e-9:
        return False, (f"width {problem.width_mm:g} mm (w/h = {problem.width:g}); the 3-D surrogate's finger has "
                       f"w/h = {d.width:g}")
    if abs(problem.length - d.length) > 1e-9:
        return False, f"l/h = {problem.length:g}, the surrogate's finger has l/h = {d.length:g}"
    if abs(problem.h_N - d.h_N) > 1e-12:
        return False, f"h_N = {problem.h_N:g}, the surrogate's finger has h_N = {d.h_N:g}"
    if not (_same_params(problem.niti, d.niti) and _same_params(problem.mae, d.mae)):
        return False, "materials differ from the surrogate's"
    if 1.0 not in s.table.spec.retention:
        return False, "the surrogate has no as-programmed (retention 1) column"
    Hlo, Hhi = s.ranges["H_program"]
    if problem.H_min < Hlo - 1e-12 or problem.H_min >= Hhi:
        return False, f"programming fields outside the surrogate's range [{Hlo:g}, {Hhi:g}]"
    if problem.target == "stroke" and problem.H_op_kA_m is not None:
        lo, hi = s.ranges["H"]
        if not lo <= problem.H_op(0.0) <= hi:
            return False, f"H_op outside the surrogate's operating range [{lo:g}, {hi:g}]"
    return True, ""


def _same_params(a, b, rtol: float = 1e-6) -> bool:
    """Two parameter records equal to ``rtol`` in every number (a table built from an SI model file carries
    the file's rounding, e.g. M̄r = 0.27500004 for 245.3171 kA/m) and exactly in everything else."""
    if type(a) is not type(b):
        return False
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, (int, float)) and isinstance(y, (int, float)):
            if not math.isclose(x, y, rel_tol=rtol, abs_tol=1e-12):
                return False
        elif x != y:
            return False
    return True


class SurrogateEvaluator:
    """Target values (SI) of the paper finger from the shipped surrogate, as a function of the programming field."""

    def __init__(self, problem: DesignProblem):
        self.problem = problem
        self.s = shipped_surrogate(problem.dimension)
        self.H_range = self.s.ranges["H_program"]
        self.queries = 0
        self.wall_s = 0.0

    def values(self, H_program) -> np.ndarray:
        t0 = time.perf_counter()
        Hp = np.atleast_1d(np.asarray(H_program, dtype=float))
        t = self.problem.target
        if t == "residual":
            v = self.s.query(Hp, 1.0, 0.0, outputs=("tip",)).tip[..., 1]
        elif t == "in_field":
            v = self.s.query(Hp, 1.0, Hp, outputs=("tip",)).tip[..., 1]
        else:  # stroke
            Hop = np.array([self.problem.H_op(h) for h in Hp])
            v = (self.s.query(Hp, 1.0, Hop, outputs=("tip",)).tip[..., 1]
                 - self.s.query(Hp, 1.0, 0.0, outputs=("tip",)).tip[..., 1])
        self.queries += Hp.size
        out = np.array([self.problem.to_si(float(x)) for x in v])
        self.wall_s += time.perf_counter() - t0
        return out

    def eval(self, H_program: float) -> Eval:
        return Eval(float(self.values(H_program)[0]), {})

    def slope(self, H_program: float) -> float:
        lo, hi = self.H_range
        h = 1e-4
        a, b = max(lo, H_program - h), min(hi, H_program + h)
        va, vb = self.values([a, b])
        return float((vb - va) / (b - a))
