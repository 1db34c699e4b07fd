"""Sparse direct solvers for the symmetric tangent of the free dofs, with its inertia.

Interface shared by every solver (also the one the 3-D solver uses)::

    solver = make_solver("auto")          # "auto" | "pardiso" | "superlu"
    solver.factor(K, upper=False)         # K: scipy CSR, the symmetric tangent; upper=True: K holds only
                                          #   its upper triangle (ReducedScatter(upper=True)); raises
                                          #   LinearSolveError when K is (numerically) singular
    x = solver.solve(b)                   # b: (n,) or (n, k) right-hand sides of the last factorisation
    solver.inertia()                      # Inertia(positive, negative, perturbed, exact, det_sign)
    solver.negative_pivots()              # number of negative eigenvalues of K, or -1 when not known
    solver.close()                        # release the factorisation (also at garbage collection)

``solver.wants_upper`` says which storage the solver reads natively (the assembler then builds only that
triangle). Reuse one solver per sparsity pattern: PARDISO's symbolic analysis is done once per pattern.

"pardiso": Intel MKL PARDISO, called through ctypes by :class:`PardisoHandle`: Cholesky (mtype 2) while the
tangent is positive definite; when that fails (which proves it is not), real symmetric indefinite (mtype −2,
Bunch–Kaufman pivoting) for the inertia (:class:`PardisoSolver`). MKL's ``mkl_rt`` is located like pypardiso does it (``PYPARDISO_MKL_RT``,
then ``ctypes.util.find_library``, then a search under ``sys.prefix`` and the user site), once per process.
PARDISO replaces pivots below 1e-8·‖K‖ by ±1e-8·‖K‖ ("perturbed pivots", iparm(14)): the factorisation is
then that of a different matrix, so a perturbed pivot is reported as a singular tangent (LinearSolveError);
the inertia comes from iparm(22), iparm(23). A Cholesky pivot ≤ 1e-8 × max diag K sends K to LDLᵀ too.

"superlu": SciPy's SuperLU (always available). First a symmetric-ordered LU *without* row pivoting
(diagonal pivots): for a symmetric K that is K = L D Lᵀ up to a positive diagonal scaling, and each pivot
u_jj is the ratio of two successive leading principal minors of the permuted K, so by Sylvester's law of
inertia (Jacobi's signature rule) the signs of the pivots are the signs of K's eigenvalues: the inertia is
exact. Without pivoting this is unstable when a pivot is tiny or the factors grow, so it is accepted only if
every |u_jj| > 1e-12·max|u_jj| and max|U| < 1e8·max|K|; otherwise K is refactorised by LU *with* threshold
partial pivoting (stable, but row exchanges destroy the congruence, so the count of negative eigenvalues is
not available): then only the sign of det K (the parity of that count) is known, from the pivots and the
signs of both permutations; a pivot below 1e-12·max|u_jj| there is reported as a singular matrix
(LinearSolveError). ``negative_pivots()`` is −1 in that case, ``inertia().det_sign`` still tells
an odd count (certainly unstable) from an even one. Every solve checks its backward error
‖K x − b‖ ≤ 1e-8·(‖K‖‖x‖ + ‖b‖) and raises LinearSolveError otherwise.
"auto" takes pardiso when MKL is found.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import glob
import os
import site
import sys
from ctypes.util import find_library
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

BACKWARD_ERROR_TOL = 1e-8   # accepted ‖Kx − b‖ / (‖K‖‖x‖ + ‖b‖) of a solve
PIVOT_RATIO_MIN = 1e-12     # SuperLU without row pivoting: smallest accepted |u_jj| / max |u_jj|
GROWTH_MAX = 1e8            # SuperLU without row pivoting: largest accepted max|U| / max|K|
CHOLESKY_PIVOT_MIN = 1e-8   # PARDISO Cholesky: a pivot ≤ this × max diag K is "not positive definite"


class LinearSolveError(RuntimeError):
    """The tangent is singular (or numerically so), or a solve is inaccurate."""


@dataclass(frozen=True)
class Inertia:
    """Signs of the eigenvalues of the last factorised matrix.

    positive, negative: counts (None when not known); perturbed: pivots PARDISO perturbed (0 for SuperLU);
    exact: the counts come from a congruence (Sylvester); det_sign: sign of det K (+1/−1; the parity of
    ``negative``), 0 when not computed.
    """

    positive: int | None
    negative: int | None
    perturbed: int
    exact: bool
    det_sign: int = 0


def _full_symmetric(K: sp.csr_matrix, upper: bool) -> sp.csr_matrix:
    if not upper:
        return K
    return (K + sp.triu(K, k=1, format="csr").T).tocsr()


def _norm_inf(K) -> float:
    return float(abs(K).sum(axis=1).max()) if K.nnz else 0.0


def _check_backward_error(K, x, b, nK: float):
    """Raise LinearSolveError unless ‖Kx − b‖∞ ≤ BACKWARD_ERROR_TOL·(‖K‖∞‖x‖∞ + ‖b‖∞)."""
    err = float(np.abs(K @ x - b).max())
    bound = BACKWARD_ERROR_TOL * (nK * float(np.abs(x).max()) + float(np.abs(b).max()))
    if not np.isfinite(err) or err > bound:
        raise LinearSolveError(f"inaccurate solve: backward error {err:.3e} > {bound:.3e} (numerically singular)")


# ------------------------------------------------------------------------------------------------ SuperLU

class SuperLUSolver:
    """SciPy SuperLU; exact inertia from an unpivoted symmetric LU when that is stable (module doc)."""

    name = "superlu"
    wants_upper = False

    def __init__(self):
        self._lu = None
        self._K = None
        self._inertia = Inertia(None, None, 0, False)

    def factor(self, K: sp.csr_matrix, upper: bool = False):
        K = _full_symmetric(K, upper)
        Kc = K.tocsc()
        self._K = K
        self._norm = _norm_inf(K)
        self._lu = None
        kmax = float(np.abs(Kc.data).max()) if Kc.nnz else 0.0
        try:  # symmetric ordering, diagonal pivots only: an LDLᵀ in disguise
            lu = spla.splu(Kc, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=dict(SymmetricMode=True))
            d = lu.U.diagonal()
            ad = np.abs(d)
            if (np.array_equal(lu.perm_r, lu.perm_c) and ad.size and ad.min() > PIVOT_RATIO_MIN * ad.max()
                    and float(np.abs(lu.U.data).max()) < GROWTH_MAX * max(kmax, 1e-300)):
                neg = int(np.count_nonzero(d < 0.0))
                self._lu = lu
                self._inertia = Inertia(d.size - neg, neg, 0, True, -1 if neg % 2 else 1)
                return self
        except RuntimeError:  # an exactly zero diagonal pivot: try with pivoting
            pass
        try:  # threshold partial pivoting: stable; only the sign of det K survives the row exchanges
            lu = spla.splu(Kc, permc_spec="COLAMD", diag_pivot_thresh=1.0)
        except RuntimeError as e:  # exactly singular
            raise LinearSolveError(f"SuperLU: {e}") from None
        du = lu.U.diagonal()
        if not du.size or np.abs(du).min() <= PIVOT_RATIO_MIN * np.abs(du).max():
            raise LinearSolveError(f"SuperLU: smallest pivot {np.abs(du).min():.3e} <= {PIVOT_RATIO_MIN:g} × the "
                                   f"largest {np.abs(du).max():.3e} with partial pivoting (numerically singular)")
        d = np.concatenate([du, lu.L.diagonal()])
        sign = int(np.prod(np.sign(d))) * _perm_sign(lu.perm_r) * _perm_sign(lu.perm_c)
        self._lu = lu
        self._inertia = Inertia(None, None, 0, False, sign)
        return self

    def solve(self, b):
        b = np.asarray(b, dtype=float)
        x = self._lu.solve(b)
        _check_backward_error(self._K, x, b, self._norm)
        return x

    def inertia(self) -> Inertia:
        return self._inertia

    def negative_pivots(self) -> int:
        n = self._inertia.negative
        return -1 if n is None else n

    def close(self):
        self._lu = None
        self._K = None


def _perm_sign(p: np.ndarray) -> int:
    """Sign (+1/−1) of a permutation given as an index array (by cycle decomposition)."""
    p = np.asarray(p)
    seen = np.zeros(p.size, dtype=bool)
    transpositions = 0
    for i in range(p.size):
        if not seen[i]:
            j, length = i, 0
            while not seen[j]:
                seen[j] = True
                j = p[j]
                length += 1
            transpositions += length - 1
    return -1 if transpositions % 2 else 1


# ------------------------------------------------------------------------------------------------ PARDISO

@functools.lru_cache(maxsize=1)
def mkl_library():
    """MKL's ``mkl_rt`` as a ctypes CDLL, or None. Looked up once per process, in pypardiso's order:
    the path in ``PYPARDISO_MKL_RT``; ``find_library('mkl_rt')`` / ``('mkl_rt.1')``; the shortest match of
    ``*mkl_rt*`` under ``sys.prefix/lib*`` (then the user site), trying ``sys.prefix/lib`` itself first."""
    names = [os.environ.get("PYPARDISO_MKL_RT"), find_library("mkl_rt"), find_library("mkl_rt.1")]
    for name in names:
        if name:
            try:
                return ctypes.CDLL(name)
            except OSError:
                pass
    for root in (sys.prefix, site.USER_BASE):
        paths = glob.glob(f"{root}/[Ll]ib*/*mkl_rt*") or glob.glob(f"{root}/[Ll]ib*/**/*mkl_rt*", recursive=True)
        for path in sorted(paths, key=len):
            try:
                return ctypes.CDLL(path)
            except OSError:
                pass
    return None


def pardiso_available() -> bool:
    return mkl_library() is not None


_INT_P = ctypes.POINTER(ctypes.c_int32)
_DBL_P = ctypes.POINTER(ctypes.c_double)


class PardisoHandle:
    """One MKL PARDISO instance (its opaque ``pt`` handle and ``iparm``) for one matrix type and pattern.

    Lifetime: ``__init__`` (no MKL memory yet) → :meth:`analyse` (phase 11, symbolic: ordering and
    fill-in, once per sparsity pattern) → :meth:`factorise` (phase 22, numeric, per matrix) →
    :meth:`solve` (phase 33, any number of times) → :meth:`release` (phase −1, frees all of MKL's memory
    for this handle; also called by ``__del__``). Matrices are CSR, zero-based (iparm(35) = 1), the upper
    triangle with sorted column indices for symmetric types. The handle keeps references to the arrays it
    was given: PARDISO reads them again in later phases.
    """

    def __init__(self, mtype: int = -2, lib=None):
        self._lib = lib if lib is not None else mkl_library()
        if self._lib is None:
            raise LinearSolveError("MKL's mkl_rt was not found (pip install mkl, or set PYPARDISO_MKL_RT)")
        f = self._lib.pardiso
        f.restype = None
        f.argtypes = [ctypes.POINTER(ctypes.c_int64), _INT_P, _INT_P, _INT_P, _INT_P, _INT_P, ctypes.c_void_p, _INT_P,
                      _INT_P, _INT_P, _INT_P, _INT_P, _INT_P, ctypes.c_void_p, ctypes.c_void_p, _INT_P]
        self._pardiso = f
        self.mtype = int(mtype)
        self.pt = np.zeros(64, dtype=np.int64)      # PARDISO's internal pointers (sizeof(void*) = 8 on x86-64)
        self.iparm = np.zeros(64, dtype=np.int32)
        ip = self.iparm  # the defaults of MKL for symmetric indefinite matrices, explicit; then zero-based
        ip[0] = 1    # iparm(1): these values are set by the caller
        ip[1] = 2    # iparm(2): nested dissection (METIS) ordering
        ip[9] = 8    # iparm(10): pivot perturbation 1e-8
        ip[10] = 0   # iparm(11): no scaling (symmetric default)
        ip[12] = 0   # iparm(13): no weighted matching (symmetric default)
        ip[20] = 1   # iparm(21): Bunch–Kaufman 1×1 and 2×2 pivoting
        ip[34] = 1   # iparm(35): zero-based indices
        ip[17] = -1  # iparm(18) < 0: report the nonzeros of the factor (phase 11; see factor_stats)
        ip[18] = -1  # iparm(19) < 0: report the Mflop of the factorisation (phase 11)
        self._arrays = None   # (data, indptr, indices) of the last factorised matrix
        self._threads = None  # MKL threads of the current analysis (all its phases use them)
        self._n = 0
        self._analysed = False

    def _call(self, phase, n, data, indptr, indices, b=None, x=None, nrhs=1):
        # MKL's thread count: the cap of thread_limit (see there) at the symbolic analysis, else MKL's own,
        # and then the same one for every later phase of this analysis: PARDISO crashed (segmentation
        # fault) when a factorisation ran with fewer threads than the analysis it reused
        if phase == 11:
            self.iparm[17] = self.iparm[18] = -1
        if phase == 11 or self._threads is None:
            cap = _THREAD_CAP[-1]
            self._threads = int(cap) if cap is not None else int(self._lib.MKL_Get_Max_Threads())
        prev = self._lib.MKL_Set_Num_Threads_Local(ctypes.c_int(self._threads))
        try:
            return self._call_mkl(phase, n, data, indptr, indices, b, x, nrhs)
        finally:
            self._lib.MKL_Set_Num_Threads_Local(ctypes.c_int(prev))

    def _call_mkl(self, phase, n, data, indptr, indices, b=None, x=None, nrhs=1):
        err = ctypes.c_int32(0)
        i32 = lambda v: ctypes.byref(ctypes.c_int32(v))  # noqa: E731
        perm = np.zeros(1, dtype=np.int32)
        self._pardiso(self.pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)), i32(1), i32(1), i32(self.mtype),
                      i32(phase), i32(n), data.ctypes.data, indptr.ctypes.data_as(_INT_P),
                      indices.ctypes.data_as(_INT_P), perm.ctypes.data_as(_INT_P), i32(nrhs),
                      self.iparm.ctypes.data_as(_INT_P), i32(0),
                      None if b is None else b.ctypes.data, None if x is None else x.ctypes.data, ctypes.byref(err))
        if err.value != 0:
            raise LinearSolveError(f"PARDISO phase {phase} failed with error {err.value}"
                                   + (" (zero pivot: singular matrix)" if err.value == -4 else ""))

    @staticmethod
    def _csr_arrays(K: sp.csr_matrix):
        if K.nnz >= 2 ** 31:
            raise LinearSolveError("matrix too large for 32-bit PARDISO indices (pardiso_64 is not wired)")
        K.sort_indices()
        return (np.ascontiguousarray(K.data, dtype=np.float64), np.ascontiguousarray(K.indptr, dtype=np.int32),
                np.ascontiguousarray(K.indices, dtype=np.int32))

    def analyse(self, K: sp.csr_matrix):
        """Phase 11: symbolic factorisation of K's pattern (reused by every :meth:`factorise` with it)."""
        if self._analysed:
            self.release()
        arrays = self._csr_arrays(K)
        self._call(11, K.shape[0], *arrays)
        self._arrays, self._n, self._analysed = arrays, K.shape[0], True

    def factorise(self, K: sp.csr_matrix):
        """Phase 22: numeric factorisation of K (same pattern as the last :meth:`analyse`)."""
        arrays = self._csr_arrays(K)
        self._call(22, K.shape[0], *arrays)
        self._arrays = arrays

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Phase 33: x = K⁻¹ b for the last factorised K; b of shape (n,) or (n, k)."""
        b = np.asfortranarray(b, dtype=np.float64)
        x = np.zeros_like(b)
        self._call(33, self._n, *self._arrays, b=b, x=x, nrhs=1 if b.ndim == 1 else b.shape[1])
        return np.ascontiguousarray(x)

    def diagonals(self):
        """(pivots, diagonal of K), both in PARDISO's elimination order, of the last factorisation
        (``pardiso_getdiag``; needs iparm(56) = 1 before :meth:`factorise`)."""
        f = self._lib.pardiso_getdiag
        f.restype = None
        df = np.zeros(self._n)
        da = np.zeros(self._n)
        err = ctypes.c_int32(0)
        f(self.pt.ctypes.data_as(ctypes.c_void_p), df.ctypes.data_as(ctypes.c_void_p), da.ctypes.data_as(ctypes.c_void_p),
          ctypes.byref(ctypes.c_int32(1)), ctypes.byref(err))
        if err.value != 0:
            raise LinearSolveError(f"pardiso_getdiag failed with error {err.value} (iparm(56) must be 1)")
        return df, da

    @property
    def factor_stats(self) -> tuple[int, int]:
        """(nonzeros in the factor, Mflop of one numeric factorisation) as the last analysis counted them
        (iparm(18), iparm(19)); the next analysis asks for them again."""
        return int(self.iparm[17]), int(self.iparm[18])

    @property
    def perturbed_pivots(self) -> int:
        return int(self.iparm[13])   # iparm(14)

    @property
    def positive(self) -> int:
        return int(self.iparm[21])   # iparm(22)

    @property
    def negative(self) -> int:
        return int(self.iparm[22])   # iparm(23)

    def release(self):
        """Phase −1: free all of PARDISO's memory for this handle (idempotent)."""
        if self._analysed and self._lib is not None:
            z = np.zeros(1, dtype=np.float64)
            zi = np.zeros(1, dtype=np.int32)
            try:
                self._call(-1, 0, z, zi, zi)
            finally:
                self._analysed = False
                self._arrays = None
                self._threads = None

    def __del__(self):  # pragma: no cover - at garbage collection
        try:
            self.release()
        except Exception:
            pass


def _with_diagonal(Ku: sp.csr_matrix) -> sp.csr_matrix:
    """The upper triangle Ku (sorted CSR) with every diagonal entry stored, zeros included: PARDISO requires
    them for symmetric matrices (without, its AMD ordering crashed on a matrix with a zero diagonal)."""
    n = Ku.shape[0]
    counts = np.diff(Ku.indptr)
    if n == 0 or (counts.min() > 0 and np.array_equal(Ku.indices[Ku.indptr[:-1]], np.arange(n))):
        return Ku
    coo = Ku.tocoo()
    missing = np.setdiff1d(np.arange(n), coo.row[coo.row == coo.col])
    K2 = sp.csr_matrix((np.concatenate([coo.data, np.zeros(missing.size)]),
                        (np.concatenate([coo.row, missing]), np.concatenate([coo.col, missing]))), shape=Ku.shape)
    K2.sort_indices()
    return K2


class PardisoSolver:
    """MKL PARDISO on the upper triangle: Cholesky first, symmetric indefinite when that fails.

    Away from instability the tangent is positive definite, and its Cholesky factorisation (mtype 2) is
    the cheaper one (measured at 10 050 dofs: factorisation 40 vs 46 ms, solve 2–5 vs 7 ms on the shared
    machine). A Cholesky that breaks down (PARDISO error −4: a pivot ≤ 0) proves that K is not positive
    definite, and so does one whose smallest pivot is ≤ ``CHOLESKY_PIVOT_MIN`` × the largest diagonal entry
    (numerically singular); then K is refactorised by Bunch–Kaufman LDLᵀ (mtype −2, :class:`PardisoHandle`),
    which gives the inertia (iparm(22), iparm(23)) and refuses perturbed pivots (LinearSolveError), exactly as
    before. While K stays indefinite the next factorisation starts with LDLᵀ; once LDLᵀ finds no negative
    pivot, Cholesky is tried again. A successful Cholesky means: inertia (n, 0), exact.

    The symbolic analysis of each handle is redone only when the sparsity pattern changes (compared exactly:
    shape, indptr and indices)."""

    name = "pardiso"
    wants_upper = True

    def __init__(self):
        self._chol = PardisoHandle(2)
        self._chol.iparm[9] = 13   # iparm(10): (pivot perturbation is not used by Cholesky; MKL's default)
        self._chol.iparm[20] = 0   # iparm(21): no Bunch–Kaufman for mtype 2
        self._chol.iparm[55] = 1   # iparm(56): keep the pivots for pardiso_getdiag (costs nothing measurable)
        # iparm(2) = 0: minimum degree (AMD) ordering instead of METIS nested dissection. On the thin strip it
        # needs fewer operations (PARDISO's own count, converged tangent: 34 vs 39 Mflop and 487k vs 510k
        # nonzeros in L at 10 000 free dofs, 105 vs 131 Mflop at 19 680); the paper program (default preset)
        # took 0.88 × the CPU time (two alternating pairs on the shared machine). Also measured at 10 000:
        # parallel METIS (iparm(2) = 3), the two-level factorisation (iparm(24) = 1, 10), the parallel
        # substitution (iparm(25) = 1, 2), the matrix checker off: none faster than the noise.
        self._chol.iparm[1] = 0
        self._ldlt = PardisoHandle(-2)
        self._patterns = {}        # handle id -> (shape, indptr, indices) it was analysed with
        self._h = None             # handle of the last successful factorisation
        self._prefer_ldlt = False
        self.last_type = None      # "cholesky" | "ldlt": the factorisation in use (for profiles and tests)

    def _same_pattern(self, h, K) -> bool:
        p = self._patterns.get(id(h))
        return (p is not None and p[0] == K.shape and np.array_equal(p[1], K.indptr)
                and np.array_equal(p[2], K.indices))

    def _factorise(self, h, K):
        if not self._same_pattern(h, K):
            self._patterns.pop(id(h), None)
            h.analyse(K)
            self._patterns[id(h)] = (K.shape, K.indptr.copy(), K.indices.copy())
        h.factorise(K)

    def _cholesky(self, K) -> bool:
        """True if K is (numerically) positive definite and now factorised by Cholesky."""
        try:
            self._factorise(self._chol, K)
        except LinearSolveError:  # error −4: a pivot ≤ 0, K is not positive definite
            return False
        df, da = self._chol.diagonals()
        return bool(df.size and df.min() > CHOLESKY_PIVOT_MIN * da.max())

    def factor(self, K: sp.csr_matrix, upper: bool = False):
        Ku = K if upper else sp.triu(K, format="csr")
        Ku.sort_indices()
        Ku = _with_diagonal(Ku)
        self._h = None
        if not self._prefer_ldlt and self._cholesky(Ku):
            self._h, self.last_type = self._chol, "cholesky"
            return self
        try:
            self._factorise(self._ldlt, Ku)
        except LinearSolveError:
            self._patterns.pop(id(self._ldlt), None)
            raise
        if self._ldlt.perturbed_pivots:
            raise LinearSolveError(f"PARDISO perturbed {self._ldlt.perturbed_pivots} pivot(s) below 1e-8·‖K‖ "
                                   "(numerically singular tangent)")
        self._prefer_ldlt = self._ldlt.negative > 0
        self._h, self.last_type = self._ldlt, "ldlt"
        return self

    def solve(self, b):
        if self._h is None:
            raise LinearSolveError("PARDISO: no factorised matrix (factor() failed or was not called)")
        return self._h.solve(b)  # Cholesky / Bunch–Kaufman with pivot checks: no backward-error matvec

    def inertia(self) -> Inertia:
        if self._h is self._chol:
            return Inertia(self._chol._n, 0, 0, True, 1)
        neg = self._ldlt.negative
        return Inertia(self._ldlt.positive, neg, self._ldlt.perturbed_pivots, True, -1 if neg % 2 else 1)

    def negative_pivots(self) -> int:
        return 0 if self._h is self._chol else self._ldlt.negative

    def factor_stats(self) -> tuple[int, int]:
        """(nonzeros in L, Mflop per factorisation) of the handle in use (:attr:`PardisoHandle.factor_stats`)."""
        return (self._h or self._chol).factor_stats

    def close(self):
        self._chol.release()
        self._ldlt.release()
        self._patterns.clear()
        self._h = None
        self._prefer_ldlt = False


_THREAD_CAP: list = [None]   # innermost thread_limit(threads) in force (None: none), read by PardisoHandle


def thread_limit(threads: int | None):
    """Context that caps the BLAS/MKL thread pools (OpenBLAS of numpy and SciPy, MKL of PARDISO) at
    ``threads`` (None: leave them). The FE loop alternates numpy work (small batched products) with MKL's
    factorisation; with both pools at their default (one thread per core) their idle threads spin against
    each other: on 2 cores that doubled the factorisation time (measured at 19 762 dofs: 0.124 → 0.067 s per
    Newton iteration with one thread each). The libraries are looked up at every call (≈ 0.4 ms), so that
    one loaded since (SciPy's own OpenBLAS, say) is capped too. threadpoolctl caps only libraries already
    loaded when the context is entered, and MKL is usually loaded later (by the first PARDISO solver, inside
    ``Cantilever.run``): measured there, MKL ran 2 threads and a 10k-dof factorisation took 30–300 ms on the
    shared machine instead of 30–40 ms. So :class:`PardisoHandle` also sets MKL's thread-local count
    (``MKL_Set_Num_Threads_Local``) around each call: the cap in force at its symbolic analysis, kept for
    the later phases of that analysis even outside the context."""
    if threads is None:
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        return _capped(int(threads), contextlib.nullcontext())
    return _capped(int(threads), threadpool_limits(limits=int(threads)))


@contextlib.contextmanager
def _capped(threads: int, inner):
    _THREAD_CAP.append(threads)
    try:
        with inner:
            yield
    finally:
        _THREAD_CAP.pop()


def make_solver(name: str = "auto"):
    """A new solver ("auto", "pardiso", "superlu") with the interface of the module doc; reuse it per pattern."""
    if name == "pardiso" or (name == "auto" and pardiso_available()):
        if not pardiso_available():
            raise LinearSolveError("linear_solver = 'pardiso' needs Intel MKL's mkl_rt (pip install mkl, or "
                                   "pypardiso, which depends on it; or set PYPARDISO_MKL_RT); use 'superlu' instead")
        return PardisoSolver()
    if name not in ("auto", "superlu"):
        raise LinearSolveError(f"linear_solver = {name!r}; allowed: 'auto', 'superlu', 'pardiso'")
    return SuperLUSolver()


def __getattr__(name):  # HAVE_PARDISO, evaluated on first use (locating MKL can take 0.3 s)
    if name == "HAVE_PARDISO":
        return pardiso_available()
    raise AttributeError(name)
