"""Sparse direct solvers for the (symmetric) tangent of the free dofs.

"superlu": SciPy's SuperLU with a symmetric ordering and diagonal pivoting, which also yields the inertia
(number of negative pivots), used to flag unstable equilibria. "pardiso": Intel MKL PARDISO through
``pypardiso`` (optional, x86-64 wheels), symmetric-indefinite mode. "auto" takes pardiso when importable.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import contextlib
import os

try:  # optional accelerator
    import pypardiso  # type: ignore

    HAVE_PARDISO = True
except Exception:  # pragma: no cover - depends on the machine
    HAVE_PARDISO = False


def _remember_mkl(solver) -> None:  # pragma: no cover - optional
    name = getattr(getattr(solver, "libmkl", None), "_name", None)
    if name and os.path.isabs(name) and os.path.exists(name):
        os.environ.setdefault("PYPARDISO_MKL_RT", name)


if HAVE_PARDISO:  # pypardiso's import already made one solver (its scipy aliases): reuse its library path
    _remember_mkl(getattr(getattr(pypardiso, "scipy_aliases", None), "pypardiso_solver", None))


def _pardiso_solver(mtype: int):  # pragma: no cover - optional
    """A new PyPardisoSolver. Each one looks for MKL's mkl_rt with ``find_library`` and a recursive glob
    under sys.prefix (0.3 s measured here, per solver, i.e. per Cantilever and constraint set) unless
    ``PYPARDISO_MKL_RT`` names it; the first solver's library path is put there for the rest of the process."""
    s = pypardiso.PyPardisoSolver(mtype=mtype)
    _remember_mkl(s)
    return s


class LinearSolveError(RuntimeError):
    pass


class SuperLUSolver:
    name = "superlu"
    wants_upper = False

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
    """MKL PARDISO, real symmetric indefinite (mtype −2) on the upper triangle.

    The symbolic analysis (phase 11) is done once per sparsity pattern and reused for every numeric
    factorisation (phase 22); the inertia comes from iparm(23).
    """

    name = "pardiso"

    def __init__(self):
        self._solver = _pardiso_solver(-2)
        self._pattern = None

    wants_upper = True

    def factor(self, K: sp.csr_matrix):
        Ku = K if getattr(K, "_gt_upper", False) else sp.triu(K, format="csr")
        Ku.sort_indices()
        key = (Ku.shape, Ku.nnz, hash(Ku.indices[:: max(1, Ku.nnz // 1000)].tobytes()))
        b = np.zeros(Ku.shape[0])
        try:
            if key != self._pattern:
                self._solver.set_phase(11)
                self._solver._call_pardiso(Ku, b)
                self._pattern = key
            self._solver.set_phase(22)
            self._solver._call_pardiso(Ku, b)
        except pypardiso.pardiso_wrapper.PyPardisoError as e:
            self._pattern = None
            raise LinearSolveError(f"PARDISO: {e}") from None
        self._K = Ku
        return self

    def solve(self, b):
        self._solver.set_phase(33)
        return self._solver._call_pardiso(self._K, np.asfortranarray(b, dtype=float))

    def negative_pivots(self) -> int:
        return int(self._solver.iparm[22])


def thread_limit(threads: int | None):
    """Context that caps the BLAS/MKL thread pools (OpenBLAS of numpy and SciPy, MKL of PARDISO) at
    ``threads`` (None: leave them). The FE loop alternates numpy work (small batched products) with MKL's
    factorisation; with both pools at their default (one thread per core) their idle threads spin against
    each other: on 2 cores that doubled the factorisation time (measured at 19 762 dofs: 0.124 → 0.067 s per
    Newton iteration with one thread each). The libraries are looked up at every call (≈ 0.4 ms), so that
    one loaded since (SciPy's own OpenBLAS, say) is capped too."""
    if threads is None:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        return contextlib.nullcontext()
    return threadpool_limits(limits=int(threads))


def make_solver(name: str = "auto"):
    """A solver object with ``factor(K)``, ``solve(b)`` and ``negative_pivots()``; reuse it across iterations."""
    if name == "pardiso" or (name == "auto" and HAVE_PARDISO):
        if not HAVE_PARDISO:
            raise LinearSolveError("linear_solver = 'pardiso' needs the optional package pypardiso "
                                   "(pip install pypardiso); use 'superlu' instead")
        return PardisoSolver()
    return SuperLUSolver()
