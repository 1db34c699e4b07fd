"""The lagged Krylov solver of the 3-D finger (fe/krylov.py) against direct solves and exact inertia counts."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from gripper_twin.fe import Geometry, Model, SolverSettings, paper_program
from gripper_twin.fe.finger3d import Finger3D
from gripper_twin.fe.krylov import LaggedKrylovSolver, pcg, symmetric_matvec


def _spd(n, seed, shift=0.0):
    """A sparse symmetric matrix (a 1-D Laplacian plus random symmetric couplings) + shift·I."""
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.02, random_state=rng)
    A = A + A.T
    L = sp.diags([-np.ones(n - 1), 4.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    return (L + 0.3 * A + abs(A).sum(axis=1).max() * 0.3 * sp.eye(n) + shift * sp.eye(n)).tocsr()


def test_pcg_solves_an_spd_system_and_detects_negative_curvature():
    K = _spd(200, 0)
    b = np.random.default_rng(1).standard_normal(200)
    d = K.diagonal()
    x, it, status = pcg(lambda v: K @ v, lambda r: r / d, b, 1e-12, 500)
    assert status == "converged" and it < 200
    np.testing.assert_allclose(x, spla.spsolve(K.tocsc(), b), rtol=0, atol=1e-9 * np.abs(x).max())
    # an indefinite matrix: CG meets pᵀKp ≤ 0 (here at once: b is an eigenvector of a negative eigenvalue)
    Kn = sp.diags(np.r_[-1.0, np.ones(9)]).tocsr()
    e0 = np.eye(10)[0]
    assert pcg(lambda v: Kn @ v, lambda r: r, e0, 1e-12, 50)[2] == "negative_curvature"


def test_pcg_gives_up_early_when_it_would_need_more_than_max_iter():
    # a 1-D Laplacian without preconditioning converges slowly (condition ~ n²): "slow" at the check
    n = 400
    K = sp.diags([-np.ones(n - 1), 2.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsr()
    b = np.random.default_rng(2).standard_normal(n)
    x, it, status = pcg(lambda v: K @ v, lambda r: r, b, 1e-10, 40, check_at=8)
    assert (status, it) == ("slow", 8)
    assert pcg(lambda v: K @ v, lambda r: r, b, 1e-10, 2000)[2] == "converged"


def test_symmetric_matvec_of_the_upper_triangle():
    K = _spd(50, 2)
    x = np.random.default_rng(3).standard_normal(50)
    np.testing.assert_allclose(symmetric_matvec(sp.triu(K, format="csr"))(x), K @ x, rtol=1e-14)


@pytest.mark.parametrize("direct", ["superlu", "pardiso"])
def test_lagged_solves_equal_direct_ones_and_inertia_is_exact_or_unknown(direct):
    if direct == "pardiso":
        from gripper_twin.fe.linsolve import HAVE_PARDISO
        if not HAVE_PARDISO:
            pytest.skip("no MKL")
    n = 300
    K0 = _spd(n, 4)
    rng = np.random.default_rng(5)
    K1 = K0.copy()
    K1.data *= 1.0 + 0.2 * rng.random(K1.nnz)           # same pattern, entries changed by up to 20 %
    K1 = ((K1 + K1.T) * 0.5).tocsr()
    K1 = (K1 + 0.0 * K0).tocsr()                          # (pattern of K0 ∪ K1 = K0's)
    K0 = (K0 + 0.0 * K1).tocsr()
    s = LaggedKrylovSolver(direct, rtol=1e-12)
    s.factor(sp.triu(K0, format="csr"), upper=True)
    assert s.negative_pivots() == 0 and s.stats["factorizations"] == 1
    s.factor(sp.triu(K1, format="csr"), upper=True)      # lagged: no factorisation, CG with K0's factors
    assert s.stats["factorizations"] == 1 and s.negative_pivots() == -1
    b = rng.standard_normal(n)
    x = s.solve(b)
    assert s.stats["cg_solves"] == 1 and s.stats["fallbacks"] == 0
    np.testing.assert_allclose(x, spla.spsolve(K1.tocsc(), b), rtol=0, atol=1e-9 * np.abs(x).max())
    # an indefinite matrix with the same pattern: CG gives up, the direct factorisation counts its
    # negative eigenvalues exactly (Sylvester), compared with a dense eigen-decomposition
    ev = np.linalg.eigvalsh(K1.toarray())
    K2 = (K1 - 0.5 * float(ev[3] + ev[4]) * sp.eye(n)).tocsr()     # 4 eigenvalues below 0
    K2 = (K2 + 0.0 * K0).tocsr()
    s.factor(sp.triu(K2, format="csr"), upper=True)
    x2 = s.solve(b)
    np.testing.assert_allclose(K2 @ x2, b, rtol=0, atol=1e-8 * np.abs(b).max())
    assert s.stats["fallbacks"] == 1
    assert s.negative_pivots() == int(np.sum(np.linalg.eigvalsh(K2.toarray()) < 0)) == 4


def test_finger3d_krylov_path_equals_the_direct_one():
    # the paper's program on the coarse mesh: same stage tips (Newton's test is on the true residual), every
    # record with the exact inertia of its converged tangent (0: stable)
    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh="coarse"))
    prog = paper_program(H=0.1, steps=10, field_steps=2)
    rd = Finger3D(m, linear="direct").run(prog)
    fk = Finger3D(m, linear="krylov")
    rk = fk.run(prog)
    assert rd.cuts == rk.cuts == 0       # (a cut step integrates the NiTi law on another path)
    for k in rd.stages:
        assert rk.stages[k].tip_uy == pytest.approx(rd.stages[k].tip_uy, rel=1e-7)
        assert rk.stages[k].tip_ux == pytest.approx(rd.stages[k].tip_ux, rel=1e-6, abs=1e-9)
    assert [r.negative_pivots for r in rk.history] == [0] * len(rk.history)
    st = next(iter(fk._linsolvers.values())).stats
    assert st["cg_solves"] > 0   # the lagged path was taken


def test_finger3d_rejects_unknown_linear_modes():
    from gripper_twin.errors import ParameterError
    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh="draft"))
    with pytest.raises(ParameterError, match="linear"):
        Finger3D(m, linear="amg")
    with pytest.raises(ParameterError, match="inertia"):
        Finger3D(m, inertia="never")
