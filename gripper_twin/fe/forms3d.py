"""3-D element residuals and consistent tangents of the variational equation (7)/(8), batched over elements.

Internal virtual work ∫ S : δE dV (total Lagrangian) with δE = sym(Fᵀ ∇δu). For dof (a, i) of shape function N_a
the element residual is f_ai = Σ_q W (F S)_ij ∂_j N_a (first Piola stress on the reference gradients), and the
tangent K[(a,i),(b,k)] = Σ_q W [material + geometric] is contracted without B matrices:

* St Venant–Kirchhoff / NiTi Hooke (S = λ tr E g + 2G E + S0), with w_a = F ∇N_a and b = F Fᵀ:
  λ w_ai w_bk + G (w_ak w_bi + b_ik ∇N_a·∇N_b) + δ_ik ∇N_a·S ∇N_b;
* neo-Hooke (:func:`.mae.neohooke3`), with v_a = F⁻ᵀ ∇N_a and a = G − λ ln J:
  λ v_ai v_bk + a v_ak v_bi + δ_ik ∇N_a·(S + a C⁻¹) ∇N_b.

The magnetic options ``linear`` and ``zhao`` are dead loads (constant vectors, :func:`.forms.dead_gradient_vectors`).
Elements and dofs: any scikit-fem 3-D element; global dofs interleaved (node a, component i) ↦ 3a + i, element
arrays component-major (local index i·nb + a, :func:`make_group3`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from . import kinematics as kin
from . import mae
from .assembly import ElementGroup, make_group


def _cached(g: ElementGroup, name: str, make):
    if name not in g._cache:
        g._cache[name] = make()
    return g._cache[name]


def make_group3(basis, elements: np.ndarray) -> ElementGroup:
    """The element group of ``elements`` with its vector dofs in *component-major* order: local index
    i·nb + a ↦ global dof 3a + i (node a, component i). The forms of this module work in that layout: every
    product they take is then over whole contiguous blocks (no interleaved strides), and the scatter map,
    built once from ``edofs``, puts the entries where the interleaved numbering wants them."""
    g = make_group(basis, elements)
    ne, m = g.edofs.shape
    nb = m // 3
    g = dataclasses.replace(g, edofs=np.ascontiguousarray(g.edofs.reshape(ne, nb, 3).transpose(0, 2, 1).reshape(ne, m)),
                            _cache={})
    g._cache["component_major"] = True
    return g


def _check_layout(g: ElementGroup):
    if not g._cache.get("component_major"):
        raise ValueError("forms3d needs a component-major element group (forms3d.make_group3)")


def _dNW_cols(g: ElementGroup) -> np.ndarray:
    """(ne, nq·3, nb): W ∂_J N_a with rows (q, J) and columns a (the residual's right factor)."""
    def make():
        ne, nq, nb, d = g.dN.shape
        return np.ascontiguousarray((g.dN * g.W[:, :, None, None]).transpose(0, 1, 3, 2).reshape(ne, nq * d, nb))
    return _cached(g, "dNW_cols3", make)


def _dN_cols(g: ElementGroup) -> np.ndarray:
    """(ne, nq·3, nb): ∂_j N_b with rows (q, j) and columns b."""
    def make():
        ne, nq, nb, d = g.dN.shape
        return np.ascontiguousarray(g.dN.transpose(0, 1, 3, 2).reshape(ne, nq * d, nb))
    return _cached(g, "dN_cols3", make)


def _dNt(g: ElementGroup) -> np.ndarray:
    """(ne, nq, 3, nb): ∂_J N_a with the derivative index first (left-multiplied by F or F⁻ᵀ gives w, v)."""
    return _cached(g, "dNt3", lambda: np.ascontiguousarray(np.swapaxes(g.dN, -1, -2)))


#: cache the per-point products ∇N_a·∇N_b of a group up to this size (bytes); larger groups recompute them
GRADIENT_DOTS_CACHE_BYTES = 64 * 2 ** 20


def _gradient_dots(g: ElementGroup) -> np.ndarray:
    """(ne, nq, nb·nb): ∇N_a·∇N_b at each quadrature point (reference configuration)."""
    if "gradient_dots" in g._cache:
        return g._cache["gradient_dots"]
    ne, nq, nb, _ = g.dN.shape
    P = np.matmul(g.dN, _dNt(g)).reshape(ne, nq, nb * nb)
    if P.nbytes <= GRADIENT_DOTS_CACHE_BYTES:
        g._cache["gradient_dots"] = P
    return P


@dataclass
class Hooke3:
    """S = λ tr(E) g + 2G E + S0: λ, G scalars or (ne, nq); prestress S0 (ne, nq, 3, 3) or None."""

    lam: object
    G: object
    S0: np.ndarray | None = None


@dataclass
class NeoHooke3:
    lam: float
    G: float


@dataclass
class Kinematics3:
    F: np.ndarray
    E: np.ndarray
    detF: np.ndarray


def group_kinematics3(g: ElementGroup, u: np.ndarray) -> Kinematics3:
    """F, E, det F at the quadrature points of a component-major group (:func:`make_group3`)."""
    _check_layout(g)
    ue = u[g.edofs].reshape(g.n_elements, 3, -1)          # (ne, 3, nb): rows are components
    Hu = np.matmul(ue[:, None], g.dN)                     # Hu[e,q,i,J] = Σ_a ue[e,i,a] ∂_J N_a
    F = kin.deformation_gradient(Hu)
    return Kinematics3(F=F, E=kin.green_lagrange3(Hu), detF=kin.det3(F))


def second_piola3(law, k: Kinematics3):
    """S (ne, nq, 3, 3) of a law record at the quadrature points."""
    if isinstance(law, Hooke3):
        S = mae.svk_stress3(k.E, law.lam, law.G)
        return S if law.S0 is None else S + law.S0
    if isinstance(law, NeoHooke3):
        return mae.neohooke3(k.F, law.lam, law.G)[0]
    raise TypeError(f"unknown 3-D law {law!r}")


def _scalar_block(g: ElementGroup, A: np.ndarray) -> np.ndarray:
    """Σ_q ∇N_a·A_q ∇N_b (ne, nb, nb) for a per-point 3×3 matrix A (ne, nq, 3, 3) that includes the weights."""
    ne, nq, nb, d = g.dN.shape
    X = np.matmul(g.dN, A)                                  # (ne, nq, nb, 3): (A ∇N_a)ᵀ for symmetric A
    return np.matmul(X.transpose(0, 2, 1, 3).reshape(ne, nb, nq * d), _dN_cols(g))


def _rows(P: np.ndarray) -> np.ndarray:
    """(ne, nq, 3, 3) → (ne, 3, nq·3): rows i, columns (q, J)."""
    ne, nq = P.shape[:2]
    return P.transpose(0, 2, 1, 3).reshape(ne, 3, nq * 3)


def element_residual_tangent3(g: ElementGroup, k: Kinematics3, law, want_tangent: bool = True,
                              want_abs: bool = True):
    """((residual, |terms|) element vectors (ne, 3·nb), tangent matrices (ne, 3·nb, 3·nb) or None), in the
    component-major layout of :func:`make_group3` (row i·nb + a).

    |terms| = Σ_q W (|F||S|)_ij |∂_j N_a| bounds what the residual sums (its round-off floor is eps·|terms|;
    None unless ``want_abs``).

    The tangent K[(i,a),(k,b)] = α w_ai w_bk + β w_ak w_bi + δ_ik D_ab (+ the SVK term G b_ik ∇N_a·∇N_b) is
    built from one batched product M = Σ_q W w wᵀ of the (3·nb × nq) matrices w (two when α, β vary per
    point): the β term is M with the component indices of row and column exchanged, a transpose of whole
    (nb × nb) blocks; D and the b_ik term are added block by block (9 block additions, no element loop)."""
    _check_layout(g)
    ne, nq, nb, d = g.dN.shape
    m = 3 * nb
    if isinstance(law, NeoHooke3):
        S, Finv, a_nh = mae.neohooke3(k.F, law.lam, law.G)
    else:
        S = second_piola3(law, k)
    P = np.matmul(k.F, S)
    re = np.matmul(_rows(P), _dNW_cols(g)).reshape(ne, m)
    re_abs = None
    if want_abs:
        Pabs = np.matmul(np.abs(k.F), np.abs(S))
        cols_abs = _cached(g, "dNW_cols3_abs", lambda: np.abs(_dNW_cols(g)))
        re_abs = np.matmul(_rows(Pabs), cols_abs).reshape(ne, m)
    if not want_tangent:
        return (re, re_abs), None
    W = g.W
    if isinstance(law, NeoHooke3):
        F_left = np.swapaxes(Finv, -1, -2)                 # v_a = F⁻ᵀ ∇N_a
        alpha, beta = law.lam, a_nh
        A = W[..., None, None] * S + (beta * W)[..., None, None] * np.matmul(Finv, np.swapaxes(Finv, -1, -2))
    else:
        F_left = k.F                                        # w_a = F ∇N_a
        alpha, beta = law.lam, law.G
        A = W[..., None, None] * S
    w = np.matmul(F_left, _dNt(g)).reshape(ne, nq, m)     # w[e, q, (i, a)]
    wt = w.transpose(0, 2, 1)
    if np.ndim(alpha) == 0 and np.ndim(beta) == 0:          # uniform moduli (the SVK MAE): one product
        M = np.matmul(wt, w * W[..., None])
        ke = M * float(alpha)
        Mb, sb = M, float(beta)
    else:
        ke = np.matmul(wt, w * (np.broadcast_to(alpha, (ne, nq)) * W)[..., None])
        Mb, sb = np.matmul(wt, w * (np.broadcast_to(beta, (ne, nq)) * W)[..., None]), 1.0
    ke5 = ke.reshape(ne, 3, nb, 3, nb)
    ke5 += sb * Mb.reshape(ne, 3, nb, 3, nb).transpose(0, 3, 2, 1, 4)   # β w_ak w_bi: blocks (i,k) ← (k,i)
    if isinstance(law, NeoHooke3):
        Kd = _scalar_block(g, A)
        for i in range(3):
            ke5[:, i, :, i, :] += Kd
    else:  # SVK: the G b_ik ∇N_a·∇N_b part (b = F Fᵀ) on each block, the geometric part on the diagonal ones
        b = np.matmul(k.F, np.swapaxes(k.F, -1, -2))
        betaW = np.broadcast_to(law.G, (ne, nq)) * W
        coef = np.stack([betaW * b[..., i, j] for i, j in kin.SYM6], axis=1)          # (ne, 6, nq)
        Kb = np.matmul(coef, _gradient_dots(g)).reshape(ne, 6, nb, nb)
        Kg = _scalar_block(g, A)
        for c, (i, j) in enumerate(kin.SYM6):
            if i == j:
                ke5[:, i, :, i, :] += Kb[:, c] + Kg
            else:
                ke5[:, i, :, j, :] += Kb[:, c]
                ke5[:, j, :, i, :] += Kb[:, c]
    return (re, re_abs), ke
