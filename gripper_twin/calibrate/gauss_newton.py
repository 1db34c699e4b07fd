"""Gauss–Newton in the identifiable subspace, stopped on the parameters' own uncertainty scale.

Each iteration takes the weighted residuals r and their Jacobian J at x, and the SVD J = U S Vᵀ. A direction
v_k with S_k < ``rtol``·S_max, or whose 95 % interval is longer than the bound box along it (:func:`identifiable`,
the report's test at the optimum, with the residual the linearised problem would leave), is one the data do not
decide: the step is the minimum-norm Gauss–Newton step dx = −Σ_k v_k (u_kᵀ r) / S_k over the others, so
nothing moves along an unidentifiable direction (the start's component is kept, as the report says) and the
optimiser never walks a flat valley. The standard deviation of the fit along v_k is σ_k = s / S_k with
s² = Σ r² / (n − p), so the step along v_k is |u_kᵀ r| / s of them: the iteration has converged when every
component of the (bound-clipped) step is below ``tau`` σ_k (default 0.05: the remaining error moves the 95 %
interval by under 3 % of its half-width), or the step is below 1e-10 in the fit coordinates. A step that
does not lower the cost is halved (at most ``max_halvings`` times; an FE failure at the trial point counts as
no decrease); if none lowers it, x is a minimum to the resolution of the forward model and is returned,
unless the forward model failed at one of the trial points (then :class:`ConvergenceError`, one line).

Robust losses (those of ``scipy.optimize.least_squares`` with f_scale = 1: cost ½ Σ ρ(r²)) by iteratively
reweighted least squares: r and J scaled by √ρ′(r²) at each iterate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..errors import ConvergenceError

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")
TAU = 0.05            # stop when the step is below TAU standard deviations along every identifiable direction
RTOL = 1e-3           # = report.RTOL: singular-value ratio below which a direction is not identifiable
XTOL = 1e-10


def box_extent(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Length of the bound box [lo, hi] along the unit direction ``v`` (the smallest side over |v_i|)."""
    a = np.abs(v)
    m = a > 1e-12
    return float(np.min((hi - lo)[m] / a[m])) if m.any() else np.inf


def identifiable(S: np.ndarray, Vt: np.ndarray, s: float, dof: int, lo, hi, rtol: float = RTOL) -> np.ndarray:
    """Mask of the identifiable right singular vectors: S_k ≥ ``rtol``·S_max (the residuals see the direction)
    and its 95 % half-width t·s/S_k is shorter than the bound box along it (the data say more than the bounds).
    ``s``: the residual standard deviation, ``dof`` = n − p."""
    if not S.size or S[0] <= 0:
        return np.zeros(len(S), bool)
    t = float(stats.t.ppf(0.975, max(dof, 1)))
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    with np.errstate(divide="ignore"):
        half = t * s / S
    return (S > rtol * S[0]) & np.array([h < box_extent(v, lo, hi) for h, v in zip(half, Vt)])


def rho(loss: str, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ρ(z) and ρ′(z) of ``loss`` at z = r² (scipy's definitions, f_scale = 1)."""
    if loss == "linear":
        return z, np.ones_like(z)
    if loss == "soft_l1":
        t = np.sqrt(1.0 + z)
        return 2.0 * (t - 1.0), 1.0 / t
    if loss == "huber":
        big = z > 1.0
        sz = np.sqrt(np.where(big, z, 1.0))
        return np.where(big, 2.0 * sz - 1.0, z), np.where(big, 1.0 / sz, 1.0)
    if loss == "cauchy":
        return np.log1p(z), 1.0 / (1.0 + z)
    if loss == "arctan":
        return np.arctan(z), 1.0 / (1.0 + z ** 2)
    raise ValueError(loss)


@dataclass
class GaussNewtonResult:
    x: np.ndarray
    r: np.ndarray          # weighted residuals at x (not scaled by the loss)
    J: np.ndarray          # their Jacobian at x (scaled by √ρ′ for a robust loss: JᵀJ approximates the Hessian)
    cost: float            # ½ Σ ρ(r²)
    evaluations: int
    iterations: int
    message: str


def gauss_newton(resid_jac, x0, lo, hi, loss: str = "linear", tau: float = TAU, rtol: float = RTOL,
                 max_evaluations: int = 60, max_halvings: int = 8) -> GaussNewtonResult:
    """Minimise ½ Σ ρ(r(x)²) over the box [lo, hi]; ``resid_jac(x) -> (r, J)`` (see the module docstring)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    x = np.clip(np.asarray(x0, float), lo, hi)
    r, J = resid_jac(x)
    n_eval, it = 1, 0
    while True:
        z = r * r
        f, d1 = rho(loss, z)
        cost = 0.5 * float(f.sum())
        w = np.sqrt(d1)
        rs, Js = w * r, w[:, None] * J
        U, S, Vt = np.linalg.svd(Js, full_matrices=False)
        n, p = Js.shape
        s = max(float(np.sqrt(rs @ rs / max(n - p, 1))), 1e-12)
        # the statistical test uses the residual the linearised problem would leave (far from the optimum the
        # current residual is mostly misfit, not noise)
        seen = S > rtol * S[0] if S.size and S[0] > 0 else np.zeros(len(S), bool)
        left = max(float(rs @ rs) - float(np.sum((U[:, seen].T @ rs) ** 2)), 0.0)
        keep = identifiable(S, Vt, max(float(np.sqrt(left / max(n - p, 1))), 1e-12), n - p, lo, hi, rtol)
        g = U[:, keep].T @ rs
        dx = -(Vt[keep].T @ (g / S[keep]))
        step = np.clip(x + dx, lo, hi) - x
        sd = float(np.abs(S[keep] * (Vt[keep] @ step)).max() / s) if keep.any() else 0.0
        if sd <= tau or np.abs(step).max() <= XTOL:
            return GaussNewtonResult(x, r, Js, cost, n_eval, it, f"converged: step {sd:.2g} standard deviations "
                                     f"(tolerance {tau:g}) after {it} iterations")
        lam, accepted, failure = 1.0, False, None
        for _ in range(max_halvings + 1):
            if n_eval >= max_evaluations:
                raise ConvergenceError(f"calibration did not converge in {max_evaluations} evaluations of the forward "
                                       f"model (last step {sd:.3g} standard deviations)")
            xt = np.clip(x + lam * dx, lo, hi)
            try:
                rt, Jt = resid_jac(xt)
                ct = 0.5 * float(rho(loss, rt * rt)[0].sum())
            except ConvergenceError as e:
                ct, failure = np.inf, failure or e
            n_eval += 1
            if np.isfinite(ct) and ct <= cost:
                x, r, J, accepted = xt, rt, Jt, True
                break
            lam *= 0.5
        it += 1
        if not accepted and failure is not None:
            # no trial point lowered the cost and the forward model failed at some: not a minimum, a failure
            raise ConvergenceError(f"calibration stopped: no point along the step ({sd:.3g} standard deviations) "
                                   f"lowered the cost and the forward model failed at one: {failure}")
        if not accepted:
            return GaussNewtonResult(x, r, Js, cost, n_eval, it, "converged: no step along the Gauss–Newton direction "
                                     "lowers the cost (a minimum to the resolution of the forward model)")
