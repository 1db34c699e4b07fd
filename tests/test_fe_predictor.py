"""The load-step predictors (fe/predictor.py): the Euler–Newton predictor is a first-order (tangent) step
along the solution path, so its error shrinks as the square of the load increment; and it changes where
Newton starts, not where it ends (same converged stage values as without a predictor)."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.fe import Cantilever, Model, SolverSettings, paper_program
from gripper_twin.fe.program import LoadState, Program, Segment
from gripper_twin.fe.predictor import tangent_predictor


def test_tangent_predictor_error_is_second_order_in_the_increment():
    """From a converged state under a tip force, predict the state under a larger force: the predictor error
    (against the converged solution) falls ~4× when the increment halves, and is far below the increment."""
    cant = Cantilever(Model(solver=SolverSettings(mesh="coarse")))
    f0 = 2e-3
    prog = Program((Segment("load", 1, tip_force=(0.0, f0)),), LoadState())
    res = cant.run(prog, keep_states=True)
    base = res.final_state
    c = cant.constraints(prog.segments[0], base.u)
    errors = []
    for df in (4e-4, 2e-4):
        load = LoadState(tip_force=(0.0, f0 + df), Theta=base.load.Theta)
        laws = cant.laws(cant_coeffs(cant, base, load), load)
        f_ext = cant.external_force(load)
        cant.factor_tangent(base.u, laws, c)       # K_n at the converged state
        sc = cant.scatter(c)
        pred = tangent_predictor(base.u.copy(), sc.free,
                                 lambda v: cant.residual_and_tangent(v, laws, f_ext, None, False)[0],
                                 cant.linear_solver(c))
        exact, _ = cant.solve_step(base, load, c, 1.0)
        inc = np.abs(exact.u - base.u).max()
        err = np.abs(pred - exact.u).max()
        assert err < 0.05 * inc
        errors.append(err)
    assert 3.0 < errors[0] / errors[1] < 5.0


def cant_coeffs(cant, state, load):
    from gripper_twin.fe import niti

    return niti.step_coefficients(cant.model.niti, state.niti, load.Theta, cant.model.solver.integrator)


def test_predictors_reach_the_same_solution():
    """The paper's program (coarse mesh, few steps): stage tip values with the tangent predictor equal those
    without a predictor to Newton's tolerance, in fewer Newton iterations."""
    out = {}
    for p in ("tangent", "none"):
        cant = Cantilever(Model(solver=SolverSettings(mesh="coarse", predictor=p)))
        r = cant.run(paper_program(steps=3, field_steps=1))
        out[p] = (np.array([[v.tip_ux, v.tip_uy, v.tip_rotation] for v in r.stages.values()]), r.newton_iterations)
    np.testing.assert_allclose(out["tangent"][0], out["none"][0], rtol=1e-6, atol=1e-8)
    assert out["tangent"][1] < out["none"][1]


def test_unknown_predictor_is_refused():
    with pytest.raises(ParameterError, match="predictor"):
        SolverSettings(predictor="quadratic")
