"""Magnetoactive elastomer: elastic laws of eq. (6) and the magnetic term of eq. (7)–(8).

Plane-strain laws return the second Piola–Kirchhoff stress (Voigt [S11, S22, S12]), its out-of-plane component
S33 and the material tangent D = ∂S/∂E (3×3 Voigt, engineering shear). The 3-D laws (``*3``) return S as 3×3
tensors and their tangent as the coefficients of its push-forward structure (see :func:`neohooke3`); both
dimensions share the small-strain moduli λ, G.
"""
from __future__ import annotations

import numpy as np


def hooke_voigt_tangent(lam, G):
    """D of Hooke's law S = λ tr(E) g + 2G E (eq. 5, 6); lam, G broadcast over quadrature points."""
    lam = np.asarray(lam, dtype=float)
    G = np.asarray(G, dtype=float)
    shape = np.broadcast(lam, G).shape
    D = np.zeros(shape + (3, 3))
    D[..., 0, 0] = lam + 2 * G
    D[..., 1, 1] = lam + 2 * G
    D[..., 0, 1] = lam
    D[..., 1, 0] = lam
    D[..., 2, 2] = G
    return D


def svk_stress(E, lam, G):
    """Eq. (6) on the Green–Lagrange strain E (2×2): S = λ tr(E) g + 2G E. Returns (S_voigt, S33)."""
    tr = E[..., 0, 0] + E[..., 1, 1]
    S = np.stack([lam * tr + 2 * G * E[..., 0, 0], lam * tr + 2 * G * E[..., 1, 1], 2 * G * E[..., 0, 1]], axis=-1)
    return S, lam * tr


def neohooke_stress_tangent(F, lam, G):
    """Compressible neo-Hookean law W = G/2 (I1 − 3) − G ln J + λ/2 (ln J)² in plane strain.

    Same small-strain moduli as eq. (6). Returns (S_voigt, S33, D). Requires det F > 0.
    """
    C = np.einsum("...ki,...kj->...ij", F, F)
    J = F[..., 0, 0] * F[..., 1, 1] - F[..., 0, 1] * F[..., 1, 0]
    detC = J * J
    Ci = np.empty_like(C)
    Ci[..., 0, 0] = C[..., 1, 1] / detC
    Ci[..., 1, 1] = C[..., 0, 0] / detC
    Ci[..., 0, 1] = -C[..., 0, 1] / detC
    Ci[..., 1, 0] = Ci[..., 0, 1]
    lnJ = np.log(J)
    a = G - lam * lnJ
    S2 = G * (np.eye(2) - Ci) + (lam * lnJ)[..., None, None] * Ci
    Sv = np.stack([S2[..., 0, 0], S2[..., 1, 1], S2[..., 0, 1]], axis=-1)
    S33 = lam * lnJ  # C33 = 1
    idx = [(0, 0), (1, 1), (0, 1)]
    D = np.empty(J.shape + (3, 3))
    for r, (i, j) in enumerate(idx):
        for s, (k, l) in enumerate(idx):
            D[..., r, s] = lam * Ci[..., i, j] * Ci[..., k, l] + a * (Ci[..., i, k] * Ci[..., j, l] + Ci[..., i, l] * Ci[..., j, k])
    return Sv, S33, D


def polar_magnetic_energy_derivatives(F, Mr, Hx, Hy):
    """Magnetic energy density with the magnetization rotated by the polar rotation θ of F.

    W = −Mr·(Hx cos θ + Hy sin θ), with cos θ = b/r, sin θ = a/r, a = F21 − F12, b = F11 + F22.
    Returns (W_a, W_b, W_aa, W_ab, W_bb).
    """
    a = F[..., 1, 0] - F[..., 0, 1]
    b = F[..., 0, 0] + F[..., 1, 1]
    r2 = a * a + b * b
    r = np.sqrt(r2)
    g = Hx * b + Hy * a
    ir3 = 1.0 / (r2 * r)
    ir5 = ir3 / r2
    m = -Mr
    Wa = m * (Hy / r - g * a * ir3)
    Wb = m * (Hx / r - g * b * ir3)
    Waa = m * (-(2 * Hy * a + g) * ir3 + 3 * g * a * a * ir5)
    Wbb = m * (-(2 * Hx * b + g) * ir3 + 3 * g * b * b * ir5)
    Wab = m * (-(Hy * b + Hx * a) * ir3 + 3 * g * a * b * ir5)
    return Wa, Wb, Waa, Wab, Wbb


# ----------------------------------------------------------------------------------------- 3-D

def svk_stress3(E, lam, G):
    """Eq. (6) in 3-D: S = λ tr(E) g + 2G E on the Green–Lagrange strain E (…, 3, 3); λ, G broadcast.

    Its tangent ∂S/∂E = λ g⊗g + 2G 𝕀 is constant (:func:`gripper_twin.fe.forms3d` contracts it directly)."""
    tr = E[..., 0, 0] + E[..., 1, 1] + E[..., 2, 2]
    S = 2.0 * np.asarray(G)[..., None, None] * E
    for i in range(3):
        S[..., i, i] += lam * tr
    return S


def neohooke3(F, lam, G):
    """Compressible neo-Hookean W = G/2 (I1 − 3) − G ln J + λ/2 (ln J)² in 3-D (small-strain moduli λ, G).

    S = G (g − C⁻¹) + λ ln J C⁻¹. Tangent ∂S/∂E = λ C⁻¹⊗C⁻¹ + 2a C⁻¹⊙C⁻¹ with a = G − λ ln J; in terms of the
    spatial gradients v = F⁻ᵀ∇N it reads λ v_ai v_bk + a (v_ak v_bi + δ_ik v_a·v_b). Returns (S, Finv, a);
    requires det F > 0."""
    Finv = np.linalg.inv(F)
    Ci = np.matmul(Finv, np.swapaxes(Finv, -1, -2))
    J = np.linalg.det(F)
    lnJ = np.log(J)
    S = (lam * lnJ - G)[..., None, None] * Ci
    for i in range(3):
        S[..., i, i] += G
    return S, Finv, G - lam * lnJ
