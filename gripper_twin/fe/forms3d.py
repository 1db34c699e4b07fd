"""3-D element residuals and consistent tangents of the variational equation (7)/(8), batched over elements.

Internal virtual work ∫ S : δE dV (total Lagrangian) with δE = sym(Fᵀ ∇δu). For dof (a, i) of shape function N_a
the element residual is f_ai = Σ_q W (F S)_ij ∂_j N_a (first Piola stress on the reference gradients), and the
tangent K[(a,i),(b,k)] = Σ_q W [material + geometric] is contracted without B matrices:

* St Venant–Kirchhoff / NiTi Hooke (S = λ tr E g + 2G E + S0), with w_a = F ∇N_a and b = F Fᵀ:
  λ w_ai w_bk + G (w_ak w_bi + b_ik ∇N_a·∇N_b) + δ_ik ∇N_a·S ∇N_b;
* neo-Hooke (:func:`.mae.neohooke3`), with v_a = F⁻ᵀ ∇N_a and a = G − λ ln J:
  λ v_ai v_bk + a v_ak v_bi + δ_ik ∇N_a·(S + a C⁻¹) ∇N_b.

The magnetic options ``linear`` and ``zhao`` are dead loads (constant vectors, :func:`.forms.dead_gradient_vectors`).
Elements and dofs: any scikit-fem 3-D element; dofs interleaved (node a, component i) ↦ 3a + i.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from . import kinematics as kin
from . import mae
from .assembly import ElementGroup


def _cached(g: ElementGroup, name: str, make):
    if name not in g._cache:
        g._cache[name] = make()
    return g._cache[name]


def _dNW_rows(g: ElementGroup) -> np.ndarray:
    """(ne, nb, nq·3): W ∂_j N_a with rows a and columns (q, j)."""
    def make():
        ne, nq, nb, d = g.dN.shape
        return np.ascontiguousarray((g.dN * g.W[:, :, None, None]).transpose(0, 2, 1, 3).reshape(ne, nb, nq * d))
    return _cached(g, "dNW_rows3", make)


def _dN_cols(g: ElementGroup) -> np.ndarray:
    """(ne, nq·3, nb): ∂_j N_b with rows (q, j) and columns b."""
    def make():
        ne, nq, nb, d = g.dN.shape
        return np.ascontiguousarray(g.dN.transpose(0, 1, 3, 2).reshape(ne, nq * d, nb))
    return _cached(g, "dN_cols3", make)


#: cache the per-point products ∇N_a·∇N_b of a group up to this size (bytes); larger groups recompute them
GRADIENT_DOTS_CACHE_BYTES = 64 * 2 ** 20


def _gradient_dots(g: ElementGroup) -> np.ndarray:
    """(ne, nq, nb·nb): ∇N_a·∇N_b at each quadrature point (reference configuration)."""
    if "gradient_dots" in g._cache:
        return g._cache["gradient_dots"]
    ne, nq, nb, _ = g.dN.shape
    dNt = _cached(g, "dNt3", lambda: np.ascontiguousarray(np.swapaxes(g.dN, -1, -2)))
    P = np.matmul(g.dN, dNt).reshape(ne, nq, nb * nb)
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
    ue = u[g.edofs].reshape(g.n_elements, -1, 3)
    Hu = kin.displacement_gradient(ue, g.dN)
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


def _swap_ik(M: np.ndarray, nb: int) -> np.ndarray:
    """M[(a,k),(b,i)] rearranged to rows (a,i), columns (b,k)."""
    ne = M.shape[0]
    return M.reshape(ne, nb, 3, nb, 3).transpose(0, 1, 4, 3, 2).reshape(ne, 3 * nb, 3 * nb)


def _scalar_block(g: ElementGroup, A: np.ndarray) -> np.ndarray:
    """Σ_q ∇N_a·A_q ∇N_b (ne, nb, nb) for a per-point 3×3 matrix A (ne, nq, 3, 3) that includes the weights."""
    ne, nq, nb, d = g.dN.shape
    X = np.matmul(g.dN, A)                                  # (ne, nq, nb, 3): (A ∇N_a)ᵀ for symmetric A
    return np.matmul(X.transpose(0, 2, 1, 3).reshape(ne, nb, nq * d), _dN_cols(g))


def element_residual_tangent3(g: ElementGroup, k: Kinematics3, law, want_tangent: bool = True,
                              want_abs: bool = True):
    """((residual, |terms|) element vectors (ne, 3·nb), tangent matrices (ne, 3·nb, 3·nb) or None).

    |terms| = Σ_q W (|F||S|)_ij |∂_j N_a| bounds what the residual sums (its round-off floor is eps·|terms|;
    None unless ``want_abs``)."""
    ne, nq, nb, d = g.dN.shape
    m = 3 * nb
    if isinstance(law, NeoHooke3):
        S, Finv, a_nh = mae.neohooke3(k.F, law.lam, law.G)
    else:
        S = second_piola3(law, k)
    P = np.matmul(k.F, S)
    re = np.matmul(_dNW_rows(g), np.swapaxes(P, -1, -2).reshape(ne, nq * 3, 3)).reshape(ne, m)
    re_abs = None
    if want_abs:
        Pabs = np.matmul(np.abs(k.F), np.abs(S))
        rows_abs = _cached(g, "dNW_rows3_abs", lambda: np.abs(_dNW_rows(g)))
        re_abs = np.matmul(rows_abs, np.swapaxes(Pabs, -1, -2).reshape(ne, nq * 3, 3)).reshape(ne, m)
    if not want_tangent:
        return (re, re_abs), None
    W = g.W
    if isinstance(law, NeoHooke3):
        w = np.matmul(g.dN, Finv).reshape(ne, nq, m)        # v_a = F⁻ᵀ ∇N_a
        alphaW = law.lam * W
        betaW = a_nh * W
        Ci = np.matmul(Finv, np.swapaxes(Finv, -1, -2))
        A = W[..., None, None] * S + betaW[..., None, None] * Ci
    else:
        w = np.matmul(g.dN, np.swapaxes(k.F, -1, -2)).reshape(ne, nq, m)   # w_a = F ∇N_a
        alphaW = np.broadcast_to(law.lam, (ne, nq)) * W
        betaW = np.broadcast_to(law.G, (ne, nq)) * W
        A = W[..., None, None] * S
    wt = np.ascontiguousarray(w.transpose(0, 2, 1))
    if isinstance(law, Hooke3) and np.ndim(law.lam) == 0 and np.ndim(law.G) == 0:
        # uniform λ, G (the MAE): one product serves both terms
        Mw = np.matmul(wt, w * W[..., None])
        ke = float(law.lam) * Mw
        ke += float(law.G) * _swap_ik(Mw, nb)
    else:
        ke = np.matmul(wt, w * alphaW[..., None])
        ke += _swap_ik(np.matmul(wt, w * betaW[..., None]), nb)
    ke5 = ke.reshape(ne, nb, 3, nb, 3)
    if isinstance(law, NeoHooke3):
        Kd = _scalar_block(g, A)
        for i in range(3):
            ke5[:, :, i, :, i] += Kd
    else:  # SVK: the G b_ik ∇N_a·∇N_b part (b = F Fᵀ) on each block, the geometric part on the diagonal ones
        b = np.matmul(k.F, np.swapaxes(k.F, -1, -2))
        coef = np.stack([betaW * b[..., i, j] for i, j in kin.SYM6], axis=1)          # (ne, 6, nq)
        P = _gradient_dots(g)
        Kb = np.matmul(coef, P).reshape(ne, 6, nb, nb)
        Kg = _scalar_block(g, A)
        for c, (i, j) in enumerate(kin.SYM6):
            if i == j:
                ke5[:, :, i, :, i] += Kb[:, c] + Kg
            else:
                ke5[:, :, i, :, j] += Kb[:, c]
                ke5[:, :, j, :, i] += Kb[:, c]
    return (re, re_abs), ke
