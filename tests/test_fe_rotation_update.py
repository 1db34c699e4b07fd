"""The finite-rotation completion of linearised increments (fe/rotation_update.py).

Closed forms: a rigid rotation (with a homogeneous stretch) composed from a linearised increment is
completed exactly; a linearised uniform-curvature increment of the straight finger is completed to the
exact arc (pure bending, F = R(κX)(I + D)), whose membrane strain the linear update misses by ½(κX)².
Contract: the completion changes Newton's path, not where it ends (same stage values as the plain update),
and it shortens the path (fewer Newton iterations on the paper's program).
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.fe import Cantilever, Model, SolverSettings, paper_program
from gripper_twin.fe import forms
from gripper_twin.fe.rotation_update import RotationCorrector


def _rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


@pytest.fixture(scope="module")
def cant():
    return Cantilever(Model(solver=SolverSettings(mesh="coarse")))


def _nodes(cant):
    X = cant.basis.doflocs                                  # (2, n) scalar node coordinates
    return X


def _field(M, X, shift=None):
    """The displacement x − X of the linear map x = M X (+ shift), interleaved."""
    x = M @ X + (0.0 if shift is None else shift[:, None])
    d = x - X
    u = np.empty(2 * X.shape[1])
    u[0::2], u[1::2] = d[0], d[1]
    return u


@pytest.mark.parametrize("weights", [None, [3.2e4, 1.0]])
def test_rigid_rotation_with_stretch_is_completed_exactly(cant, weights):
    """From x_n = R(θ0) X, the linearised increment du = (ωJ + D) x_n completes to x = R(ω)(I + D) x_n
    (the fitted gradient is then constant and compatible, so the P2 fit is exact), for any group weights."""
    X = _nodes(cant)
    fixed = np.zeros(cant.ndof, dtype=bool)
    i0 = int(np.flatnonzero((np.abs(X[0]) < 1e-12) & (np.abs(X[1]) < 1e-12))[0])
    fixed[2 * i0:2 * i0 + 2] = True                          # the node at the origin, where every field is 0
    rc = RotationCorrector(cant.groups, fixed, weights)
    theta0, w = 0.7, 0.3
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    D = np.array([[0.02, -0.01], [-0.01, 0.03]])
    Rn = _rot(theta0)
    u0 = _field(Rn, X)
    du = _field(Rn + (w * J + D) @ Rn, X) - u0               # (ωJ + D) x_n
    c = rc.correction(u0, du)
    exact = _field(_rot(w) @ (np.eye(2) + D) @ Rn, X)
    assert np.abs(u0 + du + c - exact).max() < 1e-11
    assert np.abs(u0 + du - exact).max() > 1e-2               # the linear update alone is far off


def test_uniform_curvature_increment_is_completed_to_the_arc(cant):
    """du = (−κX(Y − y0), κX²/2), the linearised pure bending of the straight finger about the line y0,
    clamped at X = 0: the completed field has the Green–Lagrange strain of the exact arc,
    E_xx = −κ(Y − y0) + ½κ²(Y − y0)², to the P2 interpolation error; the linear one adds ½(κX)²."""
    X = _nodes(cant)
    kappa, y0 = 0.05, 0.1
    du = np.empty(cant.ndof)
    du[0::2] = -kappa * X[0] * (X[1] - y0)
    du[1::2] = 0.5 * kappa * X[0] ** 2
    fixed = np.zeros(cant.ndof, dtype=bool)
    fixed[cant.clamp_dofs] = True
    rc = RotationCorrector(cant.groups, fixed, [3.2e4, 1.0])
    u = du + rc.correction(np.zeros(cant.ndof), du)
    for g in cant.groups:
        Y = g.xq[..., 1]
        exact = -kappa * (Y - y0) + 0.5 * (kappa * (Y - y0)) ** 2
        e_lin = np.abs(forms.group_kinematics(g, du).E[..., 0, 0] - exact).max()
        e_rot = np.abs(forms.group_kinematics(g, u).E[..., 0, 0] - exact).max()
        assert e_lin > 0.1                                     # ½ (κ l)² = 0.125 at the tip
        assert e_rot < 1e-3 * e_lin


def test_same_stages_fewer_iterations_than_the_plain_update():
    """Paper program, coarse mesh, 4 + 1 steps: the stage tips agree with the plain update to the Newton
    tolerance, with fewer Newton iterations (factorisations)."""
    out = {}
    for update in ("linear", "rotation"):
        c = Cantilever(Model(solver=SolverSettings(mesh="coarse", update=update)))
        out[update] = c.run(paper_program(steps=4, field_steps=1))
        c.close()
    a, b = out["linear"], out["rotation"]
    for stage in a.stages:
        assert b.stages[stage].tip_uy == pytest.approx(a.stages[stage].tip_uy, rel=1e-7, abs=1e-8)
        assert b.stages[stage].tip_ux == pytest.approx(a.stages[stage].tip_ux, rel=1e-7, abs=1e-8)
    assert b.newton_iterations < a.newton_iterations


def test_bad_update_name_is_refused():
    with pytest.raises(ParameterError, match="update"):
        SolverSettings(update="corotational")


def test_a_step_the_completion_breaks_is_retried_with_the_plain_update(monkeypatch):
    """A completion that undoes every increment (c = −du: Newton cannot move) makes each step fail; the step
    is then solved once more with the plain update and gives the plain update's stage values."""
    prog = paper_program(steps=2, field_steps=1)
    ref = Cantilever(Model(solver=SolverSettings(mesh="coarse", update="linear"))).run(prog)
    c = Cantilever(Model(solver=SolverSettings(mesh="coarse")))
    monkeypatch.setattr(c, "rotation_corrector", lambda cons: (lambda u, du: -du))
    res = c.run(prog)
    assert c.counters.plain_retries == len(res.history) and res.cuts == 0
    for stage in ref.stages:
        assert res.stages[stage].tip_uy == pytest.approx(ref.stages[stage].tip_uy, rel=1e-12)
