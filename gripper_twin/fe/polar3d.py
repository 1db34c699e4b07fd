"""The ``polar`` magnet in 3-D: the remanent magnetization rotates with the polar rotation R of F = R U.

Energy per reference volume (dimensionless, B = H̄, μ0 = 1), the 3-D form of the 2-D option (:func:`.forms.
polar_magnet`, :func:`.mae.polar_magnetic_energy_derivatives`: W = −H·(R(θ) M_r) with θ the in-plane polar
angle; for a plane-strain F the 3-D R is that rotation about z):

    W(F) = −H · (R(F) M_r).

First derivative. With Ω = Rᵀ dR = [ω]ₓ skew, F = R U gives Rᵀ dF = Ω U + dU, so Ω U + U Ω = A − Aᵀ,
A = Rᵀ dF; for symmetric U that is Y ω = axial(A − Aᵀ) with Y = (tr U) I − U (positive definite: its
eigenvalues are sums of two principal stretches; axial(S)_k = −ε_kij S_ij / 2 for skew S) — the closed form of
Chen & Wheeler, J. Elasticity 32 (1993), "Derivatives of the stretch and rotation tensors"). Then
dW = −H·(R Ω M_r) = −ω·c with c = M_r × h, h = Rᵀ H, and

    P = ∂W/∂F = −R [g]ₓ,   g = Y⁻¹ c                                                  (1)

([g]ₓ v = g × v). Second derivative (the tangent), the directional derivative of (1) along dF:

    dP = −R Ω [g]ₓ − R [dg]ₓ,  dg = Y⁻¹ (dc − dY g),  dY = (tr dU) I − dU,
    dU = Rᵀ dF − Ω U,  dc = −M_r × (ω × h),  ω = Y⁻¹ axial(Rᵀ dF − dFᵀ R),             (2)

taken for the 9 unit directions of dF at every quadrature point (batched 3 × 3 algebra; U by the symmetric
eigen-decomposition of FᵀF). Element arrays in the component-major layout of :func:`.forms3d.make_group3`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class PolarMagnet3:
    """M_r (3,) and the applied field H (3,), dimensionless."""

    M: np.ndarray
    H: np.ndarray


def _skew(v: np.ndarray) -> np.ndarray:
    """[v]ₓ (…, 3, 3) with [v]ₓ w = v × w."""
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def _axial_of_antisym(A: np.ndarray) -> np.ndarray:
    """axial(A − Aᵀ) (…, 3): the vector s with [s]ₓ = A − Aᵀ."""
    return np.stack([A[..., 2, 1] - A[..., 1, 2], A[..., 0, 2] - A[..., 2, 0], A[..., 1, 0] - A[..., 0, 1]], axis=-1)


def _mv(A, v):
    """A v over the leading axes (…, 3, 3) × (…, 3), written out (batched 3 × 3 matmul is slow in numpy)."""
    return A[..., 0] * v[..., 0, None] + A[..., 1] * v[..., 1, None] + A[..., 2] * v[..., 2, None]


def _mm(A, B):
    """A B over the leading axes (…, 3, 3) × (…, 3, 3), written out."""
    return (A[..., :, 0, None] * B[..., None, 0, :] + A[..., :, 1, None] * B[..., None, 1, :]
            + A[..., :, 2, None] * B[..., None, 2, :])


def _cross(a, b):
    """a × b (…, 3), written out."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


@dataclass
class PolarKinematics:
    """R, U, Y⁻¹ = ((tr U) I − U)⁻¹ at the quadrature points (…, 3, 3)."""

    R: np.ndarray
    U: np.ndarray
    Yinv: np.ndarray


def polar_decomposition(F: np.ndarray) -> PolarKinematics:
    """F = R U (…, 3, 3), U = sqrt(FᵀF) from the eigen-decomposition of FᵀF (det F > 0 assumed: the solver
    refuses inverted elements before any magnetic term is evaluated)."""
    C = np.matmul(np.swapaxes(F, -1, -2), F)
    lam2, Q = np.linalg.eigh(C)
    s = np.sqrt(np.maximum(lam2, 0.0))
    Qt = np.swapaxes(Q, -1, -2)
    U = np.matmul(Q * s[..., None, :], Qt)
    R = np.matmul(F, np.matmul(Q / s[..., None, :], Qt))
    # Y = (tr U) I − U has the eigenvectors of U and eigenvalues s_j + s_k
    ysum = np.stack([s[..., 1] + s[..., 2], s[..., 0] + s[..., 2], s[..., 0] + s[..., 1]], axis=-1)
    Yinv = np.matmul(Q / ysum[..., None, :], Qt)
    return PolarKinematics(R=R, U=U, Yinv=Yinv)


def energy_density(F: np.ndarray, magnet: PolarMagnet3) -> np.ndarray:
    """W = −H·(R M_r) (…)."""
    R = polar_decomposition(F).R
    return -np.einsum("i,...ij,j->...", magnet.H, R, magnet.M)


def stress_and_tangent(F: np.ndarray, magnet: PolarMagnet3, want_tangent: bool = True):
    """(P = ∂W/∂F (…, 3, 3), A = ∂²W/∂F∂F (…, 3, 3, 3, 3) or None), eq. (1), (2) of the module doc."""
    pk = polar_decomposition(F)
    R, U, Yinv = pk.R, pk.U, pk.Yinv
    M = np.broadcast_to(magnet.M, F.shape[:-1])
    h = np.einsum("...ji,j->...i", R, magnet.H)             # Rᵀ H
    c = _cross(M, h)
    g = _mv(Yinv, c)
    gx = _skew(g)
    P = -_mm(R, gx)
    if not want_tangent:
        return P, None
    # all 9 unit directions dF = e_n ⊗ e_k at once (axis -3: d = 3n + k): Rᵀ dF has column k = row n of R
    sh = F.shape[:-2]
    RtdF = np.zeros(sh + (3, 3, 3, 3))                  # [..., n, k, i, j]
    for k in range(3):
        RtdF[..., :, k, :, k] = R                       # (Rᵀ dF)_ik = R_ni for dF = e_n ⊗ e_k
    RtdF = RtdF.reshape(sh + (9, 3, 3))
    x = lambda a: a[..., None, :, :]                    # noqa: E731 - broadcast over the directions
    w = _mv(x(Yinv), _axial_of_antisym(RtdF))           # (..., 9, 3)
    Om = _skew(w)
    dU = RtdF - _mm(Om, x(U))
    tr = dU[..., 0, 0] + dU[..., 1, 1] + dU[..., 2, 2]
    dY = -dU
    for i in range(3):
        dY[..., i, i] += tr
    hb, Mb = np.broadcast_to(h[..., None, :], w.shape), np.broadcast_to(M[..., None, :], w.shape)
    dc = -_cross(Mb, _cross(w, hb))
    dg = _mv(x(Yinv), dc - _mv(dY, np.broadcast_to(g[..., None, :], w.shape)))
    dP = -_mm(x(R), _mm(Om, x(gx)) + _skew(dg))   # (..., 9, 3, 3): [d, m, j]
    A = np.moveaxis(dP, -3, -1).reshape(sh + (3, 3, 3, 3))   # [m, j, n, k]
    # A[..., m, j, n, k] = ∂P_mj / ∂F_nk
    return P, A


def element_terms(g, F: np.ndarray, magnet: PolarMagnet3, want_tangent: bool = True, want_abs: bool = True):
    """((residual (ne, 3·nb), |terms| or None), tangent (ne, 3·nb, 3·nb) or None) of ∫ W dV over group ``g``
    (component-major rows i·nb + a): f_ia = Σ_q W_q P_iJ ∂_J N_a,
    K[(i,a),(k,b)] = Σ_q W_q ∂_J N_a A_iJkL ∂_L N_b."""
    ne, nq, nb, _ = g.dN.shape
    m = 3 * nb
    P, A = stress_and_tangent(F, magnet, want_tangent)
    re = np.einsum("eq,eqiJ,eqaJ->eia", g.W, P, g.dN, optimize=True).reshape(ne, m)
    re_abs = None
    if want_abs:
        re_abs = np.einsum("eq,eqiJ,eqaJ->eia", g.W, np.abs(P), np.abs(g.dN), optimize=True).reshape(ne, m)
    if not want_tangent:
        return (re, re_abs), None
    # K_ik[a, b] = Σ_q ∂_J N_a (W A_iJkL) ∂_L N_b: per component pair one batched product over (q, L)
    AW = A * g.W[..., None, None, None, None]
    dNc = np.ascontiguousarray(g.dN.transpose(0, 1, 3, 2).reshape(ne, nq * 3, nb))   # rows (q, L)
    ke = np.empty((ne, 3, nb, 3, nb))
    for i in range(3):
        for k in range(i, 3):     # A_iJkL = A_kLiJ (a Hessian): K_ki = K_ikᵀ
            X = np.matmul(g.dN, AW[:, :, i, :, k, :])                            # (ne, nq, nb, 3): [a, L]
            ke[:, i, :, k, :] = np.matmul(X.transpose(0, 2, 1, 3).reshape(ne, nb, nq * 3), dNc)
            if k != i:
                ke[:, k, :, i, :] = ke[:, i, :, k, :].transpose(0, 2, 1)
    ke = ke.reshape(ne, m, m)
    return (re, re_abs), ke
