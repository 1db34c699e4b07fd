"""Total-Lagrangian plane-strain kinematics at quadrature points (pure array functions).

Arrays: dN (ne, nq, nb, 2) reference gradients of the scalar shape functions; displacement gradient
Hu (ne, nq, 2, 2) with Hu[i, j] = ∂u_i/∂X_j; F = I + Hu; Green–Lagrange E = ½(FᵀF − I).
Voigt order for strain-like quantities: [E11, E22, 2·E12]; for stress-like: [S11, S22, S12].
Element dofs are interleaved: (node a, component i) ↦ 2a + i.
"""
from __future__ import annotations

import numpy as np


def displacement_gradient(ue, dN):
    """Hu[e,q,i,j] = Σ_a ue[e,a,i]·dN[e,q,a,j] (batched 2×nb @ nb×2 products)."""
    return np.matmul(ue.transpose(0, 2, 1)[:, None, :, :], dN)


def deformation_gradient(Hu):
    F = Hu.copy()
    F[..., 0, 0] += 1.0
    F[..., 1, 1] += 1.0
    return F


def green_lagrange(Hu):
    """E = ½(Hu + Huᵀ + HuᵀHu), 2×2 in-plane (E_zz = 0 in plane strain).

    Computed from the displacement gradient, not as ½(FᵀF − I): the latter loses ~1e-16 absolute in E,
    which times the NiTi modulus (~1e5) is a residual floor far above Newton's tolerance.
    """
    return 0.5 * (Hu + np.swapaxes(Hu, -1, -2) + np.matmul(np.swapaxes(Hu, -1, -2), Hu))


def det2(F):
    return F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]


def to4(E):
    """2×2 in-plane tensor → 4 components [xx, yy, zz = 0, xy]."""
    z = np.zeros(E.shape[:-2])
    return np.stack([E[..., 0, 0], E[..., 1, 1], z, E[..., 0, 1]], axis=-1)


def strain_matrix(F, dN):
    """B (ne, nq, 3, 2·nb): δE_voigt = B·δu_e for the Green–Lagrange strain."""
    ne, nq, nb, _ = dN.shape
    N0 = dN[..., :, 0, None]                 # (ne, nq, nb, 1)
    N1 = dN[..., :, 1, None]
    F0 = F[..., None, :, 0]                  # (ne, nq, 1, 2): F_i0
    F1 = F[..., None, :, 1]
    B = np.stack([N0 * F0, N1 * F1, N1 * F0 + N0 * F1], axis=2)
    return B.reshape(ne, nq, 3, 2 * nb)


def rotation_gradients(dN):
    """(Ga, Gb), each (ne, nq, 2·nb): derivatives of a = F21 − F12 and b = F11 + F22 w.r.t. element dofs."""
    ne, nq, nb, _ = dN.shape
    Ga = np.empty((ne, nq, nb, 2))
    Gb = np.empty((ne, nq, nb, 2))
    Ga[..., 0] = -dN[..., 1]
    Ga[..., 1] = dN[..., 0]
    Gb[..., 0] = dN[..., 0]
    Gb[..., 1] = dN[..., 1]
    return Ga.reshape(ne, nq, 2 * nb), Gb.reshape(ne, nq, 2 * nb)


def principal_stretch_min(F):
    """Smallest in-plane principal stretch sqrt(min eig(FᵀF))."""
    C = np.einsum("...ki,...kj->...ij", F, F)
    tr = C[..., 0, 0] + C[..., 1, 1]
    det = C[..., 0, 0] * C[..., 1, 1] - C[..., 0, 1] ** 2
    disc = np.sqrt(np.maximum(0.25 * tr * tr - det, 0.0))
    return np.sqrt(np.maximum(0.5 * tr - disc, 0.0))
