"""Load stepping, convergence test and bookkeeping of the Newton solver (fe/solver.py).

* The step-size floor: a solution path that can only be followed in ever smaller steps (a crawl toward a
  limit point, as `program --hN 0.1 --H 0.3` on the medium mesh did during cooling) ends in a one-line
  ConvergenceError, never in two converged states with the same load fraction (which made the predictor
  divide by zero).
* A singular tangent (PARDISO's perturbed pivots) cuts the step and then refuses, saying so.
* rtol controls the residual that Newton reaches.
* ProgramResult.timing is per run, like its iteration counts.
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.errors import ConvergenceError
from gripper_twin.fe import Cantilever, Geometry, Model, SolverSettings
from gripper_twin.fe.linsolve import LinearSolveError
from gripper_twin.fe.program import LoadState, Program, Segment
from gripper_twin.fe.solver import StepControl, StepFailure, extrapolate


def _crawl(sc: StepControl, limit: float):
    """Drive a StepControl with a 'solver' that converges iff s < limit. Returns (accepted s, gave_up)."""
    accepted = []
    for _ in range(100000):
        if sc.done:
            return accepted, False
        s = sc.propose()
        if s < limit:
            sc.accept()
            accepted.append(s)
        elif not sc.reject():
            return accepted, True
    raise AssertionError("StepControl did not terminate")


@pytest.mark.parametrize("n, max_cuts, limit", [(10, 12, 0.5), (10, 12, 0.43), (3, 40, 0.5), (100000, 40, 0.5)])
def test_a_crawl_toward_a_limit_point_gives_up(n, max_cuts, limit):
    sc = StepControl(n, max_cuts, 2)
    accepted, gave_up = _crawl(sc, limit)
    assert gave_up and sc.reason
    assert all(b > a for a, b in zip(accepted, accepted[1:]))  # strictly increasing: no repeated s
    assert 0.0 < limit - accepted[-1] <= max(2.0 * sc.ds_min, 1e-8)  # as close as the floor (or the 1e-9 snap) allows


def test_step_control_reaches_every_nominal_step_without_failures():
    sc = StepControl(7, 12, 2)
    boundaries = []
    while not sc.done:
        sc.propose()
        if sc.accept():
            boundaries.append(sc.s)
    np.testing.assert_allclose(boundaries, np.arange(1, 8) / 7.0, rtol=0, atol=1e-12)


def test_extrapolate_with_equal_fractions_does_not_divide_by_zero():
    u0, u1 = np.zeros(3), np.ones(3)
    np.testing.assert_array_equal(extrapolate([(0.3, u0), (0.3, u1)], 0.31), u1)
    np.testing.assert_allclose(extrapolate([(0.1, u0), (0.2, u1)], 0.3), 2.0 * u1)
    assert extrapolate([(0.0, u0)], 0.1) is None


def _small(mesh="coarse", **solver):
    return Cantilever(Model(Geometry(length=4.0, h_N=0.0), solver=SolverSettings(mesh=mesh, **solver)))


def test_crawling_run_refuses_with_one_line(monkeypatch):
    """The real loop with a solve_step that fails beyond 45 % of the field ramp (a fake limit point)."""
    c = _small(max_cuts=12)
    real = c.solve_step

    def solve_step(a, load, cons, s, predictor=None):
        if s >= 0.45:
            raise StepFailure("no convergence in 25 Newton iterations", [1.0])
        return real(a, load, cons, s, predictor)

    monkeypatch.setattr(c, "solve_step", solve_step)
    with pytest.raises(ConvergenceError) as e:
        c.run(Program((Segment("field_on", 10, H=0.05),)))
    msg = str(e.value)
    assert "\n" not in msg and "floor" in msg and "'field_on'" in msg


def test_singular_tangent_cuts_then_refuses_saying_so(monkeypatch):
    c = _small(max_cuts=2)

    class Singular:
        wants_upper = False

        def factor(self, K, upper=False):
            raise LinearSolveError("PARDISO perturbed 3 pivot(s) below 1e-8·‖K‖ (numerically singular tangent)")

        def negative_pivots(self):
            return -1

    monkeypatch.setattr(c, "linear_solver", lambda cons: Singular())
    with pytest.raises(ConvergenceError) as e:
        c.run(Program((Segment("field_on", 2, H=0.05),)))
    msg = str(e.value)
    assert "\n" not in msg and "after 2 step cuts" in msg and "singular tangent" in msg and "perturbed 3 pivot" in msg
    assert c.counters.cuts == 3


@pytest.mark.parametrize("solver", ["superlu", "auto"])
def test_rtol_controls_the_residual_reached(solver):
    """One Newton step of a pure-MAE cantilever to a large deflection (α = cAL²/EI ≈ 2) with the increment
    test made lenient (utol = 1e-2), so that rtol decides: the final residual is below rtol × the step's
    reference force (or its round-off floor), a tighter rtol gives a smaller residual and a displacement
    closer to the tightly converged one. (The old test accepted any residual down by 1e4: rtol = 1e-10 and
    1e-4 gave the same iterate.)"""
    out = {}
    for rtol in (1e-4, 1e-6, 1e-8, 1e-12):
        c = _small(rtol=rtol, utol=1e-2 if rtol > 1e-12 else 1e-12, linear_solver=solver)
        a = c.initial_state()
        state, info = c.solve_step(a, LoadState(H=0.15), c.constraints(None, a.u), 1.0)
        out[rtol] = info, state.u
    u_ref = out[1e-12][1]
    res = {r: v[0]["residual"] for r, v in out.items()}
    err = {r: float(np.abs(v[1] - u_ref).max()) for r, v in out.items()}
    for rtol in (1e-4, 1e-6, 1e-8):
        info = out[rtol][0]
        assert info["noise"] < rtol * info["reference"]  # the round-off floor does not decide here
        assert res[rtol] <= rtol * info["reference"]
    # Newton converges quadratically: 1.9e-7 → 9e-12 in one iteration here, so 1e-6 and 1e-8 may accept the
    # same iterate; the old test stopped every rtol <= 1e-4 at the first residual below 1e-4·ref (1.9e-7)
    assert res[1e-8] <= res[1e-6] < res[1e-4]
    assert err[1e-8] <= err[1e-6] < err[1e-4]


def test_timing_is_per_run():
    c = _small()
    prog = Program((Segment("field_on", 2, H=0.05), Segment("field_off", 2, H=0.0)))
    r1 = c.run(prog)
    r2 = c.run(prog)
    for k, total in c.counters.timing.items():
        assert r1.timing[k] + r2.timing[k] == pytest.approx(total, rel=1e-12, abs=1e-12)
        assert 0.0 <= r2.timing[k] <= r2.wall_s
    assert r1.newton_iterations + r2.newton_iterations == c.counters.newton


def test_accepted_iterate_assembles_no_tangent():
    """newton() with ``residual_only``: the accepted iterate is tested on a residual-only assembly, so every
    tangent assembled is factorised (one per iteration) and the answer is the root of the same equations,
    here r(u) = u³ + u − 2 per dof (root u = 1, Newton from 0)."""
    from gripper_twin.fe.linsolve import make_solver
    from gripper_twin.fe.solver import newton
    import scipy.sparse as sp

    n = 3
    counts = {"tangent": 0, "residual": 0}
    diag = {"noise": 0.0, "min_detF": 1.0, "min_stretch_mae": 1.0, "where": None}

    def assemble(u, want_noise):
        counts["tangent"] += 1
        return u ** 3 + u - 2.0, sp.csr_matrix(sp.diags(3.0 * u ** 2 + 1.0)), diag

    def residual_only(u, K):
        assert K is not None and K.shape == (n, n)
        counts["residual"] += 1
        return u ** 3 + u - 2.0, None, diag

    u, info = newton(np.zeros(n), np.arange(n), assemble, make_solver("superlu"), SolverSettings(), 2.0,
                     residual_only=residual_only)
    assert np.abs(u - 1.0).max() < 1e-12
    assert counts["tangent"] == info["iterations"] and counts["residual"] >= 1


@pytest.mark.parametrize("chord_max", [None, 1e-1])
def test_chord_iterations_reach_the_same_root_with_fewer_factorisations(chord_max):
    """newton(chord_max=...): once an increment is below chord_max·(1 + |u|), the next correction reuses the
    last factorisation (no tangent assembly); the iteration still stops at the root of r(u) = u³ + u − 2 per
    dof (u = 1) within the increment tolerance utol·(1 + |u|), with fewer factorisations than iterations;
    without chord_max one per iteration."""
    from gripper_twin.fe.linsolve import make_solver
    from gripper_twin.fe.solver import Counters, newton
    import scipy.sparse as sp

    n = 3
    counts = {"tangent": 0}
    diag = {"noise": 0.0, "min_detF": 1.0, "min_stretch_mae": 1.0, "where": None}

    def assemble(u, want_noise):
        counts["tangent"] += 1
        return u ** 3 + u - 2.0, sp.csr_matrix(sp.diags(3.0 * u ** 2 + 1.0)), diag

    counters = Counters()
    u, info = newton(np.full(n, 0.5), np.arange(n), assemble, make_solver("superlu"), SolverSettings(), 2.0,
                     counters=counters, residual_only=lambda u, K: (u ** 3 + u - 2.0, None, diag), chord_max=chord_max)
    assert np.abs(u - 1.0).max() <= SolverSettings().utol * 2.0
    assert counters.factorizations == counts["tangent"]      # every assembled tangent is factorised
    if chord_max is None:
        assert counters.factorizations == info["iterations"]
    else:
        assert counters.factorizations < info["iterations"]
