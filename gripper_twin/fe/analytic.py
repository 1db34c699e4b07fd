"""Analytic reference solutions for checking the FE model (dimensionless units h = 1, G_MAE = 1).

Pure functions, no state. All lengths are in units of the total thickness h, moduli in units of G_MAE,
the magnetic body couple c = M̄r·H̄y is a couple per unit volume (units G_MAE), a couple per unit length
of beam (per unit width, plane strain) is m = c·h_MAE (units G_MAE·h²).

Contents
--------
* :func:`plane_strain_modulus`, :func:`mae_young_poisson`: elastic constants.
* :func:`bilayer_bending_stiffness`, :func:`composite_beam_tip_deflection_under_couple`,
  :func:`composite_beam_tip_rotation_under_couple`: Euler–Bernoulli bi-layer beam (transformed section).
* :func:`magnetic_elastica`: the hard-magnetic elastica EI θ'' + m cos θ = 0 (large rotations).
* :func:`bimetal_curvature`: Timoshenko's bimetal strip under an eigenstrain mismatch.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_bvp

__all__ = ["plane_strain_modulus", "mae_young_poisson", "bilayer_bending_stiffness",
           "composite_beam_tip_deflection_under_couple", "composite_beam_tip_rotation_under_couple",
           "magnetic_elastica", "MATTIASSON_TIP_LOAD", "bimetal_curvature"]


# ------------------------------------------------------------------------------------------ elastic constants

def plane_strain_modulus(E, nu):
    """Plane-strain (wide-plate) bending modulus E' = E / (1 − ν²).

    A beam that is wide in z (ε_zz = 0) and free in y (σ_yy = 0) responds to an axial strain ε_xx with
    σ_xx = E'·ε_xx. Units: those of E.
    """
    return E / (1.0 - nu * nu)


def mae_young_poisson(lam, G=1.0):
    """Young's modulus and Poisson's ratio (E, ν) of an isotropic solid with Lamé parameters λ, G.

    E = G (3λ + 2G) / (λ + G),  ν = λ / (2 (λ + G)). Units of E: those of G (here G_MAE).
    Paper's MAE (λ̄ = 100, Ḡ = 1): E = 2.990, ν = 0.4950, E' = 4 G (λ + G)/(λ + 2G) = 3.961.
    """
    E = G * (3.0 * lam + 2.0 * G) / (lam + G)
    nu = lam / (2.0 * (lam + G))
    return E, nu


# ------------------------------------------------------------------------------------------ Euler–Bernoulli

def bilayer_bending_stiffness(h_N, E_N, nu_N, E_MAE, nu_MAE, h=1.0, plane_strain=True):
    """Bending stiffness EI (per unit width) of the perfectly bonded bi-layer, transformed section.

    Bottom layer 0 ≤ y ≤ h_N with modulus E_N, top layer h_N ≤ y ≤ h with E_MAE; with ``plane_strain`` the
    moduli are replaced by E/(1 − ν²). The neutral axis is y_n = Σ E_i t_i y_i / Σ E_i t_i and
    EI = Σ E_i (t_i³/12 + t_i (y_i − y_n)²). Returns (EI, y_n). Units: G_MAE·h³ and h.
    h_N = 0 gives the homogeneous MAE strip, EI = E'_MAE h³/12, y_n = h/2.
    """
    if not 0.0 <= h_N < h:
        raise ValueError(f"h_N = {h_N!r} must satisfy 0 <= h_N < h = {h}")
    EN = plane_strain_modulus(E_N, nu_N) if plane_strain else E_N
    EM = plane_strain_modulus(E_MAE, nu_MAE) if plane_strain else E_MAE
    t = np.array([h_N, h - h_N])
    yc = np.array([0.5 * h_N, 0.5 * (h + h_N)])
    Ei = np.array([EN, EM])
    yn = float(np.sum(Ei * t * yc) / np.sum(Ei * t))
    EI = float(np.sum(Ei * (t ** 3 / 12.0 + t * (yc - yn) ** 2)))
    return EI, yn


def composite_beam_tip_deflection_under_couple(length, c, h_N, E_N, nu_N, E_MAE, nu_MAE, h=1.0,
                                               plane_strain=True):
    """Tip deflection of the Euler–Bernoulli bi-layer cantilever under the magnetic body couple (linear theory).

    The MAE body couple c = M̄r·H̄y (per unit volume) integrated over the MAE thickness gives a uniform
    distributed couple m = c·(h − h_N) per unit length. With the clamp at x = 0 the bending moment is
    M(x) = m (L − x), so w'' = m (L − x)/EI and
        w(L) = m L³ / (3 EI),
    EI from :func:`bilayer_bending_stiffness`. A uniform distributed couple carries no transverse shear
    in beam theory (dM/dx + V + m = 0 gives V = 0), so the Timoshenko correction vanishes at this level.
    Units: h.
    """
    EI, _ = bilayer_bending_stiffness(h_N, E_N, nu_N, E_MAE, nu_MAE, h, plane_strain)
    m = c * (h - h_N)
    return m * length ** 3 / (3.0 * EI)


def composite_beam_tip_rotation_under_couple(length, c, h_N, E_N, nu_N, E_MAE, nu_MAE, h=1.0,
                                             plane_strain=True):
    """Tip rotation w'(L) = m L² / (2 EI) (radians) of the same beam as
    :func:`composite_beam_tip_deflection_under_couple`."""
    EI, _ = bilayer_bending_stiffness(h_N, E_N, nu_N, E_MAE, nu_MAE, h, plane_strain)
    return c * (h - h_N) * length ** 2 / (2.0 * EI)


# ------------------------------------------------------------------------------------------ elastica

#: Tip-load elastica (Mattiasson 1981, Int. J. Numer. Meth. Eng. 17, 145; Bisshopp & Drucker 1945):
#: α = P L²/EI → (1 − x_tip/L, y_tip/L, θ_tip in rad), the rows α ≤ 5 of Mattiasson's Table 1;
#: :func:`magnetic_elastica` reproduces every entry to the 5 digits given.
MATTIASSON_TIP_LOAD = {
    0.2: (0.00265, 0.06636, 0.09964),
    1.0: (0.05643, 0.30172, 0.46135),
    2.0: (0.16064, 0.49346, 0.78175),
    3.0: (0.25442, 0.60325, 0.98602),
    5.0: (0.38763, 0.71379, 1.21537),
}


def _elastica_rhs(s, z, alpha):
    th, k, x, y = z
    return np.vstack([k, -alpha * np.cos(th), np.cos(th), np.sin(th)])


def _elastica_bc(za, zb, alpha):
    return np.array([za[0], zb[1], za[2], za[3]])


def magnetic_elastica(alpha, n=201, tol=1e-10):
    """Hard-magnetic elastica of a cantilever magnetised along its axis in a transverse field.

    EI θ''(s) + m cos θ(s) = 0 on 0 ≤ s ≤ L, θ(0) = 0 (clamp), θ'(L) = 0 (free end), x' = cos θ,
    y' = sin θ, with m = c·A the magnetic couple per unit length (Wang et al., JMPS 2020). This is the
    tip-load elastica (Mattiasson 1981) with α = m L²/EI = c A L²/EI. In s/L it reads θ'' = −α cos θ.

    Small α: θ ≈ α (s/L − s²/2L²), y_tip/L ≈ α/3 (= m L³/(3 EI) / L), θ_tip ≈ α/2.

    Solved with :func:`scipy.integrate.solve_bvp` on ``n`` nodes (continuation in α from the linear
    solution). Returns (x_tip/L, y_tip/L, θ_tip) in units of L and radians.
    """
    alpha = float(alpha)
    if not math.isfinite(alpha):
        raise ValueError(f"alpha = {alpha!r} must be finite")
    if alpha == 0.0:
        return 1.0, 0.0, 0.0
    s = np.linspace(0.0, 1.0, n)
    sign = 1.0 if alpha > 0 else -1.0
    a_abs = abs(alpha)
    # continuation: steps of at most 1 in α (the linear guess is good only for small α)
    n_cont = max(1, int(math.ceil(a_abs / 1.0)))
    a0 = a_abs / n_cont
    th = a0 * (s - 0.5 * s * s)
    z = np.vstack([th, a0 * (1.0 - s), np.cumsum(np.r_[0.0, np.diff(s)] * np.cos(th)),
                   np.cumsum(np.r_[0.0, np.diff(s)] * np.sin(th))])
    sol = None
    for i in range(1, n_cont + 1):
        a = a0 * i
        sol = solve_bvp(lambda t, zz: _elastica_rhs(t, zz, a), lambda za, zb: _elastica_bc(za, zb, a),
                        s, z, tol=tol, max_nodes=100000)
        if not sol.success:
            raise RuntimeError(f"magnetic_elastica: solve_bvp failed at alpha = {a}: {sol.message}")
        s, z = sol.x, sol.y
    th_tip, _, x_tip, y_tip = sol.y[:, -1]
    return float(x_tip), float(sign * y_tip), float(sign * th_tip)


# ------------------------------------------------------------------------------------------ bimetal

def bimetal_curvature(h1, h2, E1, E2, d_eps):
    """Curvature of Timoshenko's bimetal strip (J. Opt. Soc. Am. 11, 1925): layers of thickness h1 (bottom),
    h2 (top) and moduli E1, E2 bonded, with an axial eigenstrain d_eps of layer 1 relative to layer 2:

        κ = 6 Δε (1 + m)² / (h [3 (1 + m)² + (1 + m n)(m² + 1/(m n))]),  m = h1/h2, n = E1/E2, h = h1 + h2.

    Positive for a bottom layer that expands (the strip bends toward +y). Beam theory: use E for a narrow
    strip; for plane strain E/(1 − ν²) and, for an isotropic eigenstrain ε*, Δε = (1 + ν) ε* (equal ν).
    Units: 1/h for h in h."""
    m, n, h = h1 / h2, E1 / E2, h1 + h2
    return 6.0 * d_eps * (1.0 + m) ** 2 / (h * (3.0 * (1.0 + m) ** 2 + (1.0 + m * n) * (m * m + 1.0 / (m * n))))
