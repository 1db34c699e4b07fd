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
        return polar_rotation(Fn)


def _inverse_transpose(X: np.ndarray):
    """(X⁻ᵀ, det X) of 3 × 3 matrices (..., 3, 3) by cofactors: the columns of cof X are cross products of X's."""
    x = [[X[..., i, j] for j in range(3)] for i in range(3)]
    cof = np.empty_like(X)
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            cof[..., i, j] = x[i1][j1] * x[i2][j2] - x[i1][j2] * x[i2][j1]
    det = x[0][0] * cof[..., 0, 0] + x[0][1] * cof[..., 0, 1] + x[0][2] * cof[..., 0, 2]
    return cof / det[..., None, None], det


def polar_rotation(F: np.ndarray, tol: float = 1e-13, max_iter: int = 30) -> np.ndarray:
    """The orthogonal factor R of F = R U (..., 3, 3), det F > 0, by the scaled Newton iteration
    X ← ½ (γ X + X⁻ᵀ/γ), γ = (‖X⁻¹‖_F/‖X‖_F)^½ (Higham, *Functions of Matrices*, SIAM 2008, § 8.6;
    quadratic convergence; 5–8 iterations). A matrix with det F ≤ 0 gets R = I (no proper rotation near it;
    a preconditioner's choice)."""
    X = np.array(F, dtype=float, copy=True)
    bad = _inverse_transpose(X)[1] <= 0.0
    X[bad] = np.eye(3)
    for _ in range(max_iter):
        Y, _ = _inverse_transpose(X)
        g = np.sqrt(np.sqrt(np.sum(Y * Y, axis=(-2, -1)) / np.sum(X * X, axis=(-2, -1))))[..., None, None]
        Xn = 0.5 * (g * X + Y / g)
        done = float(np.abs(Xn - X).max()) <= tol
        X = Xn
        if done:
            break
    return X


def rotate(R: np.ndarray, v: np.ndarray, free: np.ndarray, transpose: bool = False) -> np.ndarray:
    """Apply blockdiag(R_a) (or its transpose) to a vector ``v`` on the ``free`` dofs (the fixed ones are 0)."""
    full = np.zeros(3 * R.shape[0])
    full[free] = v
    x = full.reshape(-1, 3)
    y = np.einsum("aji,aj->ai", R, x) if transpose else np.einsum("aij,aj->ai", R, x)
    return y.reshape(-1)[free]
