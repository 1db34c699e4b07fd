"""Rotation-consistent displacement increments (2-D): the finite-rotation part a linearised increment lacks.

A linearised increment du (a Newton correction, or the Euler–Newton predictor) moves every point along
the tangent of its path. Where du is locally a rotation by ω, with L = ∇ₓdu = ∇_X du F⁻¹ = D + ω J
(D symmetric, J = [[0, −1], [1, 0]]), the straight move stretches the material by ≈ ½ω². In the thin NiTi
layer, whose membrane stiffness is ~12 (l/h_N)² ≈ 10⁵ × its bending stiffness, that spurious stretch is
an out-of-balance membrane force: it dominates the next residual and, through the geometric stiffness, makes
the next tangent too stiff in bending. Newton then alternates between bending corrections (each leaving a
new membrane strain) and membrane corrections: the 6–9 iterations of the cooling steps (issue 17).

:class:`RotationCorrector` completes du by the field c whose gradient best fits, in a least-squares sense
weighted by each group's shear modulus (the stiff layer is fitted first), the part of the co-rotated
deformation gradient the linear update misses:
    F + ∇_X(du + c) ≈ R(ω)(I + D) F,   so   ∇_X c ≈ (R(ω) − I − ωJ) F + (R(ω) − I) D F,
R(ω) = cos ω I + sin ω J. For a rigid rotation the fit is exact (tested); for a beam bent by an increment of
uniform curvature κ its leading term −½ω²F gives the second-order arc Δx = −κ²s³/6. c vanishes at the dofs
the constraints hold. Near convergence c = O(|du|²), so Newton keeps its quadratic rate; the true residual
still decides convergence. The fit is a weighted Poisson problem per displacement component with a constant
(reference-configuration) matrix, factorised once per constraint set: one correction costs a kinematics
pass, one vector assembly and one two-column back-substitution of a scalar problem (4.3 ms of CPU time at
10 050 dofs, against 29 ms for a Newton iteration; `python -m gripper_twin.bench.profile --clock cpu`).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import ElementGroup


def _scalar_matrix(groups: list[ElementGroup], weights, n_nodes: int) -> sp.csr_matrix:
    """Σ_groups weight · ∫ ∇N_a · ∇N_b dX over the scalar nodes (the weighted reference Laplacian)."""
    rows, cols, vals = [], [], []
    for g, wt in zip(groups, weights):
        sd = g.edofs[:, 0::2] // 2                                    # (ne, nb) scalar nodes
        ke = wt * np.einsum("eqaj,eqbj,eq->eab", g.dN, g.dN, g.W)
        nb = sd.shape[1]
        rows.append(np.repeat(sd, nb, axis=1).ravel())
        cols.append(np.tile(sd, (1, nb)).ravel())
        vals.append(ke.ravel())
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n_nodes, n_nodes))


def _gradients(g: ElementGroup, v: np.ndarray) -> np.ndarray:
    """∇_X v at the quadrature points, component-first [i, J, q, e] (contiguous)."""
    am = g.affine
    if am is None:
        ue = v[g.edofs].reshape(g.n_elements, -1, 2)                 # [e, a, i]
        return np.ascontiguousarray(np.einsum("eai,eqaj->ijqe", ue, g.dN))
    nq, ne = am.Wt.shape
    U = v[am.idx]                                                     # [i, a, e]
    U -= U[:, :1]
    Hh = np.matmul(am.Rg.T, U).reshape(2, 2, nq, ne)                 # [i, M, q, e]
    return Hh[:, 0, None] * am.T[0][None, :, None, :] + Hh[:, 1, None] * am.T[1][None, :, None, :]


def _divergence_vector(g: ElementGroup, P: np.ndarray, ndof: int) -> np.ndarray:
    """Σ_q W P_iJ ∂N_a/∂X_J assembled over the group's dofs; P component-first [i, J, q, e]."""
    am = g.affine
    if am is None:
        ne, nq = g.W.shape
        re = np.matmul(g.dNW_rows, P.transpose(3, 2, 1, 0).reshape(ne, nq * 2, 2))     # [e, a, i]
        return np.bincount(g.edofs.ravel(), weights=re.ravel(), minlength=ndof)
    nq, ne = am.Wt.shape
    Ph = P[:, 0, None] * am.T[None, :, 0, None, :] + P[:, 1, None] * am.T[None, :, 1, None, :]   # P Tᵀ [i, M]
    Ph *= am.Wt
    re = np.matmul(am.Rg, Ph.reshape(2, 2 * nq, ne))                 # [i, a, e]
    return np.bincount(am.idx.ravel(), weights=re.ravel(), minlength=ndof)


def rotation_defect(Fu: np.ndarray, Hd: np.ndarray) -> np.ndarray:
    """(R(ω) − I − ωJ) F + (R(ω) − I) D F from F = I + ∇_X u and Hd = ∇_X du (component-first [i, J, ...])."""
    F00, F01, F10, F11 = Fu[0, 0], Fu[0, 1], Fu[1, 0], Fu[1, 1]
    det = F00 * F11 - F01 * F10
    L00 = (Hd[0, 0] * F11 - Hd[0, 1] * F10) / det                   # L = Hd F⁻¹
    L01 = (Hd[0, 1] * F00 - Hd[0, 0] * F01) / det
    L10 = (Hd[1, 0] * F11 - Hd[1, 1] * F10) / det
    L11 = (Hd[1, 1] * F00 - Hd[1, 0] * F01) / det
    w = 0.5 * (L10 - L01)
    d01 = 0.5 * (L10 + L01)
    a = np.cos(w) - 1.0
    sn = np.sin(w)
    b = sn - w
    # D F (D = [[L00, d01], [d01, L11]])
    DF0 = np.stack([L00 * F00 + d01 * F10, L00 * F01 + d01 * F11])   # row 0 of D F, [J, ...]
    DF1 = np.stack([d01 * F00 + L11 * F10, d01 * F01 + L11 * F11])
    T = np.empty_like(Hd)
    T[0] = a * Fu[0] - b * Fu[1] + a * DF0 - sn * DF1                 # rows of (aI + bJ) F + (aI + sin ω J) D F
    T[1] = b * Fu[0] + a * Fu[1] + sn * DF0 + a * DF1
    return T


class RotationCorrector:
    """c(u, du): the finite-rotation completion of the increment du at u (module doc), zero at ``fixed``.

    ``groups``: the 2-D element groups (interleaved dofs); ``fixed``: bool mask over the dofs;
    ``weights``: one per group (the shear moduli, dimensionless), default 1."""

    def __init__(self, groups: list[ElementGroup], fixed: np.ndarray, weights=None):
        self.groups = list(groups)
        self.ndof = fixed.size
        self.weights = [1.0] * len(self.groups) if weights is None else [float(w) for w in weights]
        A = _scalar_matrix(self.groups, self.weights, self.ndof // 2)
        free = [np.flatnonzero(~fixed[i::2]) for i in range(2)]
        self._same = np.array_equal(free[0], free[1])
        self._free = free
        self._lu = [spla.splu(A[f][:, f].tocsc(), permc_spec="MMD_AT_PLUS_A") for f in (free[:1] if self._same else free)]

    def correction(self, u: np.ndarray, du: np.ndarray) -> np.ndarray:
        """The completion c (full dof vector) of the increment ``du`` (full vector) at ``u``."""
        rhs = np.zeros(self.ndof)
        for g, wt in zip(self.groups, self.weights):
            Fu = _gradients(g, u)
            Fu[0, 0] += 1.0
            Fu[1, 1] += 1.0
            T = rotation_defect(Fu, _gradients(g, du))
            rhs += wt * _divergence_vector(g, T, self.ndof)
        c = np.zeros(self.ndof)
        if self._same:
            f = self._free[0]
            x = self._lu[0].solve(np.stack([rhs[0::2][f], rhs[1::2][f]], axis=1))
            c[2 * f] = x[:, 0]
            c[2 * f + 1] = x[:, 1]
        else:
            for i in range(2):
                f = self._free[i]
                c[2 * f + i] = self._lu[i].solve(rhs[i::2][f])
        return c
