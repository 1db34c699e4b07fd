"""Calibration: fit a model file's parameters to a real finger's measurements, with uncertainty (issue 19).

:func:`calibrate` reads the data (:mod:`.data`), sets up the experiments (:mod:`.experiment`), fits with the FE
forward model (:mod:`.forward`, :mod:`.fit`), analyses intervals and identifiability (:mod:`.report`);
:func:`write_calibrated` writes the calibrated model file with its provenance (:mod:`.output`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from ..errors import ParameterError
from ..model_file import ModelFile, load_model_file
from .data import Dataset, read_csv
from .experiment import Experiment, experiment_for
from .fit import LOSSES, FitResult, fit
from .forward import ForwardModel
from .parameters import held_with, parameters
from .report import Report, analyse, hold_unidentified


FORWARDS = ("fe", "surrogate")


@dataclass
class Calibration:
    model_file: ModelFile          # the input
    experiments: list
    fit: FitResult
    report: Report
    values: dict                   # what the calibrated model file gets (unidentified directions held at the start)
    forward: ForwardModel          # or a SurrogateForward (forward="surrogate")
    wall_s: float


def calibrate(model, data, fit_keys, program=None, loss: str = "linear", steps: int = 2,
              method: str = "gauss-newton", warm_start: bool = True, forward: str = "fe") -> Calibration:
    """Calibrate ``model`` (a path or :class:`ModelFile`) against ``data`` (paths or :class:`Dataset`) by
    fitting the model-file keys ``fit_keys``; ``program``: a program file for every data set (None: the
    default experiment of each, see :mod:`.experiment`); ``loss``: least_squares' loss; ``method``: the optimiser
    (:func:`.fit.fit`: "gauss-newton" with the FE tangent's sensitivities, or "trf", the earlier finite-difference
    ``least_squares``); ``warm_start``: start the FE runs from the previous parameter set's solution where the
    runs are path independent (:mod:`.warm`; False: every run cold, the same result to the Newton tolerance);
    ``forward``: "fe", or "surrogate" (:mod:`.surrogate_forward`: the shipped table where it covers the
    parameter set, the FE elsewhere)."""
    t0 = time.perf_counter()
    mf = model if isinstance(model, ModelFile) else load_model_file(model)
    sets = [d if isinstance(d, Dataset) else read_csv(d) for d in data]
    exps = [experiment_for(d, program, steps) for d in sets]
    params = parameters(mf, list(fit_keys))
    if forward not in FORWARDS:
        raise ParameterError(f"--forward {forward!r}; allowed: {', '.join(FORWARDS)}")
    fm = ForwardModel(mf, exps, held_with(mf, list(fit_keys)), warm_start=warm_start)
    if forward == "surrogate":
        from .surrogate_forward import SurrogateForward

        fm = SurrogateForward(fm)
    fr = fit(fm, params, loss, method=method)
    rep = analyse(fr)
    values = hold_unidentified(fr, rep)
    if values != fr.values and not _same_fit(fm, fr, values):
        values = dict(fr.values)   # the direction was only nearly unidentifiable: moving along it changes the fit
    return Calibration(mf, exps, fr, rep, values, fm, time.perf_counter() - t0)


def _same_fit(fm, fr, values, rtol: float = 1e-3) -> bool:
    """True if ``values`` fit the data as well as the optimum (weighted residual norm within ``rtol``)."""
    import numpy as np

    pred = np.concatenate(fm.predict(values))
    y = np.concatenate([e.data.y for e in fm.experiments])
    r = (pred - y) / np.concatenate(fr.sigma)
    return float(np.linalg.norm(r)) <= (1 + rtol) * float(np.linalg.norm(fr.residuals)) + 1e-12


__all__ = ["Calibration", "calibrate", "read_csv", "Dataset", "Experiment", "LOSSES"]
