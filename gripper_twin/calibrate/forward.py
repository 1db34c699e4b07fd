"""The forward model: SI parameter values -> predicted responses of every experiment, by FE runs.

A parameter set is applied to the model file's SI tables (``apply_overrides``), read back into a dimensionless
model and its scales (a fitted shear modulus changes the stress and field units), and every experiment's
program is run. The discretised finger (mesh, bases, factorisation caches) is built once per geometry and
solver setting and reused: only materials change between evaluations. Within a sweep each point starts from
the previous solution. ``model.solver.dimension`` selects the solver (2-D Cantilever or 3-D Finger3D).
:meth:`ForwardModel.predict_and_jacobian` adds d(prediction)/d(fit coordinate) from the FE tangent
(:mod:`.sensitivity`) or, where that does not apply, from finite differences of whole runs.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..fe.linsolve import thread_limit
from ..model_file import ModelFile, model_from_tables
from . import sensitivity
from .experiment import Experiment, build_program

FD_STEP = 1e-4            # forward-difference step in the fit coordinates (relative 1e-4 in log space)
SENSITIVITY_STEP = 1e-4   # central-difference step of the residual in the fit coordinates


def _values(params, x) -> dict:
    return {p.key: p.from_x(float(xi)) for p, xi in zip(params, x)}


def _make_solver(model):
    """The 2-D Cantilever or the 3-D Finger3D by ``model.solver.dimension`` (:func:`gripper_twin.fe.finger3d.make_finger`)."""
    from ..fe.finger3d import make_finger

    return make_finger(model)


def response_of(result, exp: Experiment, scales, model) -> np.ndarray:
    """The predicted response of every data row (rows in the file's order), in the response's unit."""
    names = [s.name for s in result.program.segments]
    r = exp.data.response
    out = np.empty(len(names))
    for i, nm in enumerate(names):
        rec = result.stages[nm]
        if r == "tip_deflection_mm":
            out[i] = scales.length_to_mm(rec.tip_uy)
        elif r == "deflection_over_length":
            out[i] = rec.tip_uy / model.geometry.length
        elif r == "tip_rotation_deg":
            out[i] = math.degrees(rec.tip_rotation)
        else:  # force_N: the finger pushes the object with minus the held face's reaction (fe.grip)
            width = model.geometry.width
            if width is None:
                raise ParameterError("force_N data need the finger's width (geometry.width_mm of the model file)")
            out[i] = scales.force_to_N(-result.reactions[nm]["held"][1], width * scales.h_m)
    y = np.empty(len(names))
    y[exp.order] = out
    return y


class ForwardModel:
    """``predict(values)`` for ``values`` {"table.key": SI value} on top of the model file ``base``."""

    def __init__(self, base: ModelFile, experiments: list[Experiment], fixed: dict | None = None):
        self.base = base
        self.experiments = experiments
        self.fixed = dict(fixed or {})   # overrides held with every parameter set (e.g. the MAE Poisson ratio)
        self._solvers: dict = {}
        self.runs = 0

    def model_file(self, values: dict) -> ModelFile:
        tables = {k: v for k, v in self.base.si.items()}
        return model_from_tables(tables, {**self.fixed, **{k: float(v) for k, v in values.items()}})

    def _solver(self, model):
        """The finger of ``model``'s geometry and solver settings, built once and given ``model``'s materials: the
        mesh, bases, sparsity patterns and PARDISO's symbolic analyses are reused across parameter sets."""
        key = (model.geometry, model.solver)
        s = self._solvers.get(key)
        if s is None:
            s = self._solvers[key] = _make_solver(model)
        s.model = model
        return s

    def predict(self, values: dict) -> list[np.ndarray]:
        """Predicted responses, one array per experiment (rows in the file's order)."""
        mf = self.model_file(values)
        out = []
        for exp in self.experiments:
            prog = build_program(exp, mf.scales, mf.width_m)
            res = self._solver(mf.model).run(prog)
            self.runs += 1
            out.append(response_of(res, exp, mf.scales, mf.model))
        return out

    def predict_and_jacobian(self, params, x, fd_step: float = FD_STEP, delta: float = SENSITIVITY_STEP):
        """Predictions at the fit coordinates ``x`` of ``params`` and their derivatives d(prediction)/dx, one
        (rows × parameters) array per experiment. Columns of :data:`.sensitivity.SENSITIVE_KEYS` come from the
        tangent (:mod:`.sensitivity`) when the run is path independent; the others from forward differences of
        whole runs with step ``fd_step`` in x."""
        x = np.asarray(x, float)
        values = _values(params, x)
        mf = self.model_file(values)
        tangent = [j for j, p in enumerate(params) if p.key in sensitivity.SENSITIVE_KEYS]
        pert = {}
        for j in tangent:
            ends = []
            for sign in (1.0, -1.0):
                xj = x.copy()
                xj[j] += sign * delta
                ends.append(self.model_file(_values(params, xj)))
            pert[j] = ends
        preds, jacs, need_fd = [], [], set(j for j in range(len(params)) if j not in tangent)
        for exp in self.experiments:
            prog = build_program(exp, mf.scales, mf.width_m)
            solver = self._solver(mf.model)
            res = solver.run(prog, keep_states=bool(tangent))
            self.runs += 1
            preds.append(response_of(res, exp, mf.scales, mf.model))
            J = np.full((len(exp.data), len(params)), np.nan)
            if tangent and sensitivity.applicable(res, exp, solver.initial_state().niti):
                g0 = mf.scales.G_MAE_Pa
                per = [(mp.model, build_program(exp, mp.scales, mp.width_m), mp.scales.G_MAE_Pa / g0,
                        mm.model, build_program(exp, mm.scales, mm.width_m), mm.scales.G_MAE_Pa / g0, 2.0 * delta)
                       for mp, mm in (pert[j] for j in tangent)]
                with thread_limit(mf.model.solver.threads):
                    J[:, tangent] = sensitivity.response_sensitivities(solver, res, exp, mf.scales, per)
            else:
                need_fd.update(tangent)
            jacs.append(J)
        for j in sorted(need_fd):
            xj = x.copy()
            xj[j] += fd_step
            for J, p0, p1 in zip(jacs, preds, self.predict(_values(params, xj))):
                J[:, j] = (p1 - p0) / fd_step
        return preds, jacs
