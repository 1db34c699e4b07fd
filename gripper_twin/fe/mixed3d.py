"""Mixed (u, p) MAE in 3-D (neo-Hooke; SVK in :class:`MixedSVK3`): element-wise discontinuous pressure, condensed
at element level.

Two-field (perturbed Lagrangian) form of the neo-Hookean law W = G/2 (I1 − 3) − G ln J + λ/2 (ln J)²
(:func:`.mae.neohooke3`): the volumetric energy U(J) = λ/2 (ln J)² is replaced by p ln J − p²/(2λ) with an
independent pressure p,

    Π(u, p) = ∫ [G/2 (I1 − 3) − G ln J + p ln J − p²/(2λ)] dV − f_ext·u,                         (M1)

p per element in the span of N_p: "p1" = (1, ξ, η, ζ) (discontinuous linear: Q2/P1, the inf-sup stable
pair of the 27-node hexahedron; the 20-node one's hybrid pressure in Abaqus' C3D20H/C3D20RH) or "p0" = (1)
(constant). ξ ∈ [−1, 1] are the element's reference coordinates (the hexahedra are affine: linear in ξ is
linear in x). The pressure equation ∂Π/∂p = 0 gives the projection

    p̂ = λ M⁻¹ ∫ N_p ln J dV,   M = ∫ N_p N_pᵀ dV,                                                  (M2)

so where N_p spans ln J, (M1) is the displacement law; it only weakens the volumetric constraint to
dim N_p conditions per element. The second Piola stress is S = G (g − C⁻¹) + p C⁻¹.

Newton on (u, p) with p condensed per element: with B = ∫ N_p F⁻ᵀ : ∇N dV (element, 3·nb × n_p),

    K̂ = K_uu(u, p) + λ B M⁻¹ Bᵀ,   r̂ = r_u(u, p̂(u)),   p_{k+1} = p̂(u_k) + λ M⁻¹ Bᵀ (u_{k+1} − u_k),  (M3)

K_uu(u, p) = λ-free neo-Hooke tangent with a = G − p (spatial gradients v = F⁻ᵀ∇N):
a v_ak v_bi + δ_ik ∇N_a·(S + a C⁻¹) ∇N_b, where S + a C⁻¹ = G g: the last term is the constant
G ∇N_a·∇N_b. The condensed residual is the gradient of the condensed energy
Π(u, p̂(u)) (the p-terms of r_u(p) − r_u(p̂) and λ B M⁻¹ r_p cancel), so the global system is
displacement-only and symmetric, and K̂ is its exact Hessian at p = p̂. What differs from the displacement
formulation during Newton is only the pressure in K_uu: the *linear* update p_{k+1} of (M3), not
λ ln J(u_{k+1}). A linearised rotation increment dθ changes J by O(dθ²), which at λ/G = 10³ gives the
displacement tangent a = G − λ ln J < 0 at the next iterate (a poor model of the energy); the mixed
tangent keeps the pressure the increment predicted. Bᵀ (u_{k+1} − u_k) needs no element dofs: ∇(du) =
F_{k+1} − F_k at the quadrature points, so Bᵀ du = ∫ N_p tr(F_k⁻¹ (F_{k+1} − F_k)) dV.

State: the linearisation point (F_k, F_k⁻¹, p̂_k) of the last tangent assembly, within one load step only
(:meth:`MixedLaw.start` at the step's converged start, :meth:`MixedLaw.stop` after it; a residual-only
evaluation such as the predictor's does not move it). Across load steps nothing is carried: at a converged
state p = p̂(u) to Newton's tolerance (the constraint residual is O(|du|²) of the last increment), so p̂ of the
converged u is the pressure history, and a run may start from any SolverState. Outside a step (e.g. the tip
compliance) the tangent is K̂ at p̂.

Arrays: component-major element groups (:func:`.forms3d.make_group3`: local dof i·nb + a); F (ne, nq, 3, 3).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .assembly import ElementGroup
from .forms3d import _cached, _dNt, _dNW_cols, _dNW_cols_abs, _rows   # the shared element factors and cache
from .kinematics import SYM6, green_lagrange3

#: pressure spaces per element: discontinuous linear or constant
PRESSURE_SPACES = ("p1", "p0")
#: the MAE laws for which SolverSettings.formulation = "auto" means "mixed" (measured faster at equal accuracy,
#: README "The 3-D finger")
AUTO_MIXED_LAWS = ("neohooke",)


def pressure_shape(X: np.ndarray, space: str, simplex: bool = False) -> np.ndarray:
    """N_p at the reference quadrature points X (3, nq): (nq, n_p). Hexahedra (reference [0, 1]³): 1 and
    2ξ − 1 per direction (centred, for M's conditioning); tetrahedra: 1, ξ, η, ζ."""
    if space not in PRESSURE_SPACES:
        raise ValueError(f"pressure space {space!r}; allowed: {PRESSURE_SPACES}")
    one = np.ones((X.shape[1], 1))
    if space == "p0":
        return one
    lin = X.T if simplex else 2.0 * X.T - 1.0
    return np.hstack([one, lin])


def _dN_cols(g):
    def make():
        ne, nq, nb, d = g.dN.shape
        return np.ascontiguousarray(g.dN.transpose(0, 1, 3, 2).reshape(ne, nq * d, nb))
    return _cached(g, "mixed_dN_cols", make)


def _scalar_block(g, A):
    """Σ_q ∇N_a·A_q ∇N_b (ne, nb, nb) for symmetric per-point A (ne, nq, 3, 3) including the weights."""
    ne, nq, nb, d = g.dN.shape
    X = np.matmul(g.dN, A)
    return np.matmul(X.transpose(0, 2, 1, 3).reshape(ne, nb, nq * d), _dN_cols(g))


@dataclass
class MixedLaw:
    """Pressure space, condensation and Newton pressure state of a mixed law on one element group; the
    subclasses give the volumetric measure g (ln J, tr E) and the element arrays.

    Np (nq, n_p): pressure shape functions at the quadrature points; Minv (ne, n_p, n_p): M⁻¹ of (M2)."""

    lam: float
    G: float
    Np: np.ndarray
    Minv: np.ndarray
    _lin: tuple | None = field(default=None, repr=False)   # (F_k, aux_k, p̂_k) of the last tangent assembly

    @classmethod
    def for_group(cls, g: ElementGroup, X: np.ndarray, lam: float, G: float, space: str = "p1",
                  simplex: bool = False):
        """The law on group ``g`` whose quadrature points have reference coordinates ``X`` (3, nq)."""
        Np = pressure_shape(X, space, simplex)
        M = np.einsum("eq,qi,qj->eij", g.W, Np, Np)
        return cls(float(lam), float(G), Np, np.linalg.inv(M))

    @property
    def n_pressure(self) -> int:
        return self.Np.shape[1]

    # the volumetric measure g(F) per point, and its linearisation g'(F_k) : dF (with aux_k from F_k)
    def measure(self, F: np.ndarray, detF: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _aux(self, F: np.ndarray):
        return None

    def measure_increment(self, F0: np.ndarray, aux0, dF: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    # ------------------------------------------------------------------ pressure
    def _project(self, W: np.ndarray, f: np.ndarray) -> np.ndarray:
        """λ M⁻¹ ∫ N_p f dV per element (ne, n_p) of a per-point field f (ne, nq)."""
        return self.lam * np.einsum("eij,ej->ei", self.Minv, (W * f) @ self.Np)

    def projected_pressure(self, g: ElementGroup, F: np.ndarray, detF: np.ndarray) -> np.ndarray:
        """p̂ of (M2) (ne, n_p)."""
        return self._project(g.W, self.measure(F, detF))

    def iterate_pressure(self, g: ElementGroup, F: np.ndarray, p_hat: np.ndarray) -> np.ndarray:
        """Newton's pressure at F (M3): the linear update from the last linearisation point, or p̂ without one."""
        if self._lin is None:
            return p_hat
        F0, aux0, p0 = self._lin
        return p0 + self._project(g.W, self.measure_increment(F0, aux0, F - F0))

    def start(self, F: np.ndarray, detF: np.ndarray, g: ElementGroup):
        """Begin a load step at the converged state with deformation gradients F (its p = p̂)."""
        self._lin = (F.copy(), self._aux(F), self.projected_pressure(g, F, detF))

    def stop(self):
        """End of a load step: later assemblies use p = p̂(u) (the exact Hessian of the condensed energy)."""
        self._lin = None

    def _condense(self, g: ElementGroup, ke: np.ndarray, w: np.ndarray, F: np.ndarray, aux, p_hat: np.ndarray):
        """ke += λ B M⁻¹ Bᵀ with B = Σ_q W w N_p (w (ne, nq, 3·nb): ∂g/∂u per point); move the linearisation
        point to F."""
        B = np.matmul(w.transpose(0, 2, 1), g.W[..., None] * self.Np[None])     # (ne, m, n_p)
        ke += self.lam * np.matmul(np.matmul(B, self.Minv), B.transpose(0, 2, 1))
        self._lin = (F.copy(), aux, p_hat)
        return ke


@dataclass
class MixedNeoHooke3(MixedLaw):
    """The mixed neo-Hookean law (M1): g = ln J, S = G (g − C⁻¹) + p C⁻¹."""

    def measure(self, F, detF):
        return np.log(detF)

    def _aux(self, F):
        return np.linalg.inv(F)

    def measure_increment(self, F0, F0inv, dF):
        return np.einsum("eqij,eqji->eq", F0inv, dF)        # tr(F_k⁻¹ dF) = F_k⁻ᵀ : ∇du

    def second_piola(self, g: ElementGroup, F: np.ndarray, detF: np.ndarray) -> np.ndarray:
        """S = G (g − C⁻¹) + p̂ C⁻¹ (ne, nq, 3, 3) at the consistent pressure (for output)."""
        Finv = np.linalg.inv(F)
        Ci = np.matmul(Finv, np.swapaxes(Finv, -1, -2))
        pq = self.projected_pressure(g, F, detF) @ self.Np.T
        S = (pq - self.G)[..., None, None] * Ci
        for i in range(3):
            S[..., i, i] += self.G
        return S

    # ------------------------------------------------------------------ element arrays
    def element_terms(self, g: ElementGroup, F: np.ndarray, detF: np.ndarray, want_tangent: bool = True,
                      want_abs: bool = True):
        """((r̂, |terms|) (ne, 3·nb), K̂ (ne, 3·nb, 3·nb) or None) of (M3), component-major.

        A tangent assembly moves the linearisation point to F (the next call's pressure is updated from
        here); a residual-only one (e.g. the predictor's) does not."""
        ne, nq, nb, _ = g.dN.shape
        m = 3 * nb
        G = self.G
        Finv = np.linalg.inv(F)
        FinvT = np.swapaxes(Finv, -1, -2)
        p_hat = self.projected_pressure(g, F, detF)
        phq = p_hat @ self.Np.T                                  # (ne, nq)
        P = G * F + (phq - G)[..., None, None] * FinvT            # F S at p̂
        re = np.matmul(_rows(P), _dNW_cols(g)).reshape(ne, m)
        re_abs = None
        if want_abs:
            Pabs = G * np.abs(F) + (np.abs(phq) + G)[..., None, None] * np.abs(FinvT)
            cols_abs = _dNW_cols_abs(g)
            re_abs = np.matmul(_rows(Pabs), cols_abs).reshape(ne, m)
        if not want_tangent:
            return (re, re_abs), None
        pq = self.iterate_pressure(g, F, p_hat) @ self.Np.T
        a = G - pq                                                # (ne, nq)
        W = g.W
        v = np.matmul(FinvT, _dNt(g)).reshape(ne, nq, m)           # v[e, q, (i, a)] = (F⁻ᵀ ∇N_a)_i
        vt = v.transpose(0, 2, 1)
        Mb = np.matmul(vt, v * (a * W)[..., None])                # Σ_q a W v_ai v_bk
        # a v_ak v_bi: the blocks (i, k) of Mb exchanged
        ke = np.ascontiguousarray(Mb.reshape(ne, 3, nb, 3, nb).transpose(0, 3, 2, 1, 4)).reshape(ne, m, m)
        ke5 = ke.reshape(ne, 3, nb, 3, nb)
        Kd = G * _cached(g, "mixed_laplace", lambda: _scalar_block(g, W[..., None, None] * np.eye(3)))   # Σ W ∇N_a·∇N_b
        for i in range(3):
            ke5[:, i, :, i, :] += Kd
        return (re, re_abs), self._condense(g, ke, v, F, Finv, p_hat)   # ∂ ln J/∂u_ai = v_ai


#: _gradient_dots is kept per group only up to this size (bytes); larger groups recompute it per assembly
GRADIENT_DOTS_CACHE_BYTES = 64 * 2**20


def _gradient_dots(g):
    """(ne, nq, nb·nb): ∇N_a·∇N_b at each point (reference configuration); cached up to
    :data:`GRADIENT_DOTS_CACHE_BYTES`."""
    def make():
        ne, nq, nb, _ = g.dN.shape
        return np.matmul(g.dN, _dNt(g)).reshape(ne, nq, nb * nb)
    ne, nq, nb, _ = g.dN.shape
    if 8 * ne * nq * nb * nb > GRADIENT_DOTS_CACHE_BYTES:
        return make()
    return _cached(g, "mixed_gradient_dots", make)


@dataclass
class MixedSVK3(MixedLaw):
    """The mixed St Venant–Kirchhoff law: W = G E:E + λ/2 (tr E)² has no volumetric–isochoric split; its λ
    term is the one made mixed, Π = ∫ [G E:E + p tr E − p²/(2λ)] dV, g = tr E, S = 2G E + p g
    (= SVK wherever the pressure space spans tr E). K_uu(u, p) = G (w_ak w_bi + b_ik ∇N_a·∇N_b) +
    δ_ik ∇N_a·S ∇N_b with w = F ∇N, b = F Fᵀ; ∂ tr E/∂u_ai = w_ai."""

    def measure(self, F, detF):
        H = F - np.eye(3)
        return np.einsum("...ii->...", H) + 0.5 * np.sum(H * H, axis=(-2, -1))    # tr E, from ∇u (round-off)

    def measure_increment(self, F0, aux0, dF):
        return np.sum(F0 * dF, axis=(-2, -1))                    # F_k : dF

    def _stress(self, F, pq):
        S = 2.0 * self.G * green_lagrange3(F - np.eye(3))
        for i in range(3):
            S[..., i, i] += pq
        return S

    def second_piola(self, g: ElementGroup, F: np.ndarray, detF: np.ndarray) -> np.ndarray:
        """S = 2G E + p̂ g (ne, nq, 3, 3) at the consistent pressure (for output)."""
        return self._stress(F, self.projected_pressure(g, F, detF) @ self.Np.T)

    def element_terms(self, g: ElementGroup, F: np.ndarray, detF: np.ndarray, want_tangent: bool = True,
                      want_abs: bool = True):
        """((r̂, |terms|), K̂ or None) as :meth:`MixedNeoHooke3.element_terms`, for g = tr E."""
        ne, nq, nb, _ = g.dN.shape
        m = 3 * nb
        p_hat = self.projected_pressure(g, F, detF)
        S = self._stress(F, p_hat @ self.Np.T)
        re = np.matmul(_rows(np.matmul(F, S)), _dNW_cols(g)).reshape(ne, m)
        re_abs = None
        if want_abs:
            cols_abs = _dNW_cols_abs(g)
            re_abs = np.matmul(_rows(np.matmul(np.abs(F), np.abs(S))), cols_abs).reshape(ne, m)
        if not want_tangent:
            return (re, re_abs), None
        W = g.W
        S = self._stress(F, self.iterate_pressure(g, F, p_hat) @ self.Np.T)
        w = np.matmul(F, _dNt(g)).reshape(ne, nq, m)             # w[e, q, (i, a)] = (F ∇N_a)_i
        Mb = np.matmul(w.transpose(0, 2, 1), w * (self.G * W)[..., None])
        ke = np.ascontiguousarray(Mb.reshape(ne, 3, nb, 3, nb).transpose(0, 3, 2, 1, 4)).reshape(ne, m, m)
        ke5 = ke.reshape(ne, 3, nb, 3, nb)
        b = np.matmul(F, np.swapaxes(F, -1, -2))
        coef = np.stack([self.G * W * b[..., i, j] for i, j in SYM6], axis=1)     # (ne, 6, nq)
        Kb = np.matmul(coef, _gradient_dots(g)).reshape(ne, 6, nb, nb)
        Kg = _scalar_block(g, W[..., None, None] * S)
        for c, (i, j) in enumerate(SYM6):
            if i == j:
                ke5[:, i, :, i, :] += Kb[:, c] + Kg
            else:
                ke5[:, i, :, j, :] += Kb[:, c]
                ke5[:, j, :, i, :] += Kb[:, c]
        return (re, re_abs), self._condense(g, ke, w, F, None, p_hat)


def resolved_formulation(model) -> str:
    """"mixed" or "displacement": ``model.solver.formulation`` with "auto" decided by the MAE law."""
    form = model.solver.formulation
    if form == "auto":
        return "mixed" if model.mae.law in AUTO_MIXED_LAWS else "displacement"
    return form


def for_finger(model, g_mae: ElementGroup, X: np.ndarray, element: str, pressure: str | None = None):
    """The mixed MAE law of a 3-D finger by ``model.solver.formulation`` (None: the displacement formulation
    or no MAE). ``pressure``: "p1" (default on hexahedra) or "p0" (default on the P2 tetrahedron, where
    P2/P1-discontinuous is not inf-sup stable and P2/P0 is)."""
    from ..errors import ParameterError

    if resolved_formulation(model) != "mixed":
        if pressure is not None:
            raise ParameterError(f"pressure = {pressure!r} applies to the mixed formulation only (this finger's "
                                 f"formulation = {model.solver.formulation!r} is 'displacement' for law = "
                                 f"{model.mae.law!r})")
        return None
    space = pressure or ("p0" if element == "tet2" else "p1")
    if space not in PRESSURE_SPACES:
        raise ParameterError(f"pressure = {space!r}; allowed: {', '.join(map(repr, PRESSURE_SPACES))}")
    if not g_mae.n_elements:
        return None
    cls = MixedNeoHooke3 if model.mae.law == "neohooke" else MixedSVK3
    return cls.for_group(g_mae, X, model.mae.lam, model.mae.G, space, simplex=element == "tet2")
