"""Total-Lagrangian kinematics at quadrature points, plane strain (d = 2) and 3-D (d = 3), pure array functions.

Arrays: dN (ne, nq, nb, d) reference gradients of the scalar shape functions; displacement gradient
Hu (ne, nq, d, d) with Hu[i, j] = ∂u_i/∂X_j; F = I + Hu; Green–Lagrange E = ½(FᵀF − I).
Plane-strain Voigt order for strain-like quantities: [E11, E22, 2·E12]; for stress-like: [S11, S22, S12].
Symmetric 3×3 tensors as components: [xx, yy, zz, xy, yz, xz] (:func:`to6`), the layout of :mod:`.niti`.
Element dofs are interleaved: (node a, component i) ↦ d·a + i.
"""
from __future__ import annotations

import numpy as np


def displacement_gradient(ue, dN):
    """Hu[e,q,i,j] = Σ_a ue[e,a,i]·dN[e,q,a,j] (batched d×nb @ nb×d products)."""
    return np.matmul(ue.transpose(0, 2, 1)[:, None, :, :], dN)


def deformation_gradient(Hu):
    """F = I + Hu (any dimension d)."""
    F = Hu.copy()
    for i in range(Hu.shape[-1]):
        F[..., i, i] += 1.0
    return F


def green_lagrange(Hu):
    """E = ½(Hu + Huᵀ + HuᵀHu), 2×2 in-plane (E_zz = 0 in plane strain), written out per component.

    Computed from the displacement gradient, not as ½(FᵀF − I): the latter loses ~1e-16 absolute in E,
    which times the NiTi modulus (~1e5) is a residual floor far above Newton's tolerance.
    """
    h00, h01, h10, h11 = Hu[..., 0, 0], Hu[..., 0, 1], Hu[..., 1, 0], Hu[..., 1, 1]
    E = np.empty_like(Hu)
    E[..., 0, 0] = h00 + 0.5 * (h00 * h00 + h10 * h10)
    E[..., 1, 1] = h11 + 0.5 * (h01 * h01 + h11 * h11)
    E[..., 0, 1] = E[..., 1, 0] = 0.5 * (h01 + h10 + h00 * h01 + h10 * h11)
    return E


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
    B = np.empty((ne, nq, 3, nb, 2))
    np.multiply(N0, F0, out=B[:, :, 0])
    np.multiply(N1, F1, out=B[:, :, 1])
    np.multiply(N1, F0, out=B[:, :, 2])
    B[:, :, 2] += N0 * F1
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
    """Smallest in-plane principal stretch sqrt(min eig(FᵀF)) (written out per component)."""
    f00, f01, f10, f11 = F[..., 0, 0], F[..., 0, 1], F[..., 1, 0], F[..., 1, 1]
    c00 = f00 * f00 + f10 * f10
    c11 = f01 * f01 + f11 * f11
    c01 = f00 * f01 + f10 * f11
    half_tr = 0.5 * (c00 + c11)
    disc = np.sqrt(np.maximum(0.25 * (c00 - c11) ** 2 + c01 * c01, 0.0))
    return np.sqrt(np.maximum(half_tr - disc, 0.0))


# ----------------------------------------------------------------------------------------- 3-D

def green_lagrange3(Hu):
    """E = ½(Hu + Huᵀ + HuᵀHu) (3×3), from the displacement gradient (see :func:`green_lagrange` on round-off)."""
    return 0.5 * (Hu + np.swapaxes(Hu, -1, -2) + np.matmul(np.swapaxes(Hu, -1, -2), Hu))


def det3(F):
    return (F[..., 0, 0] * (F[..., 1, 1] * F[..., 2, 2] - F[..., 1, 2] * F[..., 2, 1])
            - F[..., 0, 1] * (F[..., 1, 0] * F[..., 2, 2] - F[..., 1, 2] * F[..., 2, 0])
            + F[..., 0, 2] * (F[..., 1, 0] * F[..., 2, 1] - F[..., 1, 1] * F[..., 2, 0]))


#: (row, column) of the components [xx, yy, zz, xy, yz, xz]
SYM6 = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))


def to6(E):
    """Symmetric 3×3 tensor → 6 components [xx, yy, zz, xy, yz, xz] (tensor shears, not engineering)."""
    return np.stack([E[..., i, j] for i, j in SYM6], axis=-1)


def from6(v):
    """6 components [xx, yy, zz, xy, yz, xz] → symmetric 3×3 tensor."""
    T = np.empty(v.shape[:-1] + (3, 3))
    for c, (i, j) in enumerate(SYM6):
        T[..., i, j] = T[..., j, i] = v[..., c]
    return T


def principal_stretch_min3(F):
    """Smallest principal stretch sqrt(min eig(FᵀF)) of a 3-D deformation gradient."""
    C = np.matmul(np.swapaxes(F, -1, -2), F)
    return np.sqrt(np.maximum(sym3_min_eigenvalue(C), 0.0))


def sym3_min_eigenvalue(C):
    """Smallest eigenvalue of symmetric 3×3 matrices in closed form (the trigonometric solution of the
    characteristic cubic; Smith 1961), vectorised: ~10× cheaper than ``eigvalsh`` on small batches. Accurate to
    ~1e-8 relative near a repeated eigenvalue (arccos at ±1), to round-off otherwise: enough for a diagnostic."""
    q = (C[..., 0, 0] + C[..., 1, 1] + C[..., 2, 2]) / 3.0
    p1 = C[..., 0, 1] ** 2 + C[..., 0, 2] ** 2 + C[..., 1, 2] ** 2
    d0, d1, d2 = C[..., 0, 0] - q, C[..., 1, 1] - q, C[..., 2, 2] - q
    p = np.sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2.0 * p1) / 6.0)
    ps = np.where(p > 0.0, p, 1.0)
    b00, b11, b22 = d0 / ps, d1 / ps, d2 / ps
    b01, b02, b12 = C[..., 0, 1] / ps, C[..., 0, 2] / ps, C[..., 1, 2] / ps
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    phi = np.arccos(np.clip(r, -1.0, 1.0)) / 3.0
    return np.where(p > 0.0, q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0), q)
