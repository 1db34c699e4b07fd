"""Direct sensitivities of the stage-end responses to material parameters, by the FE tangent.

At a converged equilibrium r(u; p) = 0 the implicit-function theorem gives du/dp = −K⁻¹ ∂r/∂p on the free dofs
(K = ∂r/∂u, the tangent): one back-substitution per parameter with the tangent at the stage end, instead of a
whole FE run per parameter for a finite-difference Jacobian. ∂r/∂p is a central difference of the residual at
fixed u between the models at p ± δ (two assemblies, no Newton). The residual is dimensionless in the stress
unit G_MAE, which the fitted shear modulus changes: the SI residual is G·r̄, so ∂r/∂p = (G₊ r̄₊ − G₋ r̄₋) / (2δ G₀)
in the units of the nominal tangent; the loads of the perturbed models (the field in units of √(G/μ0), a tip
force in G h) come from their own programs.

Exact when the run is path independent: nothing transforms (the NiTi phase fraction and phase strain stay at
their initial values over the run, e.g. κ = 0 at a constant temperature), so each stage end is an elastic
equilibrium of the current parameters; only parameters that change neither the mesh nor the NiTi kinetics
(:data:`SENSITIVE_KEYS`) qualify, and only kinematic responses (a blocked force is a reaction: finite
differences). The caller falls back to finite differences of whole runs otherwise (:func:`applicable`).
"""
from __future__ import annotations

import math

import numpy as np

from ..fe import niti
from ..fe.program import ramp

#: model-file keys whose sensitivity the tangent gives: MAE elasticity and magnetisation, NiTi elastic constants
SENSITIVE_KEYS = ("mae.shear_modulus_kPa", "mae.shear_modulus_MPa", "mae.bulk_modulus_kPa", "mae.bulk_modulus_MPa",
                  "mae.lame_kPa", "mae.lame_MPa", "mae.poisson", "mae.remanent_magnetization_kA_m",
                  "mae.remanent_flux_density_mT", "mae.magnetization_angle_deg", "niti.E_A_MPa", "niti.E_M_MPa",
                  "niti.nu")
KINEMATIC = ("tip_deflection_mm", "deflection_over_length", "tip_rotation_deg")


def applicable(result, exp, initial_niti) -> bool:
    """True if ``result`` (a run with ``keep_states``) of experiment ``exp`` is path independent (see the module
    docstring) and its response is kinematic."""
    if exp.data.response not in KINEMATIC or not result.states:
        return False
    n0 = initial_niti
    return all(np.array_equal(s.niti.phi, n0.phi) and np.array_equal(s.niti.e_ph, n0.e_ph) for s in result.states)


def stage_loads(program) -> list:
    """The load at the end of every segment of ``program``."""
    out, load = [], program.initial
    for seg in program.segments:
        load = ramp(load, seg, 1.0)
        out.append(load)
    return out


def _residual(solver, model, state, load) -> np.ndarray:
    """Full residual of ``solver``'s discretisation with the materials of ``model`` at ``state.u`` under ``load``."""
    nominal = solver.model
    solver.model = model
    try:
        coeffs = (niti.step_coefficients(model.niti, state.niti, load.Theta, model.solver.integrator)
                  if solver.g_niti.n_elements else None)
        r, _, _ = solver.residual_and_tangent(state.u, solver.laws(coeffs, load), solver.external_force(load), None,
                                              want_noise=False)
    finally:
        solver.model = nominal
    return r


def _kinematic_rate(solver, u, du, response, scales, model) -> float:
    """d(response)/dp from du/dp (central difference of the tip kinematics along du: exact for ux, uy)."""
    eps = 1e-3 / max(float(np.abs(du).max()), 1e-300)
    a = np.array(solver.tip_kinematics(u + eps * du))
    b = np.array(solver.tip_kinematics(u - eps * du))
    d = (a - b) / (2.0 * eps)
    if response == "tip_deflection_mm":
        return scales.length_to_mm(d[1])
    if response == "deflection_over_length":
        return d[1] / model.geometry.length
    return math.degrees(d[2])


def response_sensitivities(solver, result, exp, scales, perturbed, dofs: list | None = None) -> np.ndarray:
    """d(response)/dx_j of every data row (file order) × parameter j.

    ``solver``: the finger that ran ``result`` (its model the nominal one); ``perturbed``: per parameter j a tuple
    (model₊, program₊, G₊, model₋, program₋, G₋, 2δ) of the models at x_j ± δ, their programs of ``exp`` and their
    shear moduli relative to the nominal one. ``dofs``: if a list, du/dx (full dofs × parameters, zero at the
    prescribed dofs) of every segment end is appended to it, in program order."""
    model = solver.model
    segs = result.program.segments
    last = {rec.stage: i for i, rec in enumerate(result.history)}
    loads = [(stage_loads(pp), stage_loads(pm)) for _, pp, _, _, pm, _, _ in perturbed]
    out = np.empty((len(segs), len(perturbed)))
    for k, seg in enumerate(segs):
        state = result.states[last[seg.name]]
        cons = solver.constraints(seg, state.u)
        coeffs = (niti.step_coefficients(model.niti, state.niti, state.load.Theta, model.solver.integrator)
                  if solver.g_niti.n_elements else None)
        lin, sc = solver.factor_tangent(state.u, solver.laws(coeffs, state.load), cons)
        free = sc.free
        dudx = np.zeros((state.u.size, len(perturbed))) if dofs is not None else None
        for j, ((mp, _, gp, mm, _, gm, two_delta), (lp, lm)) in enumerate(zip(perturbed, loads)):
            dr = (gp * _residual(solver, mp, state, lp[k]) - gm * _residual(solver, mm, state, lm[k]))[free] / two_delta
            du = np.zeros_like(state.u)
            du[free] = -lin.solve(dr)
            out[k, j] = _kinematic_rate(solver, state.u, du, exp.data.response, scales, model)
            if dudx is not None:
                dudx[:, j] = du
        if dofs is not None:
            dofs.append(dudx)
    y = np.empty_like(out)
    y[exp.order] = out
    return y
