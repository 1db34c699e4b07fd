"""Weighted nonlinear least squares of the forward model against the data (scipy.optimize.least_squares).

Residuals r_i = (prediction_i - y_i) / sigma_i with sigma from the data's ``sigma`` column or, without one,
the response's scale (the RMS of that data set's values), so that data sets of different units are commensurate;
the residual variance s² = Σ r_i² / (n - p) then scales the covariance (a fit without sigma estimates it).
The optimiser works in the parameters' fit coordinates (:mod:`.parameters`): log space or scaled by bounds.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..errors import ConvergenceError, ParameterError
from .forward import ForwardModel
from .parameters import Parameter

LOSSES = ("linear", "soft_l1", "huber", "cauchy", "arctan")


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


def weights(fm: ForwardModel) -> list[np.ndarray]:
    out = []
    for e in fm.experiments:
        d = e.data
        if d.sigma is not None:
            out.append(d.sigma)
        else:
            scale = float(np.sqrt(np.mean(d.y ** 2)))
            out.append(np.full(len(d), scale if scale > 0 else 1.0))
    return out


def fit(fm: ForwardModel, params: list[Parameter], loss: str = "linear", diff_step: float = 1e-4,
        max_nfev: int = 200) -> FitResult:
    """Fit ``params`` of ``fm``'s model file to its experiments' data."""
    if loss not in LOSSES:
        raise ParameterError(f"--loss {loss!r}; allowed: {', '.join(LOSSES)}")
    sig = weights(fm)
    y = np.concatenate([e.data.y for e in fm.experiments])
    w = np.concatenate(sig)
    last = {}

    def values_of(x):
        return {p.key: p.from_x(xi) for p, xi in zip(params, x)}

    def resid(x):
        pred = fm.predict(values_of(x))
        last["pred"] = pred
        return (np.concatenate(pred) - y) / w

    x0 = np.array([p.to_x(p.start) for p in params])
    lo = np.array([p.to_x(p.lo) for p in params])
    hi = np.array([p.to_x(p.hi) for p in params])
    # relative FD step in log space is absolute; scale so the step is diff_step in every coordinate
    r = least_squares(resid, x0, bounds=(lo, hi), loss=loss, x_scale=1.0, diff_step=diff_step / np.maximum(np.abs(x0), 1.0),
                      max_nfev=max_nfev, method="trf")
    if r.status <= 0:
        raise ConvergenceError(f"calibration did not converge: {r.message} ({r.nfev} evaluations)")
    res = resid(r.x)   # the predictions of the optimum itself (not of the last finite-difference probe)
    return FitResult(params=params, x=r.x, values=values_of(r.x), residuals=res, jacobian=r.jac,
                     predictions=last["pred"], sigma=sig, cost=float(r.cost), nfev=int(r.nfev), runs=fm.runs,
                     loss=loss, message=r.message)
