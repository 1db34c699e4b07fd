"""Design tools: choose the programming field and/or the NiTi thickness for a target bend, stroke or grip force.

SI in, SI out (kA/m, mm, N, MPa; the NiTi thickness also as the fraction h_N = h_N/h); the FE solver and the
surrogate work in the paper's dimensionless units inside.

Targets: ``"residual"`` (tip deflection after the field is removed, the 'field_off' stage), ``"in_field"``
(in the programming field after cooling, 'cooled'), ``"stroke"`` (tip(H_op) − tip(0) of the programmed
finger) and ``"force"`` (blocked grip force at H_op on the end face, :func:`gripper_twin.fe.grip.grip_force`,
for the finger's width). Unknowns: ``"field"``, ``"hN"`` or ``"both"``. ``value=None`` or ``"max"``
maximises the target (Fig. 7). Constraints: the maximum field (kA/m), the NiTi's largest axial phase strain
e_ph,xx and von Mises stress intensity (MPa) over the load history, the finger's length and thickness.

Every answer is verified by an FE run (:attr:`DesignResult.value_fe`, :attr:`DesignResult.verification`).
When the question concerns the shipped surrogate's finger (h_N = 0.1, l = 10 h, the paper's materials) and
the unknown is the programming field, the search runs on the surrogate and one FE run confirms it (secant
corrections on FE runs when it misses by more than ``rtol``); otherwise the search is FE-only (coarse scan,
monotone bracket + Brent, or bounded Brent for a maximum; a 2-D grid + coordinate refinement for both
unknowns). See :mod:`.solve`, :mod:`.search`.

Example: the thickness that maximises the deflection in the field and after the field is removed at
H̄0 = 0.1, as in Fig. 7 (paper: h_N = 0.088 and 0.106). With the mesh and steps of ``gripper-twin paper``'s
default (mesh 'default', 10 steps per stage and field ramp; xatol 1e-3 in h_N) this gives h_N = 0.0862
(u_y/h = 5.556) and 0.1067 (4.313), against the paper sweep's 0.0864 (5.556) and 0.1068 (4.313): 19 FE runs,
1.5-3 min, the 9-point h_N scan being shared by both queries through the FE cache::

    from gripper_twin.design import design
    from gripper_twin.units import PAPER_SCALES

    H0 = PAPER_SCALES.field_to_kA_m(0.1)                       # 89.2 kA/m (G_MAE = 1 MPa)
    like_paper = dict(unknown="hN", H_program_kA_m=H0, max_field_kA_m=H0, mesh="default", steps=10,
                      field_steps=10)
    in_field = design("in_field", "max", **like_paper)          # Fig. 7, blue curve
    residual = design("residual", "max", **like_paper)          # Fig. 7, red curve
    print(in_field.h_N, in_field.value_fe / 5.0)                # h_N, tip u_y / h  (h = 5 mm)
    print(residual.h_N, residual.value_fe / 5.0)

A target value instead. Surrogate-assisted (measured, default preset, loaded 2-core machine): ~10 ms of
surrogate search + one FE run, 3-4 s per query; the same query FE-only takes 6-7 FE runs, 20-30 s::

    r = design("residual", 15.0, unknown="field", max_field_kA_m=150)   # 15 mm residual bend, h_N = 0.1
    r.H_program_kA_m, r.value_fe, r.error_rel, r.timing["wall_s"]
    r.plot("design.png"); r.to_dict()

An unreachable target raises :class:`UnreachableTargetError` (a :class:`~gripper_twin.errors.ParameterError`)
whose message states the best reachable value, where, and what limits it; its ``best_value`` and
``best_design`` attributes carry the same. CLI: ``gripper-twin design --target residual --value 15 --unit mm
--unknown field``.
"""
from .evaluate import FEEvaluator, FEPoint, SurrogateEvaluator, clear_cache, surrogate_applicability
from .plot import plot_design
from .problem import TARGET_LABELS, TARGET_UNITS, TARGETS, UNKNOWNS, DesignProblem
from .result import DesignResult, UnreachableTargetError
from .solve import design, solve

__all__ = ["DesignProblem", "DesignResult", "UnreachableTargetError", "design", "solve", "plot_design",
           "FEEvaluator", "FEPoint", "SurrogateEvaluator", "clear_cache", "surrogate_applicability", "TARGETS",
           "UNKNOWNS", "TARGET_UNITS", "TARGET_LABELS"]
