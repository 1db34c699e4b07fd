"""Sparse direct solvers for the (symmetric) tangent of the free dofs.

"superlu": SciPy's SuperLU with a symmetric ordering and diagonal pivoting, which also yields the inertia
(number of negative pivots), used to flag unstable equilibria. "pardiso": Intel MKL PARDISO through
``pypardiso`` (optional, x86-64 wheels), symmetric-indefinite mode. "auto" takes pardiso when importable.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

try:  # optional accelerator
    import pypardiso  # type: ignore

    HAVE_PARDISO = True
except Exception:  # pragma: no cover - depends on the machine
    HAVE_PARDISO = False


class LinearSolveError(RuntimeError):
    pass


class SuperLUSolver:
    name = "superlu"

    def factor(self, K: sp.csr_matrix):
        try:
            self._lu = spla.splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                 options=dict(SymmetricMode=True))
        except RuntimeError as e:  # singular matrix
            raise LinearSolveError(str(e)) from None
        return self

    def solve(self, b):
        return self._lu.solve(b)

    def negative_pivots(self) -> int:
        return int(np.count_nonzero(self._lu.U.diagonal() < 0.0))


class PardisoSolver:  # pragma: no cover - optional
    name = "pardiso"

    def __init__(self):
        self._solver = pypardiso.PyPardisoSolver(mtype=-2)
        self._solver.set_phase(12)

    def factor(self, K: sp.csr_matrix):
        self._K = sp.triu(K, format="csr")
        self._K.sort_indices()
        self._solver.factorize(self._K)
        return self

    def solve(self, b):
        x = self._solver.solve(self._K, np.asarray(b, dtype=float))
        return x

    def negative_pivots(self) -> int:
        return -1  # not exposed


def make_solver(name: str = "auto"):
    if name == "pardiso" or (name == "auto" and HAVE_PARDISO):
        if not HAVE_PARDISO:
            raise LinearSolveError("linear_solver = 'pardiso' needs the optional package pypardiso "
                                   "(pip install pypardiso); use 'superlu' instead")
        return PardisoSolver()
    return SuperLUSolver()
