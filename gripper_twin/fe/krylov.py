"""Newton's linear solves by conjugate gradients preconditioned with the factorisation of an earlier tangent.

At 40–50k dofs a sparse factorisation of the 3-D tangent costs 3–6 s (one thread; 3-D fill-in), a solve with
it 0.05–0.1 s, and within a load step, or from one step to the next, the tangent changes little. So
:class:`LaggedKrylovSolver` factorises a tangent K₀ once and solves the later systems K x = b by the
preconditioned conjugate gradient method (:func:`pcg`, M = K₀⁻¹), refactorising

* when CG needed more than ``refresh_after`` iterations (the next :meth:`~LaggedKrylovSolver.factor` call
  factorises its matrix);
* at once (and then solving directly) when CG does not reach its tolerance in ``max_iter`` iterations or
  meets a direction of non-positive curvature pᵀKp ≤ 0, which proves K is not positive definite: the
  direct factorisation then gives K's exact inertia;
* when the factorised K₀ is not positive definite (an indefinite preconditioner does not suit CG);
* when the CG time since the last factorisation exceeds that factorisation's time (``refresh="cost"``, the
  default: a rent-or-buy rule, at most twice the cheaper of the two choices in hindsight; ``refresh="iterations"``
  keeps the former rule, more than ``refresh_after`` iterations in one solve).

Co-rotated preconditioner (optional, :meth:`LaggedKrylovSolver.set_frame`): with the nodal rotations R⁰ of the
factorised tangent's state and R of the current one (:mod:`.corotation`), M⁻¹ = D K₀⁻¹ Dᵀ, D =
blockdiag(R_a R⁰_aᵀ): the lagged stiffness turned with the finger.

Newton's convergence test is unaffected: it is on the true residual; CG's relative tolerance only makes the
increment inexact (an inexact Newton method). The tolerance follows Eisenstat & Walker's choice 2 (SIAM J.
Sci. Comput. 17, 1996): η_k = γ (‖b_k‖/‖b_{k−1}‖)², clipped to [``rtol``, ``eta_max``], with b_k the
right-hand side (−residual) of successive solves: loose while Newton's residual falls slowly, tight in its
quadratic phase, so the last increments, which the increment test reads, are accurate.

Inertia: exact for a freshly factorised matrix (``negative_pivots()`` as the direct solver reports it), and
−1 ("not known") while the solves are lagged. :meth:`LaggedKrylovSolver.factor_now` factorises a given
matrix at once; the 3-D finger calls it on the converged tangent of every load step (its default
``inertia="step"``), so the stability check of every recorded step is exact, and the predictor of the next
step and the next step's Newton iterations are preconditioned with that converged tangent.

Interface: that of :mod:`.linsolve` (``factor``, ``solve``, ``inertia``, ``negative_pivots``, ``close``,
``wants_upper``), so :func:`.solver.newton` and :func:`.predictor.tangent_predictor` use it unchanged.
"""
from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp

from ..errors import ParameterError
from .linsolve import Inertia, LinearSolveError, make_solver, thread_limit


def symmetric_matvec(U: sp.csr_matrix):
    """x ↦ K x for a symmetric K stored as its upper triangle U (CSR): (U + Uᵀ − diag U) x."""
    Ut = U.T.tocsr()
    d = U.diagonal()

    def mv(x):
        return U @ x + Ut @ x - d * x
    return mv


def pcg(matvec, psolve, b: np.ndarray, rtol: float, max_iter: int, check_at: int = 8):
    """Preconditioned conjugate gradients for K x = b from x = 0 (Hestenes–Stiefel; Saad, *Iterative Methods
    for Sparse Linear Systems*, Alg. 9.1). Stops when ‖r‖₂ ≤ rtol·‖b‖₂ (r = b − K x, recursively updated).

    Returns (x, iterations, status), status "converged", "max_iter", "slow" (after ``check_at`` iterations
    the mean reduction per iteration so far would need more than ``max_iter`` in all: the caller is better
    off factorising) or "negative_curvature" (pᵀKp ≤ 0: K is not positive definite; x is then the last
    iterate)."""
    x = np.zeros_like(b)
    r = b.copy()
    nb = float(np.linalg.norm(b))
    if nb == 0.0:
        return x, 0, "converged"
    z = psolve(r)
    p = z.copy()
    rz = float(r @ z)
    for it in range(1, max_iter + 1):
        Kp = matvec(p)
        pKp = float(p @ Kp)
        if not pKp > 0.0:
            return x, it, "negative_curvature"
        alpha = rz / pKp
        x += alpha * p
        r -= alpha * Kp
        nr = float(np.linalg.norm(r))
        if nr <= rtol * nb:
            return x, it, "converged"
        if it == check_at < max_iter and nr < nb and math.log(rtol) / math.log(nr / nb) * it > max_iter:
            return x, it, "slow"
        z = psolve(r)
        rz_new = float(r @ z)
        p *= rz_new / rz
        p += z
        rz = rz_new
    return x, max_iter, "max_iter"


class LaggedKrylovSolver:
    """CG preconditioned by the factorisation of an earlier tangent (module doc); the :mod:`.linsolve` interface.

    direct: the factorising solver (a :func:`.linsolve.make_solver` name, or such a solver); rtol: CG's
    relative residual; max_iter: CG iterations before falling back to a direct solve; refresh: when the next
    matrix is factorised, "cost" (default: once the CG seconds since the last factorisation exceed its seconds)
    or "iterations" (after a solve of more than ``refresh_after`` CG iterations; unused with "cost"); threads: MKL/BLAS threads of the factorisations and their solves (None: those in
    force). ``stats``: factorisations, CG solves, CG iterations, fallbacks, and seconds in factorising and in
    CG (``factor_s``, ``krylov_s``; a direct solve counts to ``krylov_s`` too)."""

    name = "lagged-krylov"
    wants_upper = True

    def __init__(self, direct: str = "auto", rtol: float = 1e-8, eta_max: float = 1e-2, max_iter: int = 40,
                 refresh_after: int = 15, threads: int | None = None, refresh: str = "cost"):
        if refresh not in ("cost", "iterations"):
            raise ParameterError(f"refresh = {refresh!r}; allowed: 'cost', 'iterations'")
        self._direct = make_solver(direct) if isinstance(direct, str) else direct
        self.rtol, self.eta_max, self.max_iter, self.refresh_after, self.threads = rtol, eta_max, max_iter, refresh_after, threads
        self.refresh = refresh
        self._frame = self._frame0 = self._free = None   # nodal rotations of _K's / _P's state, free dofs
        self._D = None            # R R⁰ᵀ per node (None: no rotation)
        self._last_factor_s = 0.0     # seconds of the last factorisation
        self._cg_since = 0.0          # CG seconds since then
        self._last_b = None       # ‖b‖ of the previous solve (forcing term)
        self._P = None            # the factorised matrix (upper triangle)
        self._K = None            # the matrix of the last factor() call
        self._mv = None
        self._fresh = False       # the factorisation is of _K itself
        self._refresh = False
        self._spd = False
        self.stats = {"factorizations": 0, "cg_solves": 0, "cg_iterations": 0, "fallbacks": 0,
                      "factor_s": 0.0, "krylov_s": 0.0}

    @staticmethod
    def _upper(K, upper):
        Ku = K if upper else sp.triu(K, format="csr")
        return Ku

    def _same_pattern(self, K) -> bool:
        P = self._P
        return (P is not None and P.shape == K.shape and P.nnz == K.nnz and np.array_equal(P.indptr, K.indptr)
                and np.array_equal(P.indices, K.indices))

    def factor_now(self, K: sp.csr_matrix, upper: bool = True):
        """Factorise K at once (exact inertia; raises LinearSolveError when K is singular)."""
        Ku = self._upper(K, upper)
        t0 = time.perf_counter()
        self._P, self._fresh = None, False
        try:
            with thread_limit(self.threads):
                self._direct.factor(Ku, upper=True)
        finally:
            self.stats["factor_s"] += time.perf_counter() - t0
        self.stats["factorizations"] += 1
        self._last_factor_s, self._cg_since = time.perf_counter() - t0, 0.0
        self._frame0, self._D = self._frame, None
        self._P, self._K, self._mv = Ku, Ku, None
        self._fresh, self._refresh = True, False
        self._spd = self._direct.negative_pivots() == 0
        return self

    def factor(self, K: sp.csr_matrix, upper: bool = False):
        """Take K as the matrix of the next solves; factorise it only when due (module doc)."""
        Ku = self._upper(K, upper)
        if self._P is None or self._refresh or not self._spd or not self._same_pattern(Ku):
            return self.factor_now(Ku)
        self._K, self._mv, self._fresh = Ku, None, False
        self._D = None
        if self._frame is not None and self._frame0 is not None:
            self._D = self._frame @ np.swapaxes(self._frame0, 1, 2)
        return self

    def set_frame(self, rotations: np.ndarray | None, free: np.ndarray | None = None):
        """Nodal rotations (n_nodes, 3, 3) at the state of the matrix of the next :meth:`factor` call, and the
        free dofs (indices into 3·n_nodes) the matrix is on; None: no co-rotation (module doc)."""
        self._frame = rotations
        if free is not None:
            self._free = free
        if rotations is None:
            self._frame0 = self._D = None

    def _psolve(self, r):
        with thread_limit(self.threads):
            return self._direct.solve(r)

    def _psolve_lagged(self, r):
        if self._D is None:
            return self._psolve(r)
        from .corotation import rotate
        y = self._psolve(rotate(self._D, r, self._free, transpose=True))
        return rotate(self._D, y, self._free)

    def solve(self, b):
        """x = K⁻¹ b for the matrix of the last :meth:`factor`: directly if it is the factorised one, else by CG."""
        if self._K is None:
            raise LinearSolveError("lagged-krylov: no matrix (factor() failed or was not called)")
        b = np.asarray(b, dtype=float)
        t0, f0 = time.perf_counter(), self.stats["factor_s"]
        try:
            if not self._fresh and b.ndim != 1:   # several right-hand sides: factorise this matrix
                self.factor_now(self._K)
            if self._fresh:
                return self._psolve(b)
            if self._mv is None:
                self._mv = symmetric_matvec(self._K)
            t1 = time.perf_counter()
            x, it, status = pcg(self._mv, self._psolve_lagged, b, self.forcing(float(np.linalg.norm(b))), self.max_iter)
            self._cg_since += time.perf_counter() - t1
            self.stats["cg_solves"] += 1
            self.stats["cg_iterations"] += it
            if status == "converged" and np.all(np.isfinite(x)):
                if (it > self.refresh_after if self.refresh == "iterations"
                        else self._cg_since > self._last_factor_s):
                    self._refresh = True
                return x
            self.stats["fallbacks"] += 1       # not positive definite, or too slow: solve it exactly
            self.factor_now(self._K)
            return self._psolve(b)
        finally:   # (a factorisation inside counts to factor_s only)
            self.stats["krylov_s"] += time.perf_counter() - t0 - (self.stats["factor_s"] - f0)

    def forcing(self, nb: float, gamma: float = 0.9) -> float:
        """CG's relative tolerance for a right-hand side of norm ``nb`` (module doc: Eisenstat–Walker 2)."""
        prev, self._last_b = self._last_b, nb
        if prev is None or prev == 0.0:
            return self.rtol
        return float(min(self.eta_max, max(self.rtol, gamma * (nb / prev) ** 2)))

    def inertia(self) -> Inertia:
        if self._fresh:
            return self._direct.inertia()
        return Inertia(None, None, 0, False, 0)

    def negative_pivots(self) -> int:
        return self._direct.negative_pivots() if self._fresh else -1

    def close(self):
        self._direct.close()
        self._P = self._K = self._mv = None
        self._frame = self._frame0 = self._D = None
        self._fresh = self._refresh = self._spd = False
