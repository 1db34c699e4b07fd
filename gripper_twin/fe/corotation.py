"""Nodal rotations of a deformed 3-D finger, for the co-rotated preconditioner of :mod:`.krylov`.

Under a rigid rotation Q of a body the first elasticity tensor of every law of :mod:`.forms3d` rotates as
A_iJkL(Q F) = Q_ii' Q_kk' A_i'Jk'L(F), so each element tangent becomes Q K_e Qᵀ (Q acting on the three
components of every node). The stiff NiTi layer of the bending finger rotates by tens of degrees between load
steps, and the rotation of its stiffness is what makes a lagged tangent K₀ a poor preconditioner of K (the
NiTi is 10⁴–10⁵ times stiffer than the MAE). With R_a the rotation of node a at the state of K and R⁰_a at
that of K₀, the co-rotated preconditioner is M⁻¹ = D K₀⁻¹ Dᵀ, D = blockdiag(R_a R⁰_aᵀ): symmetric positive
definite whenever K₀ is (a congruence), so conjugate gradients and the inertia argument of :mod:`.krylov` hold.

R_a: the orthogonal factor of the polar decomposition F = R U of the nodal mean of the element-mean
deformation gradients (NiTi elements weighted ``niti_weight`` times the MAE ones, so that the nodes of the
interface follow the stiff layer). A preconditioner only: any orthogonal D gives the same solution.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp


class NodalRotations:
    """Nodal rotations R_a (n_nodes, 3, 3) from the element-mean deformation gradients of element groups.

    groups: component-major 3-D element groups (:func:`.forms3d.make_group3`); weights: one per group;
    n_nodes: the number of (scalar) nodes, dofs 3a + i."""

    def __init__(self, groups, weights, n_nodes: int):
        rows, cols, vals = [], [], []
        off = 0
        for g, w in zip(groups, weights):
            nb = g.edofs.shape[1] // 3
            nodes = g.edofs[:, :nb] // 3                   # component 0 of each node: dof 3a
            rows.append(nodes.ravel())
            cols.append(np.repeat(np.arange(g.n_elements) + off, nb))
            vals.append(np.full(nodes.size, float(w)))
            off += g.n_elements
        A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_nodes, off))
        cnt = np.asarray(A.sum(axis=1)).ravel()
        cnt[cnt == 0.0] = 1.0
        self.average = sp.diags(1.0 / cnt) @ A              # nodes × elements: the weighted nodal mean
        self.n_nodes = n_nodes

    def rotations(self, element_mean_F: list[np.ndarray]) -> np.ndarray:
        """R_a (n_nodes, 3, 3) from the groups' element-mean F (each (ne, 3, 3), in the order of the groups)."""
        Fe = np.concatenate([F.reshape(-1, 9) for F in element_mean_F])
        Fn = (self.average @ Fe).reshape(-1, 3, 3)
        Fn[np.all(Fn == 0.0, axis=(1, 2))] = np.eye(3)     # nodes of no element (none on a finger mesh)
        U, _, Vt = np.linalg.svd(Fn)
        R = U @ Vt
        neg = np.linalg.det(R) < 0.0                         # (an inverted mean: keep a proper rotation)
        if np.any(neg):
            U[neg, :, -1] *= -1.0
            R[neg] = U[neg] @ Vt[neg]
        return R


def rotate(R: np.ndarray, v: np.ndarray, free: np.ndarray, transpose: bool = False) -> np.ndarray:
    """Apply blockdiag(R_a) (or its transpose) to a vector ``v`` on the ``free`` dofs (the fixed ones are 0)."""
    full = np.zeros(3 * R.shape[0])
    full[free] = v
    x = full.reshape(-1, 3)
    y = np.einsum("aji,aj->ai", R, x) if transpose else np.einsum("aij,aj->ai", R, x)
    return y.reshape(-1)[free]
