"""Uncertainty and identifiability of a fit: 95 % intervals, correlations, and the combinations the data fix.

Covariance of the fit coordinates x: C = s² (JᵀJ)⁺ with s² = Σ r² / (n - p) (residual variance) and J the
Jacobian of the weighted residuals. Identifiability: the SVD J = U S Vᵀ; a direction v_k with
S_k / S_max < ``rtol`` does not change the residuals, so the parameters cannot be separated along it; nor
can they along one whose 95 % half-width t·s/S_k is longer than the bound box along it (the data say less
than the bounds; :func:`.gauss_newton.identifiable`). Such a direction is reported with that half-width
(its bound) and the box length. Then only
the combinations along the other right singular vectors are reported, each with its interval; in log
coordinates a combination Σ a_i ln p_i is the product Π p_i^a_i (a pure field sweep of a magnetic beam fixes
M_r / G: exponents +1, -1), named with exponents rounded to halves when they are that close.
The pseudo-inverse restricts C to the identifiable subspace, so a combination's variance aᵀ C a is finite.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from .fit import FitResult
from .gauss_newton import RTOL, box_extent, identifiable as _identifiable_directions


@dataclass
class Combination:
    """An identifiable combination Π p_i^exponent_i (log coordinates) or Σ a_i x_i (bound-scaled)."""

    name: str
    exponents: dict
    value: float
    lo: float
    hi: float
    singular_value: float


@dataclass
class Report:
    values: dict
    intervals: dict            # {"key": (lo, hi)} 95 %; None for a parameter that is not identifiable alone
    std_x: dict                # standard deviation in the fit coordinate
    correlation: np.ndarray
    singular_values: np.ndarray
    identifiable: bool
    combinations: list = field(default_factory=list)   # when not every parameter is identifiable
    unidentified: list = field(default_factory=list)   # null directions {"key": component}
    # per null direction: its name, its 95 % half-width t·s/S_k in fit coordinates (inf: unseen) and the
    # length of the bound box along it, which the half-width exceeds (or S_k < rtol·S_max)
    unidentified_bounds: list = field(default_factory=list)
    residual_variance: float = 0.0
    dof: int = 0
    rms_weighted: float = 0.0


def _name(params, a, log: bool) -> tuple[str, dict]:
    a = a / a[np.argmax(np.abs(a))]
    if log:
        ex = {p.key: float(np.round(v * 2) / 2) if abs(v * 2 - round(v * 2)) < 0.05 else float(v) for p, v in zip(params, a)}
        parts = [f"{k}" if e == 1 else f"{k}^{e:g}" for k, e in ex.items() if e != 0]
        return " * ".join(parts), ex
    ex = {p.key: float(v) for p, v in zip(params, a)}
    return " + ".join(f"{v:.3g}*x({k})" for k, v in ex.items() if abs(v) > 1e-12), ex


def analyse(fr: FitResult, rtol: float = RTOL) -> Report:
    """The :class:`Report` of a fit."""
    J, r, params = fr.jacobian, fr.residuals, fr.params
    n, p = J.shape
    dof = max(n - p, 1)
    s2 = float(r @ r) / dof
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    lo = np.array([pa.to_x(pa.lo) for pa in params])
    hi = np.array([pa.to_x(pa.hi) for pa in params])
    keep = _identifiable_directions(S, Vt, math.sqrt(s2), dof, lo, hi, rtol)
    Sinv = np.where(keep, 1.0 / np.where(S > 0, S, 1.0), 0.0)
    C = s2 * (Vt.T * Sinv ** 2) @ Vt
    sd = np.sqrt(np.maximum(np.diag(C), 0.0))
    t = float(stats.t.ppf(0.975, dof))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = C / np.outer(sd, sd)
    identifiable = bool(keep.all())
    null = Vt[~keep]
    intervals = {}
    for i, pa in enumerate(params):
        alone = identifiable or np.all(np.abs(null[:, i]) < 1e-2)   # not in any null direction
        intervals[pa.key] = (pa.from_x(fr.x[i] - t * sd[i]), pa.from_x(fr.x[i] + t * sd[i])) if alone else None
    rep = Report(values=dict(fr.values), intervals=intervals, std_x={pa.key: float(s) for pa, s in zip(params, sd)},
                 correlation=corr, singular_values=S, identifiable=identifiable, residual_variance=s2, dof=dof,
                 rms_weighted=float(np.sqrt(np.mean(r ** 2))))
    if not identifiable:
        log = all(pa.log for pa in params)
        rep.unidentified = [{pa.key: float(v) for pa, v in zip(params, row)} for row in null]
        for k in np.flatnonzero(~keep):
            half = t * math.sqrt(s2) / S[k] if S[k] > 0 else math.inf
            rep.unidentified_bounds.append({"name": _name(params, Vt[k], log)[0], "half_width_95": float(half),
                                            "box": box_extent(Vt[k], lo, hi), "singular_value_ratio": float(S[k] / S[0])})
        for k in np.flatnonzero(keep):
            name, ex = _name(params, Vt[k], log)
            a = np.array([ex[pa.key] for pa in params])
            c = float(a @ fr.x)
            sc = float(np.sqrt(max(a @ C @ a, 0.0)))
            if log:
                rep.combinations.append(Combination(name, ex, math.exp(c), math.exp(c - t * sc), math.exp(c + t * sc), float(S[k])))
            else:
                rep.combinations.append(Combination(name, ex, c, c - t * sc, c + t * sc, float(S[k])))
    return rep


def hold_unidentified(fr: FitResult, rep: Report) -> dict:
    """The fitted values with every unidentifiable direction moved back to the start point (the data do not
    decide it: keep what the model file said), as {"key": SI value}; unchanged if that leaves the bounds."""
    if rep.identifiable:
        return dict(fr.values)
    x0 = np.array([p.to_x(p.start) for p in fr.params])
    x = fr.x.copy()
    for row in rep.unidentified:
        v = np.array([row[p.key] for p in fr.params])
        x = x - v * float(v @ (x - x0))
    lo = np.array([p.to_x(p.lo) for p in fr.params])
    hi = np.array([p.to_x(p.hi) for p in fr.params])
    if np.any(x < lo) or np.any(x > hi):
        return dict(fr.values)
    return {p.key: p.from_x(xi) for p, xi in zip(fr.params, x)}
