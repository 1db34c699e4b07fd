"""The sparse direct solvers (fe/linsolve.py): solutions, inertia against numpy's eigenvalues, singular
matrices refused, the PARDISO handle's lifetime, and the fallback when MKL is absent.

The PARDISO tests run only where MKL's mkl_rt is found (x86-64 wheels); they are reported as skipped
otherwise.
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from gripper_twin.fe import linsolve

SOLVERS = ["superlu", pytest.param("pardiso", marks=pytest.mark.skipif(
    not linsolve.pardiso_available(), reason="MKL (mkl_rt) not found: PARDISO not tested"))]


def _indefinite(n=30, neg=(-3.0, -0.5), seed=0):
    """A sparse symmetric matrix with known eigenvalues (random orthogonal similarity, small entries dropped)."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    ev = np.r_[neg, np.linspace(0.1, 5.0, n - len(neg))]
    A = (Q * ev) @ Q.T
    A = 0.5 * (A + A.T)
    A[np.abs(A) < 0.05] = 0.0
    return sp.csr_matrix(A)


@pytest.mark.parametrize("name", SOLVERS)
@pytest.mark.parametrize("upper", [False, True])
def test_indefinite_matrix_solution_and_inertia(name, upper):
    A = _indefinite()
    eig = np.linalg.eigvalsh(A.toarray())  # independent oracle for the inertia
    s = linsolve.make_solver(name)
    s.factor(sp.triu(A, format="csr") if upper else A, upper=upper)
    b = np.random.default_rng(1).standard_normal(A.shape[0])
    x = s.solve(b)
    assert np.abs(A @ x - b).max() < 1e-10
    inert = s.inertia()
    assert inert.exact and inert.negative == int((eig < 0).sum()) == 2 == s.negative_pivots()
    assert inert.positive == int((eig > 0).sum())
    assert inert.det_sign == int(np.sign(np.prod(np.sign(eig))))
    s.close()


@pytest.mark.parametrize("name", SOLVERS)
def test_matrix_that_needs_pivoting(name):
    """A zero diagonal: LU without pivoting breaks down. SuperLU then pivots (the solution is right) and
    reports what it still knows, the sign of det = −1 (an odd number of negative eigenvalues); PARDISO's
    Bunch–Kaufman 2×2 pivots give the full inertia (2 positive, 1 negative)."""
    A = sp.csr_matrix(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0]]))
    s = linsolve.make_solver(name).factor(A)
    np.testing.assert_allclose(s.solve(np.array([1.0, 2.0, 3.0])), [2.0, 1.0, 1.5], rtol=1e-12)
    inert = s.inertia()
    assert inert.det_sign == -1
    if name == "superlu":
        assert not inert.exact and inert.negative is None and s.negative_pivots() == -1
    else:
        assert (inert.positive, inert.negative) == (2, 1)


@pytest.mark.parametrize("name", SOLVERS)
@pytest.mark.parametrize("M", [np.array([[1.0, 2.0], [2.0, 4.0]]),
                               np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 2.0]])
                               - 2.0 * (1.0 - np.cos(np.pi / 4.0)) * np.eye(3)])
def test_singular_matrix_is_refused(name, M):
    """Exactly singular (rank 1), and the 1-D Laplacian shifted by its smallest eigenvalue 2(1 − cos π/4)
    (singular up to round-off): LinearSolveError, never a silent huge solution."""
    s = linsolve.make_solver(name)
    with pytest.raises(linsolve.LinearSolveError):
        s.factor(sp.csr_matrix(M))
        s.solve(np.ones(M.shape[0]))


@pytest.mark.skipif(not linsolve.pardiso_available(), reason="MKL (mkl_rt) not found: PARDISO not tested")
def test_pardiso_handle_lifetime(monkeypatch):
    """Symbolic analysis once per pattern, numeric factorisation per matrix, release in close()."""
    A = _indefinite(seed=2)
    s = linsolve.make_solver("pardiso")
    calls = []
    orig = s._ldlt.analyse
    monkeypatch.setattr(s._ldlt, "analyse", lambda K: (calls.append(K.nnz), orig(K))[1])
    b = np.ones(A.shape[0])
    for scale in (1.0, 2.0, 3.0):  # same pattern, new values
        s.factor(scale * A)
        assert np.abs(scale * A @ s.solve(b) - b).max() < 1e-10
    assert len(calls) == 1
    B = A + sp.eye(A.shape[0], k=A.shape[0] - 1) + sp.eye(A.shape[0], k=1 - A.shape[0])  # a new pattern
    s.factor(B.tocsr())
    assert len(calls) == 2 and np.abs(B @ s.solve(b) - b).max() < 1e-9
    s.close()
    assert not s._ldlt._analysed and not s._chol._analysed
    s.factor(A)  # usable again after close(): analyses anew
    assert len(calls) == 3 and np.abs(A @ s.solve(b) - b).max() < 1e-10
    assert linsolve.mkl_library() is linsolve.mkl_library()  # located once per process


def test_fallback_without_mkl(monkeypatch):
    monkeypatch.setattr(linsolve, "pardiso_available", lambda: False)
    assert isinstance(linsolve.make_solver("auto"), linsolve.SuperLUSolver)
    with pytest.raises(linsolve.LinearSolveError, match="superlu"):
        linsolve.make_solver("pardiso")


@pytest.mark.skipif(not linsolve.pardiso_available(), reason="MKL (mkl_rt) not found: PARDISO not tested")
def test_pardiso_cholesky_then_indefinite_then_cholesky():
    """Positive definite → Cholesky; indefinite (same pattern) → the Cholesky fails and LDLᵀ reports the
    negative eigenvalues numpy finds; positive definite again → Cholesky again. Solutions exact throughout."""
    A = _indefinite(seed=3)
    ev_min = float(np.linalg.eigvalsh(A.toarray()).min())
    spd = (A + (0.5 - ev_min) * sp.eye(A.shape[0])).tocsr()     # smallest eigenvalue 0.5
    s = linsolve.make_solver("pardiso")
    b = np.random.default_rng(4).standard_normal(A.shape[0])
    for M, kind in ((spd, "cholesky"), (A, "ldlt"), (A, "ldlt"), (spd, "ldlt"), (spd, "cholesky")):
        s.factor(sp.triu(M, format="csr"), upper=True)
        eig = np.linalg.eigvalsh(M.toarray())
        assert s.last_type == kind
        assert s.negative_pivots() == int((eig < 0).sum()) == s.inertia().negative
        assert s.inertia().positive == int((eig > 0).sum())
        assert np.abs(M @ s.solve(b) - b).max() < 1e-10
    s.close()


@pytest.mark.skipif(not linsolve.pardiso_available(), reason="MKL (mkl_rt) not found: PARDISO not tested")
def test_pardiso_nearly_singular_positive_definite_is_refused():
    """A positive definite matrix with eigenvalue 1e-13 × the largest: Cholesky would succeed; the pivot check
    hands it to LDLᵀ, whose perturbed pivot refuses it (LinearSolveError), as for an indefinite singular K."""
    rng = np.random.default_rng(5)
    Q, _ = np.linalg.qr(rng.standard_normal((20, 20)))
    ev = np.r_[1e-13, np.linspace(1.0, 2.0, 19)]
    M = sp.csr_matrix(0.5 * ((Q * ev) @ Q.T + ((Q * ev) @ Q.T).T))
    s = linsolve.make_solver("pardiso")
    with pytest.raises(linsolve.LinearSolveError):
        s.factor(M)
        s.solve(np.ones(20))


@pytest.mark.skipif(not linsolve.pardiso_available(), reason="MKL (mkl_rt) not found: PARDISO not tested")
def test_thread_limit_reaches_pardiso_created_inside_it(monkeypatch):
    """A PARDISO solver analysed inside thread_limit(1) (as in Cantilever.run) runs MKL with one thread, also
    when it factorises again outside; one analysed outside uses MKL's own count, also inside the context
    (changing the count between the analysis and a factorisation crashed PARDISO: segmentation fault)."""
    lib = linsolve.mkl_library()
    own = lib.MKL_Get_Max_Threads()
    seen = []

    def watch(s):
        for h in (s._chol, s._ldlt):
            orig = h._call_mkl
            monkeypatch.setattr(h, "_call_mkl", lambda *a, _o=orig: (seen.append(lib.MKL_Get_Max_Threads()), _o(*a))[1])

    A = _indefinite(seed=6)
    b = np.ones(A.shape[0])
    with linsolve.thread_limit(1):
        inside = linsolve.make_solver("pardiso")
        watch(inside)
        inside.factor(A)
    inside.factor(2.0 * A)
    assert np.abs(2.0 * A @ inside.solve(b) - b).max() < 1e-10
    assert seen and set(seen) == {1}
    seen.clear()
    outside = linsolve.make_solver("pardiso")
    watch(outside)
    outside.factor(A)
    with linsolve.thread_limit(1):
        outside.factor(3.0 * A)
        assert np.abs(3.0 * A @ outside.solve(b) - b).max() < 1e-10
    assert seen and set(seen) == {own}
    inside.close()
    outside.close()
