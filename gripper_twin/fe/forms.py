"""Element residuals and tangents of the variational equation (7)/(8), batched over a group of elements.

Internal virtual work ∫ S : δE dV (total Lagrangian, plane strain) with the consistent tangent
    K = ∫ Bᵀ D B dV + ∫ ∇N S ∇Nᵀ dV (geometric part),
plus, for the finite-rotation magnetic option, the energy W(θ(F)) of :mod:`.mae`.
The paper's linear magnetic term is a dead load (a constant vector, :func:`magnetic_couple_vector`).

Hooke's law on an affine group (straight P2 triangles, :class:`~.assembly.AffineMap`) takes
:func:`_hooke_affine`: component-first arrays and three large matrix products instead of per-point small
ones (the hot path of the 2-D solver); the neo-Hookean law, the polar magnet and non-affine groups take the
general per-point path below.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kinematics as kin
from . import mae
from .assembly import ElementGroup


@dataclass
class Hooke:
    """S = λ tr(E) g + 2G E + S0 with per-quadrature-point λ, G (ne, nq) and prestress S0 (ne, nq, 3)."""

    lam: np.ndarray
    G: np.ndarray
    S0: np.ndarray | None = None


@dataclass
class NeoHooke:
    lam: float
    G: float


@dataclass
class PolarMagnet:
    """Magnetic energy with the magnetization rotated by the polar rotation of F (dimensionless Mr, H)."""

    Mr: float
    Hx: float
    Hy: float


@dataclass
class Kinematics:
    F: np.ndarray
    E: np.ndarray
    detF: np.ndarray


def group_kinematics(g: ElementGroup, u: np.ndarray) -> Kinematics:
    """F, E, det F (ne, nq, 2, 2) at the quadrature points of ``g``.

    For an affine group (:attr:`ElementGroup.affine`) the arrays are transposed views of component-first
    arrays [i, J, q, e] (what :func:`element_residual_tangent` reads back without copies); the values are
    those of the direct form Hu = Σ_a u_a ⊗ ∇N_a to round-off."""
    am = g.affine
    if am is None:
        ue = u[g.edofs].reshape(g.n_elements, -1, 2)
        Hu = kin.displacement_gradient(ue, g.dN)
        F = kin.deformation_gradient(Hu)
        return Kinematics(F=F, E=kin.green_lagrange(Hu), detF=kin.det2(F))
    ne = g.n_elements
    nq = am.Wt.shape[0]
    U = u[am.idx]                                                  # [i, a, e]
    U -= U[:, :1]        # Σ_a ∇N_a = 0: relative to the first node, the round-off scales with u's variation only
    Hh = np.matmul(am.Rg.T, U).reshape(2, 2, nq, ne)              # [i, M, q, e] = Σ_a u_ai R[q, a, M]
    Hs = Hh[:, 0, None] * am.T[0][None, :, None, :]                 # Hu[i, J, q, e] = Σ_M Hh[i, M] T[M, J]
    Hs += Hh[:, 1, None] * am.T[1][None, :, None, :]
    Fs = Hs.copy()
    Fs[0, 0] += 1.0
    Fs[1, 1] += 1.0
    Hu = Hs.transpose(3, 2, 0, 1)
    F = Fs.transpose(3, 2, 0, 1)
    return Kinematics(F=F, E=kin.green_lagrange(Hu), detF=Fs[0, 0].T * Fs[1, 1].T - Fs[0, 1].T * Fs[1, 0].T)


def stress_and_tangent(law, k: Kinematics):
    """(S_voigt, S33, D) at the quadrature points for a constitutive law record."""
    if isinstance(law, Hooke):
        S, S33 = mae.svk_stress(k.E, law.lam, law.G)
        if law.S0 is not None:
            S = S + law.S0[..., :3]
        return S, S33, mae.hooke_voigt_tangent(law.lam, law.G)
    if isinstance(law, NeoHooke):
        return mae.neohooke_stress_tangent(k.F, law.lam, law.G)
    raise TypeError(f"unknown law {law!r}")


def element_residual_tangent(g: ElementGroup, k: Kinematics, law, magnet: PolarMagnet | None = None,
                             want_tangent: bool = True, want_abs: bool = True):
    """((residual, |terms|) element vectors (ne, m), tangent matrices (ne, m, m) or None).

    Residual f_a,i = Σ_q W (F S)_ij ∂N_a/∂X_j (the first Piola stress on the shape-function gradients, i.e.
    Σ_q W Bᵀ S without forming B). |terms| = Σ_q W (|F||S|)_ij |∂N_a/∂X_j| bounds the size of what the residual
    sums, so eps·|terms| is its round-off floor (None unless ``want_abs``). Tangent: material part
    Σ_q W Bᵀ D B (:func:`hooke_material_tangent` for Hooke's law) plus the geometric part Σ_q W ∇N_a·S·∇N_b
    on both components, plus the polar magnet's second derivatives.
    """
    if isinstance(law, Hooke) and magnet is None and g.affine is not None:
        return _hooke_affine(g, k, law, want_tangent, want_abs)
    S, _, D = stress_and_tangent(law, k)
    ne, nq, nb, _ = g.dN.shape
    m = 2 * nb
    S2 = np.empty(S.shape[:2] + (2, 2))
    S2[..., 0, 0], S2[..., 1, 1] = S[..., 0], S[..., 1]
    S2[..., 0, 1] = S2[..., 1, 0] = S[..., 2]
    P = np.matmul(k.F, S2)                                  # first Piola (ne, nq, 2, 2)
    re = np.matmul(g.dNW_rows, P.transpose(0, 1, 3, 2).reshape(ne, nq * 2, 2)).reshape(ne, m)
    re_abs = None
    if want_abs:
        Pabs = np.matmul(np.abs(k.F), np.abs(S2))
        re_abs = np.matmul(g.dNW_rows_abs, Pabs.transpose(0, 1, 3, 2).reshape(ne, nq * 2, 2)).reshape(ne, m)
    if magnet is not None:
        Ga, Gb = kin.rotation_gradients(g.dN)
        Wa, Wb, Waa, Wab, Wbb = mae.polar_magnetic_energy_derivatives(k.F, magnet.Mr, magnet.Hx, magnet.Hy)
        re += np.einsum("eqm,eq->em", Ga, Wa * g.W) + np.einsum("eqm,eq->em", Gb, Wb * g.W)
    if not want_tangent:
        return (re, re_abs), None
    # per-point coefficients of the reference gradient products (geometric part; Hooke's b-part added below)
    coef = np.zeros((ne, 4, nq, 3))
    coef[:, 3, :, 0] = g.W * S[..., 0]
    coef[:, 3, :, 1] = g.W * S[..., 1]
    coef[:, 3, :, 2] = g.W * S[..., 2]
    if isinstance(law, Hooke):
        ke = hooke_material_tangent(g, k.F, law.lam, law.G, coef)
    else:
        B = kin.strain_matrix(k.F, g.dN)                    # (ne, nq, 3, m)
        DB = D @ B
        DB *= g.W[:, :, None, None]
        ke = np.matmul(B.reshape(ne, nq * 3, m).transpose(0, 2, 1), DB.reshape(ne, nq * 3, m))
    R = np.matmul(coef.reshape(ne, 4, nq * 3), g.grad_products).reshape(ne, 4, nb, nb)
    ke4 = ke.reshape(ne, nb, 2, nb, 2)
    ke4[:, :, 0, :, 0] += R[:, 0] + R[:, 3]
    ke4[:, :, 1, :, 1] += R[:, 1] + R[:, 3]
    ke4[:, :, 0, :, 1] += R[:, 2]
    ke4[:, :, 1, :, 0] += R[:, 2]
    if magnet is not None:
        GaW = Ga * g.W[..., None]
        GbW = Gb * g.W[..., None]
        ke += np.einsum("eqm,eqn->emn", GaW * Waa[..., None], Ga)
        ke += np.einsum("eqm,eqn->emn", GbW * Wbb[..., None], Gb)
        cross = np.einsum("eqm,eqn->emn", GaW * Wab[..., None], Gb)
        ke += cross + cross.transpose(0, 2, 1)
    return (re, re_abs), ke


def _hooke_affine(g: ElementGroup, k: Kinematics, law: Hooke, want_tangent: bool, want_abs: bool):
    """:func:`element_residual_tangent` of Hooke's law on an affine group, component-first (no per-point
    small matrix products; the quadrature sums are three large matrix products).

    With dN = R T (:class:`~.assembly.AffineMap`) every term is a per-point quantity in the reference
    gradients: residual f_ai = Σ_q Σ_M R[q, a, M] P̂_iM with P̂ = W F S Tᵀ; tangent
        K[(a,i),(b,k)] = Σ_q Σ_MN R[q, a, M] Â_ikMN R[q, b, N],
        Â_ikMN = W [λ F̂_iM F̂_kN + G F̂_iN F̂_kM + G b_ik g_MN + δ_ik Ŝ_MN],
    F̂ = F Tᵀ, b = F Fᵀ, g = T Tᵀ, Ŝ = T S Tᵀ: the first elasticity tensor λ F⊗F + G (F ⊙ F + b ⊗ g) + S ⊗ g
    of S = λ tr(E) g + 2G E + S0 pulled to reference gradients (material + geometric parts)."""
    am = g.affine
    ne, nq, nb, _ = g.dN.shape
    m = 2 * nb
    Fs = k.F.transpose(2, 3, 1, 0)                       # [i, J, q, e]
    Es = k.E.transpose(2, 3, 1, 0)
    lam = np.asarray(law.lam, dtype=float).T             # scalar or (nq, ne)
    G = np.asarray(law.G, dtype=float).T
    tr = Es[0, 0] + Es[1, 1]
    S2 = np.empty((2, 2, nq, ne))
    np.multiply(lam, tr, out=S2[0, 0])
    S2[1, 1] = S2[0, 0]
    S2[0, 0] += 2.0 * G * Es[0, 0]
    S2[1, 1] += 2.0 * G * Es[1, 1]
    np.multiply(2.0 * G, Es[0, 1], out=S2[0, 1])
    if law.S0 is not None:
        S0 = law.S0.transpose(2, 1, 0)
        S2[0, 0] += S0[0]
        S2[1, 1] += S0[1]
        S2[0, 1] += S0[2]
    S2[1, 0] = S2[0, 1]
    T = am.T
    ST = S2[:, None, 0] * T[None, :, 0, None, :]         # (S Tᵀ)[K, M]
    ST += S2[:, None, 1] * T[None, :, 1, None, :]
    Ph = Fs[:, 0, None] * ST[0][None]                     # (F S Tᵀ)[i, M]
    Ph += Fs[:, 1, None] * ST[1][None]
    Ph *= am.Wt
    re = np.matmul(am.Rg, Ph.reshape(2, 2 * nq, ne))    # [i, a, e]
    re = np.ascontiguousarray(re.transpose(2, 1, 0)).reshape(ne, m)
    re_abs = None
    if want_abs:   # Σ_q W (|F||S|)_iJ |∂N_a/∂X_J| with the physical gradients (a bound, not a pull-back)
        Fa, Sa = np.abs(Fs), np.abs(S2)
        Pabs = Fa[:, 0, None] * Sa[0][None]                # (|F||S|)[i, J]
        Pabs += Fa[:, 1, None] * Sa[1][None]
        Pabs = np.ascontiguousarray(Pabs.transpose(3, 2, 1, 0)).reshape(ne, nq * 2, 2)   # [e, (q, J), i]
        re_abs = np.matmul(g.dNW_rows_abs, Pabs).reshape(ne, m)
    if not want_tangent:
        return (re, re_abs), None
    Fh = Fs[:, None, 0] * T[None, :, 0, None, :]         # F̂[i, M] = (F Tᵀ)[i, M]
    Fh += Fs[:, None, 1] * T[None, :, 1, None, :]
    b = Fs[:, None, 0] * Fs[None, :, 0]                   # b[i, k] = (F Fᵀ)[i, k]
    b += Fs[:, None, 1] * Fs[None, :, 1]
    W = am.Wt
    GW = G * W
    Ft = Fh.transpose(1, 2, 0, 3)                         # [M, q, i, e]
    X = np.empty((2, 2, nq, 2, 2, ne))                    # Â[M, N, q, i, k, e]
    np.multiply((lam * W * Fh).transpose(1, 2, 0, 3)[:, None, :, :, None], Ft[None, :, :, None], out=X)
    X += (GW * Fh).transpose(1, 2, 0, 3)[None, :, :, :, None] * Ft[:, None, :, None]
    X += (GW * b).transpose(2, 0, 1, 3)[None, None] * am.g[:, :, None, None, None, :]
    WS = T[:, 0, None, None, :] * ST[0][None]            # Ŝ[M, N] = (T S Tᵀ)[M, N]
    WS += T[:, 1, None, None, :] * ST[1][None]
    WS *= W
    X[:, :, :, 0, 0] += WS
    X[:, :, :, 1, 1] += WS
    Kb = np.empty((4 * ne, nb * nb))                      # [(i, k, e), (a, b)]: the long dimension first
    np.matmul(am.Pt, X.reshape(4 * nq, 4 * ne), out=Kb.T)
    ke = Kb.reshape(2, 2, ne, nb, nb).transpose(2, 3, 0, 4, 1)   # a view [e, a, i, b, k] (ReducedScatter reads it)
    return (re, re_abs), ke


def hooke_material_tangent(g: ElementGroup, F, lam, G, coef) -> np.ndarray:
    """Σ_q W Bᵀ D B of S = λ tr(E) g + 2G E without forming B (ne, m, m).

    With w_a = F ∇N_a and b = F Fᵀ, the strain variation of dof (a, i) is δE = sym(F_i· ⊗ ∇N_a), so
        K[(a,i),(b,k)] = Σ_q W [λ w_ai w_bk + G (w_bi w_ak + b_ik ∇N_a·∇N_b)].
    The b-part is returned through ``coef`` (rows 0, 1, 2: the (0,0), (1,1), (0,1) blocks as weights of the
    reference products ∂₀N_a ∂₀N_b + ∂₁N_a ∂₁N_b, see :attr:`ElementGroup.grad_products`); the caller contracts it.
    """
    ne, nq, nb, _ = g.dN.shape
    m = 2 * nb
    lamW = np.broadcast_to(lam, (ne, nq)) * g.W
    GW = np.broadcast_to(G, (ne, nq)) * g.W
    w = np.matmul(g.dN, F.transpose(0, 1, 3, 2)).reshape(ne, nq, m)     # w[e, q, (a, i)] = (F ∇N_a)_i
    wt = np.ascontiguousarray(w.transpose(0, 2, 1))                      # (ne, m, nq)
    # Σ (λ + G) W w_ai w_bk in one product; the G part must be Σ G W w_bi w_ak, which differs only in the
    # blocks i ≠ k: there it is X[a, b] = Σ G W w_a1 w_b0 (i = 0, k = 1) and its transpose (i = 1, k = 0)
    ke = np.matmul(wt, w * (lamW + GW)[..., None])
    X = np.matmul(wt[:, 1::2, :], w[:, :, 0::2] * GW[..., None])        # (ne, nb, nb)
    Dx = X - X.transpose(0, 2, 1)
    ke4 = ke.reshape(ne, nb, 2, nb, 2)
    ke4[:, :, 0, :, 1] += Dx
    ke4[:, :, 1, :, 0] -= Dx
    b00 = F[..., 0, 0] ** 2 + F[..., 0, 1] ** 2
    b11 = F[..., 1, 0] ** 2 + F[..., 1, 1] ** 2
    b01 = F[..., 0, 0] * F[..., 1, 0] + F[..., 0, 1] * F[..., 1, 1]
    for row, bik in enumerate((b00, b11, b01)):
        coef[:, row, :, 0] = coef[:, row, :, 1] = GW * bik
    return ke


def magnetic_couple_vector(g: ElementGroup, ndof: int) -> np.ndarray:
    """∫ δω dV over the group, ω = ½(∂u_y/∂x − ∂u_x/∂y): the paper's −∫ δR·M_r·H0 dV per unit M̄r·H̄0,y.

    With R = g + ½(∇uᵀ − ∇u) the magnetic term is linear in u (a dead body couple c = M̄r·H̄_y).
    """
    ne = g.n_elements
    nb = g.dN.shape[2]
    fe = np.empty((ne, nb, 2))
    fe[..., 0] = -0.5 * np.einsum("eqa,eq->ea", g.dN[..., 1], g.W)
    fe[..., 1] = 0.5 * np.einsum("eqa,eq->ea", g.dN[..., 0], g.W)
    return np.bincount(g.edofs.ravel(), weights=fe.ravel(), minlength=ndof)


def dead_gradient_vectors(g: ElementGroup, ndof: int) -> np.ndarray:
    """V (d, d, ndof) with V[i, j] · δu = ∫ ∂_j δu_i dV over the group (d = 2 or 3, interleaved dofs).

    Every dead magnetic load is a combination of these: ∫ T : ∇δu dV = Σ_ij T_ij V[i, j]·δu for a constant T."""
    ne, nq, nb, d = g.dN.shape
    I = np.einsum("eqaj,eq->eaj", g.dN, g.W)                   # ∫ ∂_j N_a per element
    V = np.zeros((d, d, ndof))
    for i in range(d):
        rows = g.edofs[:, i::d].ravel()
        for j in range(d):
            V[i, j] = np.bincount(rows, weights=I[..., j].ravel(), minlength=ndof)
    return V


def magnetization_vector(Mr: float, angle: float, d: int) -> np.ndarray:
    """M_r as a vector: magnitude Mr along (cos α, sin α) in the x–y plane (α from the finger axis +x, radians)."""
    m = np.zeros(d)
    m[0], m[1] = Mr * np.cos(angle), Mr * np.sin(angle)
    return m


def magnetic_dead_load(kind: str, V: np.ndarray, Mr_vec: np.ndarray, H_vec: np.ndarray) -> np.ndarray:
    """External force vector of a dead magnetic term (dimensionless: B = H̄, μ0 = 1).

    ``zhao``: Zhao et al. 2019's ideal hard-magnetic energy −B·(F M_r); its first Piola stress −B⊗M_r is
    constant, so f = ∫ (B⊗M_r) : ∇δu dV.
    ``linear``: the paper's −H·(R M_r) with R = g + skew(∇u) linear in u: the antisymmetric part of the same
    tensor, f = ∫ skew(H⊗M_r) : ∇δu dV, a body couple (M_r × H) on the infinitesimal rotation.
    """
    T = np.outer(H_vec, Mr_vec)
    if kind == "linear":
        T = 0.5 * (T - T.T)
    elif kind != "zhao":
        raise ValueError(f"magnetic_dead_load: kind = {kind!r}; allowed: 'linear', 'zhao'")
    return np.tensordot(T, V, axes=([0, 1], [0, 1]))


def polar_magnet(Mr: float, angle: float, Hx: float, Hy: float) -> PolarMagnet:
    """The polar-rotation magnet for M_r at ``angle`` (radians from +x): −H·(R(θ) M_r) = −Mr (H'_x cos θ + H'_y sin θ)
    with H' the field in the frame of M_r (rotated by −angle), so :func:`.mae.polar_magnetic_energy_derivatives`
    applies unchanged."""
    c, s = np.cos(angle), np.sin(angle)
    return PolarMagnet(Mr, c * Hx + s * Hy, -s * Hx + c * Hy)
