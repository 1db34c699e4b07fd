"""The forward model: SI parameter values -> predicted responses of every experiment, by FE runs.

A parameter set is applied to the model file's SI tables (``apply_overrides``), read back into a dimensionless
model and its scales (a fitted shear modulus changes the stress and field units), and every experiment's
program is run. The discretised finger (mesh, bases, factorisation caches) is built once per geometry and
solver setting and reused: only materials change between evaluations. Within a sweep each point starts from
the previous solution; between parameter sets a path-independent run starts every segment end from the
previous parameter set's converged solution there (extrapolated by the tangent sensitivities), a path-dependent
one every load step (:mod:`.warm`, with the cold path as the fallback).
``model.solver.dimension`` selects the solver (2-D Cantilever or 3-D Finger3D).
:meth:`ForwardModel.predict_and_jacobian` adds d(prediction)/d(fit coordinate) from the FE tangent
(:mod:`.sensitivity`) or, where that does not apply, from finite differences of whole runs.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..fe.linsolve import thread_limit
from ..model_file import ModelFile, model_from_tables
from . import sensitivity, warm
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

    def __init__(self, base: ModelFile, experiments: list[Experiment], fixed: dict | None = None,
                 warm_start: bool = True):
        self.base = base
        self.experiments = experiments
        self.fixed = dict(fixed or {})   # overrides held with every parameter set (e.g. the MAE Poisson ratio)
        self.warm_start = warm_start     # False: every run cold (from the undeformed finger, all load steps)
        self._solvers: dict = {}
        # warm starts per (geometry, solver settings, experiment): the segment ends of the last run, and of the
        # last run with tangent sensitivities together with their derivatives (:class:`.warm.Seed`)
        self._last: dict = {}
        self._anchor: dict = {}
        self._params: dict = {}          # key -> Parameter (fit coordinates) of the anchors
        self.runs = 0
        self.warm_runs = 0               # runs started from the previous parameter set's solution
        self.warm_fallbacks = 0          # of those, segments (run_warm) or runs (run_stepwise) redone cold

    @property
    def newton_iterations(self) -> int:
        """Newton iterations of every FE run so far (all fingers; failed warm attempts included)."""
        return sum(s.counters.newton for s in self._solvers.values())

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

    def _seed_guesses(self, seed, values: dict, prog):
        """``seed``'s warm starts at ``values`` (:meth:`.warm.Seed.guesses`) for ``prog``, None if it has no start
        near them."""
        if seed is None:
            return None
        if len(seed.ends) != (sum(g.steps for g in prog.segments) if seed.steps else len(prog.segments)):
            return None
        x = None
        if seed.dudx is not None and all(k in values for k in seed.keys):
            x = [self._params[k].to_x(float(values[k])) for k in seed.keys]
        return seed.guesses(values, x)

    def _run(self, i: int, mf: ModelFile, values: dict):
        """(finger, result, key) of experiment ``i`` at the model file ``mf`` of ``values``: warm from the seed of
        the previous runs (:mod:`.warm`: segment ends by :func:`.warm.run_warm` when this program and that run are
        path independent, every load step by :func:`.warm.run_stepwise` after a path-dependent run without step
        cuts), else cold; the states are kept (they seed the next run). A warm run that failed, or left the NiTi
        state in an isothermal program (it cannot at a constant temperature), is redone cold."""
        exp = self.experiments[i]
        prog = build_program(exp, mf.scales, mf.width_m)
        solver = self._solver(mf.model)
        key = (mf.model.geometry, mf.model.solver, i)
        n0 = solver.initial_state().niti
        iso = warm.isothermal(prog)
        res = guesses = None
        last = self._last.get(key)
        if self.warm_start and last is not None and last.steps:     # path dependent: step by step
            guesses = self._seed_guesses(last, values, prog)
            if guesses is not None:
                res = warm.run_stepwise(solver, prog, guesses)
                self.warm_runs += 1
                self.warm_fallbacks += res is None
        elif self.warm_start and iso:
            # the anchor's extrapolation if it is near enough, else the last run's ends if they are
            for seed in (self._anchor.get(key), last):
                guesses = self._seed_guesses(seed, values, prog)
                if guesses is not None:
                    break
            if guesses is not None:
                res, fell = warm.run_warm(solver, prog, guesses)
                self.warm_runs += 1
                self.warm_fallbacks += fell
                if not warm.elastic(res, n0):
                    res = None
        if res is None:
            res = solver.run(prog, keep_states=True)
        self._last.pop(key, None)
        vals = {k: float(v) for k, v in values.items()}
        if iso and warm.elastic(res, n0):
            self._last[key] = warm.Seed(warm.stage_ends(res), vals)
        elif (steps := warm.step_states(res)) is not None:
            self._last[key] = warm.Seed(steps, vals, steps=True)
        self.runs += 1
        return solver, res, key

    def predict(self, values: dict) -> list[np.ndarray]:
        """Predicted responses, one array per experiment (rows in the file's order)."""
        mf = self.model_file(values)
        out = []
        for i, exp in enumerate(self.experiments):
            res = self._run(i, mf, values)[1]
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
        for i, exp in enumerate(self.experiments):
            solver, res, key = self._run(i, mf, values)
            preds.append(response_of(res, exp, mf.scales, mf.model))
            J = np.full((len(exp.data), len(params)), np.nan)
            if tangent and sensitivity.applicable(res, exp, solver.initial_state().niti):
                g0 = mf.scales.G_MAE_Pa
                per = [(mp.model, build_program(exp, mp.scales, mp.width_m), mp.scales.G_MAE_Pa / g0,
                        mm.model, build_program(exp, mm.scales, mm.width_m), mm.scales.G_MAE_Pa / g0, 2.0 * delta)
                       for mp, mm in (pert[j] for j in tangent)]
                dofs = [] if key in self._last and not self._last[key].steps else None
                with thread_limit(mf.model.solver.threads):
                    J[:, tangent] = sensitivity.response_sensitivities(solver, res, exp, mf.scales, per, dofs)
                if dofs is not None:
                    # the anchor of the next warm starts: du/dx in every fit coordinate (0 for the others')
                    full = [np.zeros((D.shape[0], len(params))) for D in dofs]
                    for F, D in zip(full, dofs):
                        F[:, tangent] = D
                    self._params.update({p.key: p for p in params})
                    self._anchor[key] = warm.Seed(self._last[key].ends, None, x.copy(), tuple(p.key for p in params),
                                                  full)
            else:
                need_fd.update(tangent)
            jacs.append(J)
        for j in sorted(need_fd):
            xj = x.copy()
            xj[j] += fd_step
            for J, p0, p1 in zip(jacs, preds, self.predict(_values(params, xj))):
                J[:, j] = (p1 - p0) / fd_step
        return preds, jacs
