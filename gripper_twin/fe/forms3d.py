"""3-D element residuals and consistent tangents of the variational equation (7)/(8), batched over elements.

Internal virtual work ∫ S : δE dV (total Lagrangian) with δE = sym(Fᵀ ∇δu). For dof (a, i) of shape function N_a
the element residual is f_ai = Σ_q W (F S)_ij ∂_j N_a (first Piola stress on the reference gradients), and the
tangent K[(a,i),(b,k)] = Σ_q W ∂_J N_a A_iJkL ∂_L N_b with the first elasticity tensor A = ∂P/∂F (no B matrices):

* St Venant–Kirchhoff / NiTi Hooke (S = λ tr E g + 2G E + S0), b = F Fᵀ:
  A_iJkL = λ F_iJ F_kL + G (F_iL F_kJ + b_ik δ_JL) + δ_ik S_JL;
* neo-Hooke (:func:`.mae.neohooke3`), with a = G − λ ln J:
  A_iJkL = λ F⁻¹_Ji F⁻¹_Lk + a F⁻¹_Li F⁻¹_Jk + δ_ik (S + a C⁻¹)_JL.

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


def _dNW_cols_abs(g: ElementGroup) -> np.ndarray:
    """|W ∂_J N_a| (:func:`_dNW_cols`): the right factor of the residual's |terms|."""
    return _cached(g, "dNW_cols3_abs", lambda: np.abs(_dNW_cols(g)))


def _dNt(g: ElementGroup) -> np.ndarray:
    """(ne, nq, 3, nb): ∂_J N_a with the derivative index first (left-multiplied by F or F⁻ᵀ gives w, v)."""
    return _cached(g, "dNt3", lambda: np.ascontiguousarray(np.swapaxes(g.dN, -1, -2)))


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


def _rows(P: np.ndarray) -> np.ndarray:
    """(ne, nq, 3, 3) → (ne, 3, nq·3): rows i, columns (q, J)."""
    ne, nq = P.shape[:2]
    return P.transpose(0, 2, 1, 3).reshape(ne, 3, nq * 3)


def _dN_rows(g: ElementGroup) -> np.ndarray:
    """(ne, 1, nb, nq·3): ∂_J N_a with rows a and columns (q, J) (the tangent's left factor, general elements)."""
    def make():
        ne, nq, nb, d = g.dN.shape
        return np.ascontiguousarray(g.dN.transpose(0, 2, 1, 3).reshape(ne, nb, nq * d))[:, None]
    return _cached(g, "dN_rows3", make)


@dataclass(frozen=True)
class BoxMap:
    """Shape-function gradients of axis-aligned box elements: ∂_J N_a(e, q) = R[q, a, J] s[e, J], one reference
    array R (nq, nb, 3) (element 0's gradients) and a scale per element and axis s (ne, 3) (the element's
    reference length / its length along J: its Jacobian is a constant diagonal)."""

    R: np.ndarray
    s: np.ndarray


def box_map(g: ElementGroup, rtol: float = 1e-12) -> BoxMap | None:
    """The group's :class:`BoxMap`, or None when its gradients are not those of axis-aligned boxes (cached)."""
    def make():
        if g.n_elements == 0 or g.dN.shape[-1] != 3:
            return None
        R = g.dN[0]
        RR = np.sum(R * R, axis=(0, 1))
        if np.any(RR == 0.0):
            return None
        s = np.einsum("eqaJ,qaJ->eJ", g.dN, R) / RR            # least-squares scale per element and axis
        if not np.allclose(g.dN, R[None] * s[:, None, None, :], rtol=0.0, atol=rtol * np.abs(g.dN).max()):
            return None
        return BoxMap(np.ascontiguousarray(R), s)
    return _cached(g, "box_map", make)


def _first_elasticity(X, W, Sg, alpha, beta, gamma=None, b=None, s2=None):
    """A[q, J, L, i, k, e] = W (δ_ik Sg_JL + α X_iJ X_kL + β X_iL X_kJ + γ b_ik δ_JL s2_J): W ∂P_iJ/∂F_kL of the
    module doc's laws, with the element index innermost (every product below runs over all elements at once).

    X (ne, nq, 3, 3): F (SVK) or F⁻ᵀ (neo-Hooke), for box elements with column J scaled by s_J; Sg (ne, nq, 3, 3)
    the stress of the geometric term (scaled by s_J s_L for boxes); W (ne, nq) the quadrature weights; α, β, γ
    scalars or (ne, nq); b (ne, nq, 3, 3) = F Fᵀ (SVK); s2 (ne, 3): s_J² for boxes (None: 1)."""
    ne, nq = X.shape[:2]
    Xt = np.ascontiguousarray(X.transpose(1, 3, 2, 0))              # (q, J, i, e)
    Wt = W.T                                                          # (q, e)

    def per_point(c):                                                 # W c as (q, e)
        return Wt * (c if np.ndim(c) == 0 else np.asarray(c).T)

    A = np.empty((nq, 3, 3, 3, 3, ne))
    aX = Xt * per_point(alpha)[:, None, None, :]
    np.multiply(aX[:, :, None, :, None, :], Xt[:, None, :, None, :, :], out=A)          # α X_iJ X_kL
    bX = aX if beta is alpha else Xt * per_point(beta)[:, None, None, :]
    A += bX[:, None, :, :, None, :] * Xt[:, :, None, None, :, :]                          # β X_iL X_kJ
    if gamma is not None:
        gb = np.ascontiguousarray(b.transpose(1, 2, 3, 0)) * per_point(gamma)[:, None, None, :]   # (q, i, k, e)
        for J in range(3):
            A[:, J, J] += gb if s2 is None else gb * s2[:, J]
    SgW = np.ascontiguousarray(Sg.transpose(1, 2, 3, 0)) * Wt[:, None, None, :]             # (q, J, L, e)
    for i in range(3):
        A[:, :, :, i, i, :] += SgW
    return A


def _tangent(g: ElementGroup, k: Kinematics3, law, S, nh, scale: float):
    """Element tangents, logical shape (ne, 3, nb, 3, nb) (row (i, a), column (k, b)); a permuted view of a
    contiguous array for box elements (element_residual_tangent3)."""
    ne, nq, nb, _ = g.dN.shape
    box = box_map(g)
    W = g.W * scale
    if nh is not None:
        Finv, a_nh = nh
        X = np.swapaxes(Finv, -1, -2)
        Sg = S + np.asarray(a_nh)[..., None, None] * np.matmul(Finv, X)
        args = (law.lam, a_nh)
    else:
        X, Sg = k.F, S
        args = (law.lam, law.G, law.G, np.matmul(k.F, np.swapaxes(k.F, -1, -2)))
    if box is None:
        A = _first_elasticity(X, W, Sg, *args)
        A = A.transpose(5, 3, 0, 1, 4, 2).reshape(ne, 3, nq, 9, 3)                  # (e, i, q, (J, k), L)
        Y = np.matmul(A, _dNt(g)[:, None])                                             # (e, i, q, (J, k), b)
        return np.matmul(_dN_rows(g), Y.reshape(ne, 3, nq * 3, 3 * nb)).reshape(ne, 3, nb, 3, nb)
    s = box.s
    X = X * s[:, None, None, :]
    Sg = Sg * s[:, None, :, None] * s[:, None, None, :]
    A = _first_elasticity(X, W, Sg, *args, s2=None if nh is not None else s * s)
    Y = np.matmul(box.R[:, None], A.reshape(nq, 3, 3, 9 * ne))                      # (q, J, b, (i, k, e))
    Rt = _cached(g, "box_Rt", lambda: np.ascontiguousarray(box.R.transpose(1, 0, 2).reshape(nb, nq * 3)))
    K = Rt @ Y.reshape(nq * 3, nb * 9 * ne)                                           # (a, (b, i, k, e))
    return K.reshape(nb, nb, 3, 3, ne).transpose(4, 2, 0, 3, 1)


def element_residual_tangent3(g: ElementGroup, k: Kinematics3, law, want_tangent: bool = True,
                              want_abs: bool = True, scale: float = 1.0):
    """((residual, |terms|) element vectors (ne, 3·nb), tangent matrices or None), all times ``scale``, in
    the component-major layout of :func:`make_group3` (row i·nb + a). The tangents have the logical shape
    (ne, 3, nb, 3, nb) (``reshape(ne, 3·nb, 3·nb)`` gives the matrices; for box elements they are a permuted
    view of a contiguous array, which :class:`.assembly.ReducedScatter` reads without a copy).

    |terms| = Σ_q W (|F||S|)_ij |∂_j N_a| bounds what the residual sums (its round-off floor is eps·|terms|;
    None unless ``want_abs``).

    The tangent K[(i,a),(k,b)] = Σ_q W ∂_J N_a A_iJkL ∂_L N_b with the first elasticity tensor A = ∂P/∂F of
    the module doc's terms (:func:`_first_elasticity`, 81 numbers per point) is two products: Y = A ∇N (the
    contraction over L) and K = ∇Nᵀ Y over (q, J), which writes each element matrix once (no block additions
    or transposed copies). For axis-aligned box elements (:func:`box_map`: the structured finger mesh) ∇N is
    one reference array scaled per element, so the scales go into A and both products are over all elements
    at once: Y per (q, J) a (nb × 3)·(3 × 9 ne) product, K one (nb × 3 nq)·(3 nq × 9 nb ne) matrix product."""
    _check_layout(g)
    ne, nq, nb, d = g.dN.shape
    m = 3 * nb
    if isinstance(law, NeoHooke3):
        S, Finv, a_nh = mae.neohooke3(k.F, law.lam, law.G)
    else:
        S = second_piola3(law, k)
    P = np.matmul(k.F, S)
    re = np.matmul(_rows(P), _dNW_cols(g)).reshape(ne, m) * scale
    re_abs = None
    if want_abs:
        Pabs = np.matmul(np.abs(k.F), np.abs(S))
        cols_abs = _dNW_cols_abs(g)
        re_abs = np.matmul(_rows(Pabs), cols_abs).reshape(ne, m) * abs(scale)
    if not want_tangent:
        return (re, re_abs), None
    return (re, re_abs), _tangent(g, k, law, S, (Finv, a_nh) if isinstance(law, NeoHooke3) else None, scale)
