"""Predictors of a load step: the start of Newton's iteration (geometry-free; the 3-D solver can share them).

:func:`tangent_predictor` (Euler–Newton): from the converged state u_n with the prescribed dofs moved to
their new values, one linear solve with the *converged* tangent K_n of the previous step,
    K_n Δu = −r(u_n; load_{n+1}),   u_pred = u_n + Δu.
The factorisation of K_n is the last one of the previous step's Newton iteration (at its second-last
iterate, ~utol from u_n), so the predictor costs one residual evaluation and one back-substitution, no
factorisation. Why not the first Newton step from u_n, which uses K(u_n; load_{n+1})? In a cooling step the
NiTi law of the new step puts the whole new phase-strain prestress, still out of balance, into the
geometric stiffness of the thin stiff layer; that stress-stiffened tangent under-predicts the bending
increment several times (measured, P2 medium mesh, paper program: first Newton increment 0.02 h where the
step's bending increment is ~0.4 h), and the iteration then alternates between bending corrections
(linearised rotations, each leaving a membrane strain in the stiff layer) and membrane corrections. K_n
carries the equilibrated stress, so it predicts the bending increment as a linearised (incremental) response.

:func:`extrapolate`: the line through the last two converged (s, u) of the segment (the former default).
"""
from __future__ import annotations

import numpy as np

from .linsolve import LinearSolveError


def tangent_predictor(u0: np.ndarray, free: np.ndarray, residual, solver):
    """u0 + Δu with K_n Δu = −r(u0)[free], ``solver`` holding the factorisation of K_n (:mod:`.linsolve`).

    ``u0``: full dof vector at the converged state with the prescribed dofs at their new values;
    ``residual(u) -> r`` (full vector, or None when an element inverted). Returns None (start from u0)
    when the residual or the solve fails or gives non-finite numbers."""
    r = residual(u0)
    if r is None:
        return None
    try:
        du = solver.solve(-r[free])
    except LinearSolveError:
        return None
    if not np.all(np.isfinite(du)):
        return None
    u = u0.copy()
    u[free] += du
    return u


def extrapolate(past, s_next):
    """Predictor: the line through the last two converged (s, u) of the segment, at s_next (None at its start).

    ``past``: [(s, u), ...], newest last. Two entries with the same s (no longer produced by
    :class:`~.solver.StepControl`, whose step has a floor) give the last u instead of a division by zero.
    A quadratic through three was measured: 112 instead of 114 Newton iterations for the paper's program
    (the cooling steps' iterations are not spent on the predictor's error) and a different refusal on the
    fine SVK corner mesh, so it is not offered."""
    if len(past) < 2:
        return None
    (s0, u0), (s1, u1) = past[-2], past[-1]
    if not s1 > s0:
        return u1.copy()
    return u1 + (s_next - s1) / (s1 - s0) * (u1 - u0)
