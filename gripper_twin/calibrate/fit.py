"""Weighted nonlinear least squares of the forward model against the data (scipy.optimize.least_squares).

Residuals r_i = (prediction_i - y_i) / sigma_i with sigma from the data's ``sigma`` column or, without one,
the response's scale (the RMS of that data set's values), so that data sets of different units are commensurate;
the residual variance s² = Σ r_i² / (n - p) then scales the covariance (a fit without sigma estimates it).
The optimiser works in the parameters' fit coordinates (:mod:`.parameters`): log space or scaled by bounds;
by default a Gauss–Newton iteration in the identifiable subspace (:mod:`.gauss_newton`) with the FE tangent's
sensitivities (:mod:`.sensitivity`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..errors import ConvergenceError, ParameterError
from .gauss_newton import LOSSES, TAU, gauss_newton
from .parameters import Parameter

METHODS = ("gauss-newton", "trf")


@dataclass
class FitResult:
    params: list[Parameter]
    x: np.ndarray              # fit coordinates at the optimum
    values: dict               # {"key": SI value}
    residuals: np.ndarray      # weighted, all data sets concatenated
    jacobian: np.ndarray       # d residuals / d x at the optimum
    predictions: list          # per data set, in the response's unit
    sigma: list                # per data set, the weights used
    cost: float
    nfev: int
    runs: int
    loss: str
    message: str


def weights(fm) -> list[np.ndarray]:
    out = []
    for e in fm.experiments:
        d = e.data
        if d.sigma is not None:
            out.append(d.sigma)
        else:
            scale = float(np.sqrt(np.mean(d.y ** 2)))
            out.append(np.full(len(d), scale if scale > 0 else 1.0))
    return out


def fit(fm, params: list[Parameter], loss: str = "linear", method: str = "gauss-newton", diff_step: float = 1e-4,
        max_nfev: int = 200, tau: float = TAU) -> FitResult:
    """Fit ``params`` of ``fm``'s model file to its experiments' data.

    ``method`` "gauss-newton" (default, :mod:`.gauss_newton`): steps in the identifiable subspace only, stopped
    when the step is below ``tau`` standard deviations, with the forward model's Jacobian
    (``fm.predict_and_jacobian``: the FE tangent's sensitivities) or, for a model without one, forward
    differences of step ``diff_step`` in the fit coordinates; "trf": ``scipy.optimize.least_squares`` with
    finite differences (the earlier method, kept for comparison: it walks an unidentifiable direction until its
    own tolerances)."""
    if loss not in LOSSES:
        raise ParameterError(f"--loss {loss!r}; allowed: {', '.join(LOSSES)}")
    if method not in METHODS:
        raise ParameterError(f"method {method!r}; allowed: {', '.join(METHODS)}")
    sig = weights(fm)
    y = np.concatenate([e.data.y for e in fm.experiments])
    w = np.concatenate(sig)
    x0 = np.array([p.to_x(p.start) for p in params])
    lo = np.array([p.to_x(p.lo) for p in params])
    hi = np.array([p.to_x(p.hi) for p in params])
    if method == "trf":
        return _fit_trf(fm, params, loss, diff_step, max_nfev, sig, y, w, x0, lo, hi)
    last = {}

    def resid_jac(x):
        if hasattr(fm, "predict_and_jacobian"):
            pred, jac = fm.predict_and_jacobian(params, x, fd_step=diff_step)
            J = np.concatenate(jac) / w[:, None]
        else:
            pred = fm.predict(_values(params, x))
            J = np.empty((len(y), len(params)))
            for j in range(len(params)):
                xj = x.copy()
                xj[j] += diff_step
                J[:, j] = ((np.concatenate(fm.predict(_values(params, xj))) - np.concatenate(pred)) / w) / diff_step
        r = (np.concatenate(pred) - y) / w
        last[x.tobytes()] = pred
        return r, J

    res = gauss_newton(resid_jac, x0, lo, hi, loss=loss, tau=tau, max_evaluations=max_nfev)
    return FitResult(params=params, x=res.x, values=_values(params, res.x), residuals=res.r, jacobian=res.J,
                     predictions=last[res.x.tobytes()], sigma=sig, cost=res.cost, nfev=res.evaluations,
                     runs=getattr(fm, "runs", 0), loss=loss, message=res.message)


def _values(params, x) -> dict:
    return {p.key: p.from_x(float(xi)) for p, xi in zip(params, x)}


def _fit_trf(fm, params, loss, diff_step, max_nfev, sig, y, w, x0, lo, hi) -> FitResult:
    last = {}

    def resid(x):
        pred = fm.predict(_values(params, x))
        last["pred"] = pred
        return (np.concatenate(pred) - y) / w

    # relative FD step in log space is absolute; scale so the step is diff_step in every coordinate
    r = least_squares(resid, x0, bounds=(lo, hi), loss=loss, x_scale=1.0, diff_step=diff_step / np.maximum(np.abs(x0), 1.0),
                      max_nfev=max_nfev, method="trf")
    if r.status <= 0:
        raise ConvergenceError(f"calibration did not converge: {r.message} ({r.nfev} evaluations)")
    res = resid(r.x)   # the predictions of the optimum itself (not of the last finite-difference probe)
    return FitResult(params=params, x=r.x, values=_values(params, r.x), residuals=res, jacobian=r.jac,
                     predictions=last["pred"], sigma=sig, cost=float(r.cost), nfev=int(r.nfev),
                     runs=getattr(fm, "runs", 0), loss=loss, message=r.message)
