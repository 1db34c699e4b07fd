"""Warm starts of the forward model's FE runs from the previous parameter set's solution.

A calibration runs the same experiments at parameter sets a few per cent apart (Gauss–Newton iterates, their
step-halving trials, finite-difference columns); a parameter change that small moves the solution little. When
a run is path independent — an isothermal program (κ = 0: the NiTi neither transforms nor gains phase strain,
so every segment end is an elastic equilibrium of the current parameters, whatever the load path to it) whose
NiTi state indeed stays at its initial value — :func:`run_warm` solves each segment end in one Newton solve at
the segment's final load, starting from the previous parameter set's converged dofs at that end (no
intermediate load steps); the constraints are the cold path's (from this run's previous segment
end). A segment whose Newton fails from the warm start is rerun from this run's previous segment end by the
cold path (:meth:`~gripper_twin.fe.solver.Cantilever.run`: its load steps, step cuts and predictor), so either
way every segment end is the cold path's equilibrium to the Newton tolerance (``solver.utol``, ``rtol``).

The start (:class:`Seed`): the segment ends u_k(x₀) of the last run with tangent sensitivities, extrapolated to
first order, u_k(x₀) + (du_k/dx)(x − x₀) with du_k/dx = −K⁻¹ ∂r/∂x from :mod:`.sensitivity` (already computed for
the Jacobian, so free; its error is O(|x − x₀|²) instead of O(|x − x₀|)) while that change stays below
:data:`MAX_CHANGE` of max|u|; without sensitivities (finite-difference columns, the trf optimiser), the last run's
segment ends themselves while no parameter moved by more than :data:`MAX_PLAIN`; otherwise the run is cold. The
thresholds, measured on the bi-layer's 12-point sweep (the cold path: 37 Newton iterations): extrapolated from a
first-order change of ≈ 23 % 60 iterations, 3.5 % 36, 0.8 % 32, 5·10⁻⁶ 20 (one or two per point); the ends
themselves after a 3 % parameter change 44, after 0.1 % 24.

A path-dependent run (the NiTi transforms, e.g. cooling through M_s) depends on its load steps, so
:func:`run_stepwise` keeps them: every nominal load step of the program, in the cold path's order and at its
fractions k/n, starts Newton from the previous parameter set's converged dofs at that step instead of the tangent
predictor, with the NiTi state carried through this run's own steps. It is used only when the previous run took
no step cuts (its steps are then the nominal ones) and no parameter moved by more than :data:`MAX_PLAIN` (the
finite-difference columns of whole runs: NiTi kinetics, temperatures); if Newton fails at any step the whole
run is redone cold. Equal to the cold path to the Newton tolerance whenever the cold path takes no cuts either.

Within one run the cold path already starts every load step from the previous converged state (the previous
field point of a sweep, advanced by the tangent predictor of :mod:`gripper_twin.fe.predictor`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..fe.linsolve import thread_limit
from ..fe.program import Program, ramp
from ..fe.results import ProgramResult
from ..fe.solver import StepFailure
from .sensitivity import stage_loads


MAX_CHANGE = 0.05    # largest relative first-order change of a segment end started from an extrapolation
MAX_PLAIN = 2e-3     # largest relative parameter change started from the previous ends themselves


@dataclass
class Seed:
    """Segment ends ``ends`` of a run at the SI ``values``, or at the fit coordinates ``x`` of the parameters
    ``keys`` with the derivatives ``dudx`` (one (dofs × parameters) array per segment); ``steps``: ``ends`` holds
    every nominal load step's dofs instead (a path-dependent run, :func:`run_stepwise`)."""

    ends: list
    values: dict | None = None
    x: np.ndarray | None = None
    keys: tuple = ()
    dudx: list | None = None
    steps: bool = False

    def guesses(self, values: dict, x=None) -> list[np.ndarray] | None:
        """The warm starts at the SI ``values`` (fit coordinates ``x`` of :attr:`keys`, if known), or None (run
        cold) when the start would be far: with derivatives, the first-order extrapolation unless its change
        max|du/dx (x − x₀)| exceeds :data:`MAX_CHANGE` × max|u| at some end (its error is O(change²));
        without, the ends themselves unless a parameter changed by more than :data:`MAX_PLAIN` relative (their
        error is O(change); the thresholds from the Newton iterations measured in the README)."""
        if self.dudx is not None:
            if x is None:
                return None
            dx = np.asarray(x, float) - self.x
            out = []
            for u, D in zip(self.ends, self.dudx):
                du = D @ dx
                if np.abs(du).max() > MAX_CHANGE * max(np.abs(u).max(), 1e-300):
                    return None
                out.append(u + du)
            return out
        if self.values is None or set(self.values) != set(values):
            return None
        if any(abs(float(values[k]) - v) > MAX_PLAIN * abs(v) for k, v in self.values.items()):
            return None
        return self.ends


def isothermal(program: Program) -> bool:
    """True if the temperature is the initial one at every segment end (the ramps are linear: throughout)."""
    return all(ld.Theta == program.initial.Theta for ld in stage_loads(program))


def elastic(result: ProgramResult, initial_niti) -> bool:
    """True if no kept state of ``result`` (a run with ``keep_states``) moved the NiTi phase fraction or phase
    strain from ``initial_niti``."""
    return bool(result.states) and all(np.array_equal(s.niti.phi, initial_niti.phi)
                                       and np.array_equal(s.niti.e_ph, initial_niti.e_ph) for s in result.states)


def stage_ends(result: ProgramResult) -> list[np.ndarray]:
    """The converged dofs at every segment end of ``result`` (a run with ``keep_states``), in program order."""
    last = {rec.stage: i for i, rec in enumerate(result.history)}
    return [result.states[last[seg.name]].u for seg in result.program.segments]


def step_states(result: ProgramResult) -> list[np.ndarray] | None:
    """The converged dofs at every nominal load step of ``result`` (a run with ``keep_states``), or None if the run
    cut a step (its steps are then not the nominal ones)."""
    if result.cuts or any(r.cuts for r in result.history) or len(result.states) != sum(
            seg.steps for seg in result.program.segments):
        return None
    return [st.u for st in result.states]


def _start(solver, program: Program):
    """(wall clock, counter snapshot, initial state at the program's initial load) of a run."""
    state = solver.initial_state()
    state.load = program.initial
    return time.perf_counter(), solver.counters.snapshot(), state


def run_stepwise(solver, program: Program, guesses: list[np.ndarray]) -> ProgramResult | None:
    """Run ``program`` through its nominal load steps, each Newton started from ``guesses`` (one full dof vector
    per step, the previous parameter set's, :func:`step_states`); the states are kept. None if Newton fails at a
    step (the caller runs the program cold)."""
    if len(guesses) != sum(seg.steps for seg in program.segments):
        raise ValueError(f"{len(guesses)} warm-start vectors for {sum(s.steps for s in program.segments)} steps")
    with thread_limit(solver.model.solver.threads):
        t0, c0, state = _start(solver, program)
        history, stages, states, reactions = [], {}, [], {}
        it = iter(guesses)
        for seg in program.segments:
            cons = solver.constraints(seg, state.u)
            start = state
            for k in range(1, seg.steps + 1):
                s = k / seg.steps        # the cold path's nominal step boundary (StepControl.propose)
                try:
                    state, info = solver.solve_step(state, ramp(start.load, seg, s), cons, s, next(it))
                except StepFailure:
                    return None
                rec = solver.record(state, seg.name, len(history) + 1, info, 0)
                if not np.isfinite([rec.tip_ux, rec.tip_uy, rec.tip_rotation]).all():
                    return None
                history.append(rec)
                states.append(state.copy())
            stages[seg.name] = history[-1]
            reactions[seg.name] = solver.reactions(info["reaction"], cons)
        return _result(solver, program, history, stages, reactions, state, states, t0, c0)


def _result(solver, program, history, stages, reactions, state, states, t0, c0) -> ProgramResult:
    return ProgramResult(model=solver.model, program=program, history=history, stages=stages,
                         reactions=reactions, fields=solver.nodal_fields(state), final_state=state,
                         states=states, dofs=solver.ndof, wall_s=time.perf_counter() - t0,
                         newton_iterations=solver.counters.newton - c0.newton,
                         assemblies=solver.counters.assemblies - c0.assemblies,
                         cuts=solver.counters.cuts - c0.cuts,
                         timing={k: v - c0.timing.get(k, 0.0) for k, v in solver.counters.timing.items()},
                         mesh_spec=solver.mesh_spec)


def run_warm(solver, program: Program, guesses: list[np.ndarray]) -> tuple[ProgramResult, int]:
    """Run ``program`` on ``solver`` with every segment end solved from ``guesses`` (one full dof vector per
    segment, the previous parameter set's converged ends); see the module docstring. The states are kept (one
    per segment end, or the cold steps of a segment that fell back). Returns (result, number of segments that
    fell back to the cold path); a cold fallback that fails raises the cold path's ConvergenceError."""
    if len(guesses) != len(program.segments):
        raise ValueError(f"{len(guesses)} warm-start vectors for {len(program.segments)} segments")
    with thread_limit(solver.model.solver.threads):
        t0, c0, state = _start(solver, program)
        history, stages, states, reactions = [], {}, [], {}
        fallbacks = 0
        for seg, guess in zip(program.segments, guesses):
            cons = solver.constraints(seg, state.u)
            load = ramp(state.load, seg, 1.0)
            try:
                new, info = solver.solve_step(state, load, cons, 1.0, guess)
                rec = solver.record(new, seg.name, len(history) + 1, info, 0)
                if not np.isfinite([rec.tip_ux, rec.tip_uy, rec.tip_rotation]).all():
                    raise StepFailure("non-finite tip kinematics", info["history"])
            except StepFailure:
                fallbacks += 1
                sub = solver.run(Program((seg,), state.load), state=state.copy(), keep_states=True)
                history += sub.history
                states += sub.states
                stages[seg.name] = sub.stages[seg.name]
                reactions[seg.name] = sub.reactions[seg.name]
                state = sub.final_state
                continue
            state = new
            history.append(rec)
            states.append(state.copy())
            stages[seg.name] = rec
            reactions[seg.name] = solver.reactions(info["reaction"], cons)
        res = _result(solver, program, history, stages, reactions, state, states, t0, c0)
    return res, fallbacks
