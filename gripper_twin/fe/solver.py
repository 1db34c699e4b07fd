"""Newton's method with load stepping and automatic step cutting for the bi-layer cantilever.

:class:`Cantilever` holds what does not change during a run (mesh, bases, element groups, load vectors,
dof sets, sparsity patterns); :meth:`Cantilever.run` executes a :class:`~.program.Program` and returns a
:class:`~.results.ProgramResult`. All quantities are dimensionless (h = 1, G_MAE = 1).

Layers, each usable on its own (the 3-D solver shares the two lower ones):

* :func:`newton`: Newton's method on the free dofs for any ``assemble(u, want_noise) -> (r, K, diag)``
  and :mod:`.linsolve` solver; raises :class:`StepFailure` (never returns an unconverged state).
  :meth:`Cantilever.solve_step` wraps it with the NiTi step law, the loads and the constraints.
* :class:`StepControl` + :mod:`.predictor`: the adaptive load stepping of one segment (fractions
  s ∈ (0, 1], step halving on failure, regrowth on success, a floor on the step size) and the predictor
  (Euler–Newton with the converged tangent by default); they know nothing about the mesh.
* :meth:`Cantilever.run`: a program = segments of :class:`StepControl` loops calling ``solve_step``.

The 3-D :class:`~.finger3d.Finger3D` is a subclass: it replaces the discretisation (mesh, laws, forms, dof
sets, outputs) and inherits ``solve_step`` and ``run``; what differs by dimension goes through ``dim``,
``support_dofs``, :meth:`Cantilever.niti_strain` and :meth:`Cantilever.magnetic_force`.

Convergence of a Newton step (:func:`converged`): the last increment is small,
max|du| ≤ utol·(1 + max|u|) (or Hairer & Wanner's estimate θ/(1 − θ)·max|du| of the error left is),
*and* the residual of the free dofs is below rtol × the step's reference force (the larger of the first
residual and ‖f_ext‖) or below its round-off floor (``diag["noise"]``, 10·eps·(‖Σ|r_e|‖ + ‖f_ext‖ +
‖|K||u|‖)). Both tolerances act: a tighter rtol gives a smaller residual unless round-off is reached.
In the plain 2-D Cantilever, once an increment is below ``CHORD_MAX``·(1 + max|u|), the next correction
reuses the last factorisation (a chord step, no tangent assembly); the test above still decides convergence.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from skfem import CellBasis, ElementTriP1, ElementTriP2, FacetBasis, LinearForm

from ..errors import ConvergenceError, ParameterError
from . import forms, niti
from .assembly import ReducedScatter, assemble_vector, make_group
from .kinematics import principal_stretch_min, to4
from .linsolve import LinearSolveError, make_solver, thread_limit
from .mesh import make_mesh, niti_elements
from .predictor import extrapolate, tangent_predictor  # noqa: F401  (extrapolate: re-exported)
from .params import Model
from .program import LoadState, Program, Segment, ramp
from .results import NodalFields, ProgramResult, StepRecord

SVK_LIMIT_STRETCH = 1.0 / math.sqrt(3.0)
NOISE_FACTOR = 10.0  # residuals below NOISE_FACTOR·eps·(size of the summed terms) are round-off
# Newton increments below COMPLETE_MIN·(1 + max|u|) are not completed by their finite rotation: the completion
# is O(|du|²), below Newton's own next error there (measured: the same iteration counts as completing every
# increment, paper program at the default preset and at --mesh 100,4,8 --steps 20, half the completions)
COMPLETE_MIN = 1e-4
# Chord iterations (``newton(chord_max=...)``): after an increment below CHORD_MAX·(1 + max|u|) the next
# correction reuses the last factorisation (and skips the tangent's assembly): its error is
# O(|du_prev|·|du|), below Newton's next correction there, and the stopping test is unchanged. Measured
# (paper program, CPU time, same stage tips to 1e-9): default preset 53 iterations both, 47 instead of 53
# factorisations; --mesh 100,4,8 --steps 20: 146 iterations both, 136 instead of 146. A larger bound
# (1e-4) saves more factorisations (43, 114) but leaves the next step's predictor an older factorisation:
# 184 instead of 146 iterations at 20 steps per stage, 3 % less CPU.
CHORD_MAX = 1e-5
CHORD_THETA_MAX = 0.1   # a chord correction that contracted less than this is followed by a new tangent


class StepFailure(Exception):
    """A load step that did not converge: reason (one line), residual history, where (x, y) if local."""

    def __init__(self, reason, history, where=None, min_stretch=np.inf):
        super().__init__(reason)
        self.reason = reason
        self.history = history
        self.where = where
        self.min_stretch = min_stretch


@dataclass
class SolverState:
    """Converged state: displacement (interleaved dofs), NiTi internal variables, load."""

    u: np.ndarray
    niti: niti.NiTiState
    load: LoadState

    def copy(self) -> "SolverState":
        return SolverState(self.u.copy(), self.niti.copy(), self.load)


@dataclass
class Constraints:
    fixed: np.ndarray          # bool mask over dofs
    values: np.ndarray         # prescribed values at the fixed dofs at the segment start (full length)
    increment: np.ndarray      # added, times s, to the prescribed values (full length)
    key: bytes = b""


@dataclass
class Counters:
    """Work done over the Cantilever's lifetime (all runs); ProgramResult holds the per-run differences."""

    newton: int = 0
    assemblies: int = 0
    factorizations: int = 0
    cuts: int = 0
    plain_retries: int = 0     # steps that failed with the finite-rotation completion and were retried without
    timing: dict = field(default_factory=lambda: {"assembly": 0.0, "constitutive": 0.0, "solve": 0.0, "rotation": 0.0})

    def snapshot(self) -> "Counters":
        return Counters(self.newton, self.assemblies, self.factorizations, self.cuts, self.plain_retries,
                        dict(self.timing))


def converged(residual: float, reference: float, noise: float, small_increment: bool, rtol: float) -> bool:
    """The Newton stopping test (module doc): a small increment and a residual below rtol·reference or its
    round-off floor ``noise``. The increment test is always required: a residual relative to a large first
    residual alone can accept an iterate whose displacement is still off by ~1e-6 h (heating in one step)."""
    return bool(small_increment and residual <= max(rtol * reference, noise))


def newton(u: np.ndarray, free: np.ndarray, assemble, solver, settings, f_scale: float, upper: bool = False,
           counters: Counters | None = None, complete=None, residual_only=None, retract=None,
           chord_max: float | None = None):
    """Newton's method on the dofs ``free`` of ``u`` (full vector, fixed dofs already at their values).

    ``assemble(u, want_noise) -> (r, K, diag)``: full residual r = f_int − f_ext, the tangent K on the free
    dofs (CSR; only its upper triangle if ``upper``), and diagnostics with at least ``"noise"`` (the
    residual's round-off floor; may be 0 unless ``want_noise``, which Newton asks for once the increment is
    small) and ``"min_stretch_mae"``, ``"min_detF"``, ``"where"``; r is None when an element inverted.
    ``solver``: a :mod:`.linsolve` solver; ``settings``: max_newton, rtol, utol (:class:`~.params.
    SolverSettings`); ``f_scale``: ‖f_ext‖ on the free dofs (the reference force is the larger of it and the
    first residual). ``complete(u, du) -> c`` (optional; full vectors): the finite-rotation completion of each
    increment (:mod:`.rotation_update`), applied as u ← u + du + c (c is zero at the fixed dofs and
    O(|du|²)); None: the plain update u ← u + du. When the iterate after a completion has an inverted
    element, the completion is taken back (the plain update) before the step fails; ``retract`` (free dofs)
    is such a completion already in ``u`` (the predictor's). ``residual_only(u, K) -> (r, None, diag)`` (optional):
    the residual and diagnostics without the tangent, its round-off floor taken with the last tangent K; once
    the increment is small Newton first tests convergence with it and assembles the tangent only when the
    iterate is not accepted (so a converged step does not assemble a tangent it never factorises).
    ``chord_max`` (optional, with ``residual_only``): after an increment max|du| ≤ chord_max·(1 + max|u|)
    the next correction is a chord step, the last factorisation applied to the residual (no tangent
    assembly, no factorisation), as long as chord corrections contract by at least ``CHORD_THETA_MAX``;
    the error of a chord correction is O(|du_prev|·|du|) against Newton's O(|du|²), and the convergence
    test is the same (``counters.factorizations`` counts only the factorisations).
    Geometry-free: the 3-D solver can call it with its own ``assemble``.

    Returns (u, info), u updated in place; info: iterations, residual (final ‖r_free‖), reference, noise,
    history, du_history, min_detF, min_stretch_mae, where, reaction (the final full residual, = reaction
    forces at the fixed dofs), negative_pivots (of the last factorised tangent; −1 if unknown).
    Raises :class:`StepFailure` (inverted element, non-finite numbers, divergence by 1e8, singular tangent,
    no convergence in max_newton iterations); convergence as in :func:`converged`.
    """
    history, du_history = [], []
    ref = None
    min_stretch = np.inf
    small_du = False
    K = None
    chord_ok = False   # the last factorisation may serve the next correction (chord_max)
    for it in range(settings.max_newton + 1):
        deferred = small_du and residual_only is not None and K is not None
        chord = chord_ok and not small_du
        r, K_new, diag = residual_only(u, K) if deferred or chord else assemble(u, small_du)
        if r is None and retract is not None:   # the completion inverted an element: the plain update instead
            u[free] -= retract
            deferred = False
            r, K_new, diag = assemble(u, small_du)
        retract = None
        if not (deferred or chord):
            K = K_new
        if r is None:
            raise StepFailure("inverted element (det F <= 0)", history, diag["where"],
                              min(min_stretch, diag["min_stretch_mae"]))
        min_stretch = min(min_stretch, diag["min_stretch_mae"])
        rf = r[free]
        nr = float(np.linalg.norm(rf))
        if not np.isfinite(nr):
            raise StepFailure("non-finite residual", history, min_stretch=min_stretch)
        history.append(nr)
        if ref is None:
            ref = max(nr, f_scale)
        if converged(nr, ref, diag["noise"], small_du, settings.rtol):
            break
        if it == settings.max_newton:
            raise StepFailure(f"no convergence in {settings.max_newton} Newton iterations", history,
                              min_stretch=min_stretch)
        if nr > 1e8 * ref:
            raise StepFailure("diverged (residual grew by 1e8)", history, min_stretch=min_stretch)
        if deferred:   # not accepted: the tangent at u after all
            r, K, diag = assemble(u, small_du)
            rf = r[free]
        t1 = time.perf_counter()
        try:
            if not chord:
                solver.factor(K, upper=upper)
            du = solver.solve(-rf)
        except LinearSolveError as e:
            raise StepFailure(f"singular tangent: {e}", history, min_stretch=min_stretch) from None
        if counters is not None:
            counters.factorizations += 0 if chord else 1
            counters.timing["solve"] += time.perf_counter() - t1
        if not np.all(np.isfinite(du)):
            raise StepFailure("non-finite Newton increment", history, min_stretch=min_stretch)
        if complete is not None and float(np.abs(du).max()) > COMPLETE_MIN * (1.0 + np.abs(u).max()):
            d = np.zeros_like(u)
            d[free] = du
            c = complete(u, d)
            if np.all(np.isfinite(c)):
                du = du + c[free]
                retract = c[free]
        u[free] += du
        du_norm = float(np.abs(du).max())
        du_history.append(du_norm)
        # the increment test, on the last increment or (Hairer & Wanner's stopping rule) on the error left
        # after it, θ/(1 − θ)·|du| with the contraction θ = |du_k|/|du_k−1| < 1: once Newton contracts
        # quadratically this accepts the iterate one factorisation earlier
        u_tol = settings.utol * (1.0 + np.abs(u).max())
        small_du = du_norm <= u_tol
        theta = du_norm / du_history[-2] if len(du_history) >= 2 and du_history[-2] > 0.0 else np.inf
        if not small_du and np.isfinite(theta):
            small_du = theta < 0.5 and theta / (1.0 - theta) * du_norm <= u_tol
        chord_ok = (chord_max is not None and residual_only is not None and du_norm <= chord_max * (1.0 + np.abs(u).max())
                    and (not chord or theta <= CHORD_THETA_MAX))
        if counters is not None:
            counters.newton += 1
    info = {"iterations": len(history) - 1, "residual": history[-1], "reference": ref, "noise": diag["noise"],
            "history": history, "du_history": du_history, "min_detF": diag["min_detF"],
            "min_stretch_mae": diag["min_stretch_mae"], "where": diag["where"], "reaction": r,
            "negative_pivots": solver.negative_pivots()}
    return u, info


class StepControl:
    """Adaptive stepping through one segment: fractions 0 < s ≤ 1 reached in ``n`` nominal steps of 1/n.

    Usage: ``while not sc.done: s_next = sc.propose(); ...; sc.accept() or sc.reject()``. A step never
    crosses a nominal step boundary k/n (``accept`` returns True on reaching one). ``reject`` halves the
    step; ``accept`` lets it grow back by ``max_growth`` up to 1/n. The step has a floor of
    1/(n·2^max_cuts): ``reject`` returns False (give up) after more than ``max_cuts`` consecutive failures
    or a failure at the floor, so that successes at ever smaller steps cannot crawl forever toward a limit
    point (before that floor, the step fell below the spacing of floats and two converged states had the
    same s). ``reason`` says why it gave up.
    """

    def __init__(self, n: int, max_cuts: int, max_growth: float):
        self.n = int(n)
        self.max_cuts = int(max_cuts)
        self.max_growth = max_growth
        self.ds_nom = 1.0 / self.n
        self.ds_min = self.ds_nom / 2.0 ** self.max_cuts
        self.s = 0.0
        self.ds = self.ds_nom
        self.consecutive = 0
        self.cuts_since_record = 0
        self.s_next = None
        self.reason = ""

    @property
    def done(self) -> bool:
        return self.s >= 1.0 - 1e-12

    def propose(self) -> float:
        boundary = (math.floor(self.s * self.n + 1e-9) + 1) / self.n
        s_next = min(self.s + self.ds, boundary)
        if boundary - s_next < 1e-9:  # do not stop a rounding error short of a step boundary
            s_next = boundary
        self.s_next = s_next
        return s_next

    def accept(self) -> bool:
        """The proposed step converged. Returns True when s is now a nominal step boundary k/n."""
        self.s = self.s_next
        self.consecutive = 0
        self.ds = min(self.ds * self.max_growth, self.ds_nom)
        return abs(self.s * self.n - round(self.s * self.n)) < 1e-9

    def reject(self) -> bool:
        """The proposed step failed. Returns False when the step may not be cut any further (give up)."""
        self.consecutive += 1
        self.cuts_since_record += 1
        if self.consecutive > self.max_cuts:
            self.reason = f"{self.consecutive - 1} consecutive step cuts"
            return False
        if self.ds <= self.ds_min * (1.0 + 1e-9) or not self.s + 0.5 * self.ds > self.s:
            self.reason = (f"the step size reached its floor (1/2^{self.max_cuts} of the nominal step) after "
                           "successes at ever smaller steps: the solution path may end at a limit point")
            return False
        self.ds *= 0.5
        return True


class Cantilever:
    """The discretised plane-strain cantilever of one :class:`~.params.Model` (``dim`` = 2 displacement components)."""

    dim = 2

    def __init__(self, model: Model | None = None):
        self.model = model = model or Model()
        s = model.solver
        if s.dimension != 2:
            raise ParameterError("Cantilever is the 2-D plane-strain model; for dimension = 3 use Finger3D "
                                 "(or make_finger(model), which picks by dimension)")
        geo = model.geometry
        self.mesh, self.mesh_spec = make_mesh(geo, s.mesh, s.pattern)
        element = ElementTriP2() if s.order == 2 else ElementTriP1()
        self.basis = CellBasis(self.mesh, element, intorder=4 if s.order == 2 else 1)
        self.ndof = 2 * self.basis.N
        is_niti = niti_elements(self.mesh, geo.h_N)
        self.g_niti = make_group(self.basis, np.flatnonzero(is_niti))
        self.g_mae = make_group(self.basis, np.flatnonzero(~is_niti))
        self.groups = [g for g in (self.g_niti, self.g_mae) if g.n_elements]
        self.nq = self.basis.X.shape[1]
        self.omega_vector = forms.magnetic_couple_vector(self.g_mae, self.ndof)
        self.gradient_vectors = forms.dead_gradient_vectors(self.g_mae, self.ndof) if self.g_mae.n_elements else None
        L = geo.length
        tip_facets = self.mesh.facets_satisfying(lambda x: np.isclose(x[0], L))
        fb = FacetBasis(self.mesh, element, facets=tip_facets, intorder=4)

        @LinearForm
        def unit(v, w):
            return v

        @LinearForm
        def moment(v, w):  # t_x = −12 m (y − ½)/h³ gives a moment m about the face midpoint
            return -12.0 * (w.x[1] - 0.5) * v

        self.tip_force_vectors = np.zeros((2, self.ndof))
        scalar = unit.assemble(fb)  # ∫ v ds over the face (face length h = 1): unit traction = unit force
        self.tip_force_vectors[0, 0::2] = scalar
        self.tip_force_vectors[1, 1::2] = scalar
        self.tip_moment_vector = np.zeros(self.ndof)
        self.tip_moment_vector[0::2] = moment.assemble(fb)
        sdofs = self.basis.doflocs
        self.clamp_dofs = _vector_dofs(np.flatnonzero(np.isclose(sdofs[0], 0.0)))
        #: dofs held at zero throughout (clamp; in 3-D also the symmetry / side planes' u_z)
        self.support_dofs = self.clamp_dofs
        self.tip_dofs = _vector_dofs(np.flatnonzero(np.isclose(sdofs[0], L)))
        eps = 1e-10  # probe points nudged inside: the element finder may miss points exactly on the boundary
        #: probe matrix (3 × scalar dofs) of the end-face midpoint, bottom and top corners (x = l, y = ½, 0, 1)
        self.tip_probe = probe_matrix(self.basis, np.array([[L - eps] * 3, [0.5, eps, 1.0 - eps]]))
        self._init_solver_caches()

    def _init_solver_caches(self):
        """The per-constraint-set caches (scatter maps, linear solvers, the predictor's converged-tangent flags)
        and the work counters; shared by the 2-D and the 3-D finger's constructors."""
        self._scatter_cache: dict[bytes, ReducedScatter] = {}
        self._linsolvers: dict = {}
        self._converged_tangent: dict[bytes, bool] = {}   # per constraint set: solver holds a converged K
        self._rotation_cache: dict = {}                    # per constraint set: the finite-rotation completion
        self.counters = Counters()

    # ------------------------------------------------------------------ dof sets and outputs
    def contact_dofs(self, contact_length: float) -> np.ndarray:
        """Vector dofs of the top (MAE) surface over the last ``contact_length`` of the finger."""
        L = self.model.geometry.length
        d = self.basis.doflocs
        sel = np.isclose(d[1], 1.0) & (d[0] >= L - contact_length - 1e-12)
        return _vector_dofs(np.flatnonzero(sel))

    def tip_kinematics(self, u: np.ndarray):
        """(ux, uy, rotation) of the end face: midpoint displacement and rotation of the bottom→top chord."""
        ux = self.tip_probe @ u[0::2]
        uy = self.tip_probe @ u[1::2]
        L = self.model.geometry.length
        dx = (L + ux[2]) - (L + ux[1])
        dy = (1.0 + uy[2]) - (0.0 + uy[1])
        return float(ux[0]), float(uy[0]), float(math.atan2(-dx, dy))

    def initial_state(self) -> SolverState:
        return SolverState(np.zeros(self.ndof), niti.NiTiState.initial((self.g_niti.n_elements, self.nq)), LoadState())

    def scatter(self, c: Constraints) -> ReducedScatter:
        """The (cached) pattern and scatter map of the tangent on the free dofs of ``c``."""
        sc = self._scatter_cache.get(c.key)
        if sc is None:
            upper = self.linear_solver(c).wants_upper
            sc = self._scatter_cache[c.key] = ReducedScatter(self.groups, ~c.fixed, upper=upper)
        return sc

    def linear_solver(self, c: Constraints):
        """The (cached) linear solver of constraint set ``c`` (:mod:`.linsolve`): one per sparsity pattern, so
        that PARDISO's symbolic analysis is reused."""
        if c.key not in self._linsolvers:
            self._linsolvers[c.key] = make_solver(self.model.solver.linear_solver)
        return self._linsolvers[c.key]

    def close(self):
        """Release the linear solvers' factorisations (MKL memory); the Cantilever stays usable."""
        for solver in self._linsolvers.values():
            solver.close()
        self._linsolvers.clear()
        self._scatter_cache.clear()
        self._converged_tangent.clear()
        self._rotation_cache.clear()

    def rotation_corrector(self, c: Constraints):
        """The (cached) finite-rotation completion ``complete(u, du) -> c`` of constraint set ``c``
        (:class:`~.rotation_update.RotationCorrector`, weighted by the groups' small-strain shear moduli, NiTi
        austenite), or None when ``SolverSettings.update`` is "linear" or the model is not 2-D."""
        if self.model.solver.update != "rotation" or self.dim != 2:
            return None
        rc = self._rotation_cache.get(c.key)
        if rc is None:
            from .rotation_update import RotationCorrector
            p = self.model.niti
            g_niti = p.E_A / (2.0 * (1.0 + p.nu))
            weights = [g_niti if g is self.g_niti else self.model.mae.G for g in self.groups]
            rc = self._rotation_cache[c.key] = RotationCorrector(self.groups, c.fixed, weights).correction
        return rc

    def _timed_completion(self, complete):
        def timed(u, du):
            t0 = time.perf_counter()
            c = complete(u, du)
            self.counters.timing["rotation"] += time.perf_counter() - t0
            return c
        return timed

    def factor_tangent(self, u: np.ndarray, laws, c: Constraints):
        """Assemble and factorise the tangent at ``u`` on the free dofs of ``c``.

        Returns (solver, scatter): ``solver.solve(b[scatter.free])`` solves with the tangent, ``scatter.free``
        are the free dofs. Raises LinearSolveError on a singular tangent."""
        sc = self.scatter(c)
        _, K, _ = self.residual_and_tangent(u, laws, np.zeros(self.ndof), sc, want_noise=False)  # dead loads: no tangent
        self._converged_tangent[c.key] = False   # K at an arbitrary u: not the predictor's converged tangent
        return self.linear_solver(c).factor(K, upper=sc.upper), sc

    def constraints(self, seg: Segment | None, u_start: np.ndarray) -> Constraints:
        """The fixed dofs of segment ``seg``: the supports at zero, held patches where ``u_start`` has them, a
        prescribed tip displacement as an increment (interleaved dofs of ``dim`` components)."""
        d = self.dim
        fixed = np.zeros(self.ndof, dtype=bool)
        fixed[self.support_dofs] = True
        values = np.zeros(self.ndof)
        inc = np.zeros(self.ndof)
        key = ["clamp"]
        if seg is not None:
            for h in seg.hold:
                dofs = self.tip_dofs if h == "tip" else self.contact_dofs(seg.contact_length)
                fixed[dofs] = True
                values[dofs] = u_start[dofs]
                key.append(f"{h}:{seg.contact_length}")
            if seg.tip_displacement is not None:
                fixed[self.tip_dofs] = True
                values[self.tip_dofs] = u_start[self.tip_dofs]
                inc[self.tip_dofs[0::d]] = seg.tip_displacement[0]
                inc[self.tip_dofs[1::d]] = seg.tip_displacement[1]
                key.append("tip")
        values[self.support_dofs] = 0.0
        return Constraints(fixed, values, inc, "|".join(sorted(set(key))).encode())

    # ------------------------------------------------------------------ laws for a step
    def laws(self, coeffs: niti.StepCoefficients | None, load: LoadState):
        """[(group, law, magnet)] of one step: the NiTi step law of ``coeffs`` (from
        :func:`.niti.step_coefficients`; None if there is no NiTi) and the MAE law at ``load``."""
        mae_p = self.model.mae
        laws = []
        if self.g_niti.n_elements:
            S0 = np.stack([coeffs.T0[..., 0], coeffs.T0[..., 1], coeffs.T0[..., 3]], axis=-1)
            laws.append((self.g_niti, forms.Hooke(coeffs.lam, coeffs.G, S0), None))
        if self.g_mae.n_elements:
            law = forms.Hooke(mae_p.lam, mae_p.G) if mae_p.law == "svk" else forms.NeoHooke(mae_p.lam, mae_p.G)
            magnet = (forms.polar_magnet(mae_p.Mr, mae_p.Mr_angle, load.Hx, load.Hy)
                      if mae_p.magnetization == "polar" else None)
            laws.append((self.g_mae, law, magnet))
        return laws

    def external_force(self, load: LoadState) -> np.ndarray:
        f = self.tip_force_vectors[0] * load.tip_force[0] + self.tip_force_vectors[1] * load.tip_force[1]
        return f + self.tip_moment_vector * load.tip_moment + self.magnetic_force(load)

    def magnetic_force(self, load: LoadState) -> np.ndarray:
        """The dead magnetic load of the ``linear`` or ``zhao`` term at the field of ``load`` (:func:`.forms.
        magnetic_dead_load`, M_r at ``Mr_angle``); zero for ``polar``, whose energy is in the forms."""
        mae_p = self.model.mae
        if mae_p.magnetization == "polar" or self.gradient_vectors is None:
            return np.zeros(self.ndof)
        M = forms.magnetization_vector(mae_p.Mr, mae_p.Mr_angle, 2)
        return forms.magnetic_dead_load(mae_p.magnetization, self.gradient_vectors, M, np.array([load.Hx, load.Hy]))

    def niti_strain(self, u: np.ndarray) -> np.ndarray:
        """Green–Lagrange strain of the NiTi group in the layout of its state ([xx, yy, zz = 0, xy])."""
        return to4(forms.group_kinematics(self.g_niti, u).E)

    # the element kernels of this dimension (Finger3D overrides these three)
    def group_kinematics(self, g, u):
        """F, E, det F at the quadrature points of group ``g`` (plane strain)."""
        return forms.group_kinematics(g, u)

    @staticmethod
    def principal_stretch_min(F):
        return principal_stretch_min(F)

    def element_terms(self, g, k, law, magnet, want_tangent: bool, want_abs: bool):
        """((residual, |terms|), tangent) element arrays of group ``g`` (per unit width)."""
        return forms.element_residual_tangent(g, k, law, magnet, want_tangent=want_tangent, want_abs=want_abs)

    def residual_and_tangent(self, u, laws, f_ext, scatter: ReducedScatter | None, want_noise: bool = True,
                             noise_tangent=None):
        """Full residual r = f_int − f_ext, reduced tangent (if ``scatter``), kinematic diagnostics.

        ``diag["noise"]`` is the residual's round-off floor (0 unless ``want_noise``: it costs a second pass
        over the quadrature points and a product with |K|, and Newton needs it only once the increment is
        small). ``noise_tangent`` = (K, its ReducedScatter): without ``scatter``, the |K||u| part of the floor
        is taken with that tangent (Newton's last one, at an iterate within the increment tolerance of u)."""
        t0 = time.perf_counter()
        res, res_abs, mats, diag = [], [], [], {"min_detF": np.inf, "where": None, "min_stretch_mae": np.inf}
        for g, law, magnet in laws:
            k = self.group_kinematics(g, u)
            i = int(np.argmin(k.detF))
            dmin = float(k.detF.ravel()[i])
            if dmin < diag["min_detF"]:
                diag["min_detF"] = dmin
                diag["where"] = tuple(float(v) for v in g.xq.reshape(-1, self.dim)[i])
            if g is not self.g_niti:   # every MAE group (3-D: also its fully integrated clamp column)
                diag["min_stretch_mae"] = min(diag["min_stretch_mae"], float(self.principal_stretch_min(k.F).min()))
            if dmin <= 0.0:
                return None, None, diag
            (re, re_abs), ke = self.element_terms(g, k, law, magnet, want_tangent=scatter is not None,
                                                  want_abs=want_noise)
            res.append(re)
            res_abs.append(re_abs)
            mats.append(ke)
        r = assemble_vector(self.groups, res, self.ndof) - f_ext
        diag["noise"] = 0.0
        if want_noise:  # round-off floor of the residual: eps × the size of the summed terms (see forms)
            diag["noise"] = NOISE_FACTOR * np.finfo(float).eps * (
                float(np.linalg.norm(assemble_vector(self.groups, res_abs, self.ndof))) + float(np.linalg.norm(f_ext)))
        K = scatter.matrix(mats) if scatter is not None else None
        Kn, sn = (K, scatter) if K is not None or noise_tangent is None else noise_tangent
        if Kn is not None and want_noise:
            # strains come from differences of displacements as large as |u|, so the residual cannot
            # resolve changes below ~eps·|K|·|u|; that is its floor for large deflections
            absK = abs(Kn)
            au = np.abs(u[sn.free])
            Ku = absK @ au
            if sn.upper:  # |K| = |U| + |U|ᵀ − diag
                Ku += absK.T @ au - absK.diagonal() * au
            diag["noise"] += NOISE_FACTOR * np.finfo(float).eps * float(np.linalg.norm(Ku))
        self.counters.assemblies += 1
        self.counters.timing["assembly"] += time.perf_counter() - t0
        return r, K, diag

    # ------------------------------------------------------------------ one load step
    def solve_step(self, a: SolverState, load: LoadState, c: Constraints, s: float, predictor=None):
        """Newton from the converged state ``a`` to equilibrium under ``load``, with the prescribed dofs of ``c`` at
        fraction ``s`` of their increment, starting from ``predictor`` (full dof vector; None: from ``a.u``).

        Returns (state, info), info as returned by :func:`newton`. Raises :class:`StepFailure` when Newton does
        not converge. With the finite-rotation completion (``SolverSettings.update = "rotation"``) a step that
        fails is tried once more with the plain update from the plain predictor (the former algorithm) before
        it fails: the completion may not make a step fail that converged without it."""
        st = self.model.solver
        t0 = time.perf_counter()
        coeffs = niti.step_coefficients(self.model.niti, a.niti, load.Theta, st.integrator) if self.g_niti.n_elements else None
        self.counters.timing["constitutive"] += time.perf_counter() - t0
        laws = self.laws(coeffs, load)
        f_ext = self.external_force(load)
        scatter = self.scatter(c)
        free = scatter.free
        u = a.u.copy() if predictor is None else predictor.copy()
        u[c.fixed] = (c.values + s * c.increment)[c.fixed]
        solver = self.linear_solver(c)
        complete = self.rotation_corrector(c)
        complete = None if complete is None else self._timed_completion(complete)
        retract = None
        if predictor is None and st.predictor == "tangent" and self._converged_tangent.get(c.key):
            t1 = time.perf_counter()
            up = tangent_predictor(u, free, lambda v: self.residual_and_tangent(v, laws, f_ext, None, False)[0], solver)
            self.counters.timing["solve"] += time.perf_counter() - t1   # (its residual is timed as assembly)
            if up is not None:
                if complete is not None:
                    cu = complete(u, up - u)
                    if np.all(np.isfinite(cu)):
                        retract = cu[free]
                        u_plain = up.copy()
                        up += cu
                u = up
        self._converged_tangent[c.key] = False
        f_scale = max(np.linalg.norm(f_ext[free]), 1e-30)
        u_plain = u.copy() if retract is None else u_plain
        assemble = lambda v, want_noise: self.residual_and_tangent(v, laws, f_ext, scatter, want_noise)  # noqa: E731
        residual_only = None if type(self).residual_and_tangent is not Cantilever.residual_and_tangent else (
            lambda v, Kp: self.residual_and_tangent(v, laws, f_ext, None, True, noise_tangent=(Kp, scatter)))
        try:
            u, info = newton(u, free, assemble, solver, st, f_scale, upper=scatter.upper, counters=self.counters,
                             complete=complete, retract=retract,
                             residual_only=residual_only, chord_max=CHORD_MAX)
        except StepFailure:
            if complete is None:
                raise
            self.counters.plain_retries += 1
            u, info = newton(u_plain, free, assemble, solver, st, f_scale, upper=scatter.upper, counters=self.counters,
                             residual_only=residual_only, chord_max=CHORD_MAX)
        self._converged_tangent[c.key] = True   # the solver holds K near the converged u: the next predictor's
        t0 = time.perf_counter()
        new_niti = a.niti
        if self.g_niti.n_elements:
            new_niti = niti.finish_step(self.model.niti, a.niti, coeffs, self.niti_strain(u))
        self.counters.timing["constitutive"] += time.perf_counter() - t0
        return SolverState(u, new_niti, load), info

    # ------------------------------------------------------------------ stresses at quadrature points
    def stress_fields(self, state: SolverState):
        """Stress intensity at quadrature points of each group and the NiTi phase strain (xx)."""
        out = {}
        mae_p = self.model.mae
        if self.g_niti.n_elements:
            k = forms.group_kinematics(self.g_niti, state.u)
            # the converged stress is T = dev part (state.S) + mean stress; recompute from the state
            lam, G = niti.reuss_moduli(self.model.niti, state.niti.phi)
            Ee = to4(k.E) - state.niti.e_ph
            T = (lam * niti.trace4(Ee))[..., None] * niti.IDENTITY4 + 2 * G[..., None] * Ee
            out["niti_sigma_i"] = niti.stress_intensity4(T)
            out["niti_e_xx"] = state.niti.e_ph[..., 0]
        if self.g_mae.n_elements:
            k = forms.group_kinematics(self.g_mae, state.u)
            if mae_p.law == "svk":
                S, S33 = forms.mae.svk_stress(k.E, mae_p.lam, mae_p.G)
            else:
                S, S33, _ = forms.mae.neohooke_stress_tangent(k.F, mae_p.lam, mae_p.G)
            T = np.stack([S[..., 0], S[..., 1], S33, S[..., 2]], axis=-1)
            out["mae_sigma_i"] = niti.stress_intensity4(T)
        return out

    def nodal_fields(self, state: SolverState) -> NodalFields:
        nv = self.mesh.p.shape[1]
        sf = self.stress_fields(state)
        si = np.zeros(self.mesh.t.shape[1])
        exx = np.zeros(self.mesh.t.shape[1])
        if self.g_niti.n_elements:
            si[self.g_niti.elements] = sf["niti_sigma_i"].mean(axis=1)
            exx[self.g_niti.elements] = sf["niti_e_xx"].mean(axis=1)
        if self.g_mae.n_elements:
            si[self.g_mae.elements] = sf["mae_sigma_i"].mean(axis=1)
        cnt = np.bincount(self.mesh.t.ravel(), minlength=nv)
        to_nodes = lambda v: np.bincount(self.mesh.t.ravel(), np.repeat(v[None, :], 3, 0).ravel(), minlength=nv) / cnt  # noqa: E731
        return NodalFields(points=self.mesh.p.T.copy(), triangles=self.mesh.t.T.copy(),
                           displacement=np.stack([state.u[0:2 * nv:2], state.u[1:2 * nv:2]], axis=1),
                           stress_intensity=to_nodes(si), phase_strain_xx=to_nodes(exx),
                           is_niti=np.isin(np.arange(self.mesh.t.shape[1]), self.g_niti.elements))

    def record(self, state: SolverState, stage: str, step: int, info: dict, cuts: int) -> StepRecord:
        ux, uy, rot = self.tip_kinematics(state.u)
        sf = self.stress_fields(state)
        si = max(float(v.max()) for k, v in sf.items() if k.endswith("sigma_i"))
        exx = float(sf["niti_e_xx"].max()) if "niti_e_xx" in sf else 0.0
        rec = StepRecord(stage=stage, step=step, H=state.load.H, field_angle=state.load.field_angle,
                         Theta=state.load.Theta, tip_ux=ux, tip_uy=uy, tip_rotation=rot,
                         max_phase_strain_xx=exx, max_stress_intensity=si,
                         mean_phase_fraction=float(state.niti.phi.mean()) if state.niti.phi.size else 0.0,
                         newton_iterations=info["iterations"], residual=info["residual"], cuts=cuts,
                         min_detF=info["min_detF"], min_stretch_mae=info["min_stretch_mae"],
                         negative_pivots=info["negative_pivots"])
        return rec

    def reactions(self, r: np.ndarray, cons: Constraints) -> dict:
        """(x, y) sums of the reaction r (the residual at the fixed dofs) at the clamp and at the held dofs
        (fixed, not supports): forces per unit width."""
        d = self.dim
        held = cons.fixed.copy()
        held[self.support_dofs] = False
        hd = np.flatnonzero(held)
        return {"clamp": (float(r[self.clamp_dofs[0::d]].sum()), float(r[self.clamp_dofs[1::d]].sum())),
                "held": (float(r[hd[hd % d == 0]].sum()), float(r[hd[hd % d == 1]].sum()))}

    # ------------------------------------------------------------------ whole program
    def run(self, program: Program, state: SolverState | None = None, progress=None,
            keep_states: bool = False, on_step=None) -> ProgramResult:
        """Run ``program`` from ``state`` (default: undeformed, austenite, program.initial load)."""
        with thread_limit(self.model.solver.threads):
            return self._run(program, state, progress, keep_states, on_step)

    def _run(self, program, state, progress, keep_states, on_step) -> ProgramResult:
        t_start = time.perf_counter()
        c0 = self.counters.snapshot()
        if state is None:
            state = self.initial_state()
            state.load = program.initial
        st = self.model.solver
        history, stages, states, reactions = [], {}, [], {}
        step = 0
        for seg in program.segments:
            cons = self.constraints(seg, state.u)
            start = state
            sc = StepControl(seg.steps, st.max_cuts, st.max_growth)
            attempts: list[StepFailure] = []
            info = None
            past = [(0.0, state.u)]     # converged (s, u) of this segment, newest last (for the predictor)
            while not sc.done:
                s_next = sc.propose()
                load = ramp(start.load, seg, s_next)
                pred = extrapolate(past, s_next) if st.predictor == "extrapolate" and st.extrapolate else None
                try:
                    state_new, info = self.solve_step(state, load, cons, s_next, pred)
                except StepFailure as f:
                    self.counters.cuts += 1
                    attempts.append(f)
                    if not sc.reject():
                        raise _refusal_message(self.model, seg, step, s_next, load, attempts, sc.reason,
                                               sc.cuts_since_record - 1) from None
                    continue
                attempts = []
                state = state_new
                past = (past + [(s_next, state.u)])[-2:]
                if on_step is not None:
                    on_step(state, info)
                if sc.accept():
                    step += 1
                    rec = self.record(state, seg.name, step, info, sc.cuts_since_record)
                    _check_finite(rec, seg.name, step, state.load, info["history"])
                    history.append(rec)
                    if keep_states:
                        states.append(state.copy())
                    sc.cuts_since_record = 0
                    if progress is not None:
                        progress(1)
            stages[seg.name] = history[-1]
            reactions[seg.name] = self.reactions(info["reaction"], cons)
        wall = time.perf_counter() - t_start
        return ProgramResult(model=self.model, program=program, history=history, stages=stages,
                             reactions=reactions, fields=self.nodal_fields(state), final_state=state,
                             states=states, dofs=self.ndof, wall_s=wall,
                             newton_iterations=self.counters.newton - c0.newton,
                             assemblies=self.counters.assemblies - c0.assemblies,
                             cuts=self.counters.cuts - c0.cuts,
                             timing={k: v - c0.timing.get(k, 0.0) for k, v in self.counters.timing.items()},
                             mesh_spec=self.mesh_spec)


def _refusal_message(model, seg, step, s_next, load, attempts, why: str = "", cuts: int | None = None) -> ConvergenceError:
    last = attempts[-1]
    cuts = len(attempts) - 1 if cuts is None else cuts
    reasons = []
    for a in attempts:
        txt = a.reason + (f" at ({', '.join('xyz'[:len(a.where)])}) = ({', '.join(f'{v:.3f}' for v in a.where)}) h"
                          if a.where else "")
        if txt not in reasons:
            reasons.append(txt)
    min_stretch = min(a.min_stretch for a in attempts)
    inverted = [a for a in attempts if "inverted" in a.reason]
    where = inverted[0].where if inverted else last.where
    hint = ""
    if model.mae.law == "svk" and (inverted or min_stretch < SVK_LIMIT_STRETCH):
        # the clamped top corner (x = 0, y = h) is singular: its compression grows without bound as the mesh is
        # refined there (README "The 3-D finger", clamped corner)
        corner = (" at the clamped top corner" if where is not None and where[0] < 0.2 and where[1] > 0.5 else "")
        hint = (f" The smallest MAE principal stretch reached was {min_stretch:.3f}{corner}; the St Venant–Kirchhoff "
                f"MAE loses stability in uniaxial compression below 1/sqrt(3) = {SVK_LIMIT_STRETCH:.3f} (its nominal "
                "stress peaks there): try the neo-Hookean MAE (MAEParams(law='neohooke'), CLI --mae-law neohooke) or "
                "a coarser mesh at the clamped corner (a smaller clamp grading; 3-D: clamp cells of at least "
                "MeshSpec3D.min_clamp_cell = 0.04 h by default).")
    return ConvergenceError(
        f"Newton failed in segment {seg.name!r}, step {step + 1} (fraction {s_next:.4g}), load H = {load.H:.4g}, "
        f"Theta = {load.Theta:.4g} K, after {cuts} step cuts{f' ({why})' if why else ''}: "
        f"{'; '.join(reasons)}; last residual "
        f"history {['%.3e' % v for v in last.history]}.{hint}",
        stage=seg.name, step=step, load=load.to_dict(), residual_history=last.history, reason=last.reason, where=where)


def probe_matrix(basis, x: np.ndarray):
    """``basis.probes(x)`` (CSR, points × scalar dofs: the values of a field at the points ``x`` (2, n)) of a
    triangle basis, the elements found by testing all of them (vectorised). scikit-fem's element finder builds
    a KD-tree (scipy.spatial, whose import pulls scipy.special: 0.2–0.4 s per process) for the few probes
    here; this gives the same matrix."""
    import scipy.sparse as sp

    mapping, elem = basis.mapping, basis.elem
    X = mapping.invF(x[:, None, :], tind=np.arange(basis.mesh.t.shape[1]))        # (2, elements, points)
    eps = 2.0 * np.finfo(float).eps
    inside = (X[0] >= -eps) & (X[1] >= -eps) & (1.0 - X[0] - X[1] >= -eps)
    if not inside.any(axis=0).all():
        raise ParameterError("probe point outside the mesh")
    cells = inside.argmax(axis=0)
    pts = mapping.invF(x[:, :, None], tind=cells)
    phis = np.array([elem.gbasis(mapping, pts, k, tind=cells)[0] for k in range(basis.Nbfun)]).reshape(basis.Nbfun, -1)
    n = x.shape[1]
    rows = np.tile(np.arange(n), basis.Nbfun)
    cols = basis.element_dofs[:, cells].ravel()
    return sp.csr_matrix((phis.ravel(), (rows, cols)), shape=(n, basis.N))


def _vector_dofs(scalar_dofs: np.ndarray) -> np.ndarray:
    return np.stack([2 * scalar_dofs, 2 * scalar_dofs + 1], axis=1).ravel()


def _check_finite(rec: StepRecord, stage: str, step: int, load: LoadState, history):
    for k, v in rec.__dict__.items():
        if isinstance(v, float) and not np.isfinite(v) and k not in ("min_stretch_mae", "min_detF"):
            raise ConvergenceError(f"non-finite {k} in segment {stage!r}, step {step} at load H = {load.H:.4g}, "
                                   f"Theta = {load.Theta:.4g} K", stage=stage, step=step, load=load.to_dict(),
                                   residual_history=history, reason=f"non-finite {k}")


def run_program(model: Model | None = None, program: Program | None = None, **kw) -> ProgramResult:
    """Convenience: build the finger for ``model`` (2-D or 3-D by its dimension) and run ``program`` (default:
    the paper's)."""
    from .finger3d import make_finger
    from .program import paper_program

    return make_finger(model).run(program or paper_program(), **kw)
