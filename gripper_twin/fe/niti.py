"""Titanium nickelide constitutive law, eq. (1)–(5), as pure functions of arrays at quadrature points.

Tensors are symmetric 3×3, stored by components along the last axis: 6 components ``[xx, yy, zz, xy, yz, xz]``
in 3-D, or their plane-strain subset of 4, ``[xx, yy, zz, xy]`` (xz = yz = 0; the out-of-plane phase strain and
stress exist: the phase strain follows the 3D stress deviator, eq. 3). Every function takes either layout and
derives the identity and the double-dot weights from the size of the last axis.

Time integration of eq. (3) over a step with Δφ > 0 is *exponential*: the linear ODE
    de/dφ = a0·e + f(φ),   f = β·g + c0·S
is integrated exactly with f interpolated in φ between the step ends ("exp-trapezoid", second order;
exact when S is constant) or taken at the end of the step ("exp-euler", first order). Both are implicit in
the stress at the step end, and because eq. (3) only couples the deviators, the implicit update is solved in
closed form: the NiTi responds within the step like a Hooke material with a reduced shear modulus
G* = G / (1 + 2·G·c0·w1) and a prestress (see :func:`step_coefficients`). That makes the consistent tangent
exact and the update unconditionally stable for any step size.

Eq. (4) (reverse transformation) is integrated exactly: e = e0·(exp(a0 φ) − 1)/(exp(a0 φ0) − 1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import NiTiParams

# component layouts: [xx, yy, zz, xy] (plane strain) and [xx, yy, zz, xy, yz, xz] (3-D)
IDENTITY4 = np.array([1.0, 1.0, 1.0, 0.0])
IDENTITY6 = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
_IDENTITY = {4: IDENTITY4, 6: IDENTITY6}
_DOUBLE_DOT_W = {4: np.array([1.0, 1.0, 1.0, 2.0]), 6: np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])}  # shears twice


def identity(ncomp: int) -> np.ndarray:
    """The identity g in the layout of ``ncomp`` (4 or 6) components."""
    try:
        return _IDENTITY[ncomp]
    except KeyError:
        raise ValueError(f"a symmetric tensor has 4 (plane strain) or 6 (3-D) components, not {ncomp}") from None


def double_dot(a, b):
    """A:B of two symmetric tensors in the same layout (4 or 6 components; off-diagonal terms counted twice)."""
    return np.sum(_DOUBLE_DOT_W[a.shape[-1]] * a * b, axis=-1)


def trace(a):
    return a[..., 0] + a[..., 1] + a[..., 2]


def deviator(a):
    return a - trace(a)[..., None] / 3.0 * identity(a.shape[-1])


def stress_intensity(t):
    """Von Mises stress intensity σ_i = sqrt(3/2 · S:S) of a stress (4 or 6 components)."""
    s = deviator(t)
    return np.sqrt(1.5 * double_dot(s, s))


# the names of the plane-strain version: the same functions (they take either layout)
trace4, deviator4, stress_intensity4 = trace, deviator, stress_intensity


# ----------------------------------------------------------------------------------------- eq. (1), (2)

def phase_fraction_cosine(zeta):
    """Eq. (1): φ_M(ζ) = 0 for ζ ≤ 0, ½(1 − cos πζ) for 0 < ζ < 1, 1 for ζ ≥ 1."""
    z = np.clip(zeta, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * z))


def critical_temperatures(p: NiTiParams, sigma_i=0.0):
    """Eq. (2): (Ms^σ, Mf^σ, As^σ, Af^σ) = (Ms, Mf, As, Af) + κ·σ_i."""
    shift = p.kappa * np.asarray(sigma_i, dtype=float)
    return p.Ms + shift, p.Mf + shift, p.As + shift, p.Af + shift


def phi_forward(p: NiTiParams, theta, sigma_i=0.0):
    """Martensite fraction on the cooling branch of eq. (1): ζ = (Ms^σ − Θ)/(Ms^σ − Mf^σ)."""
    ms, mf, _, _ = critical_temperatures(p, sigma_i)
    return phase_fraction_cosine((ms - theta) / (ms - mf))


def phi_reverse(p: NiTiParams, theta, sigma_i=0.0):
    """Martensite fraction on the heating branch of eq. (1): ζ = 1 + (As^σ − Θ)/(Af^σ − As^σ)."""
    _, _, as_, af = critical_temperatures(p, sigma_i)
    return phase_fraction_cosine(1.0 + (as_ - theta) / (af - as_))


def next_phase_fraction(p: NiTiParams, phi_n, theta, sigma_i=0.0):
    """φ at the end of a step at temperature Θ, with the hysteresis of eq. (1).

    Forward transformation where the cooling branch lies above the current fraction, reverse where the
    heating branch lies below it, otherwise no change (φ is an internal variable, not a function of Θ).
    """
    fwd = phi_forward(p, theta, sigma_i)
    rev = phi_reverse(p, theta, sigma_i)
    return np.where(fwd > phi_n, fwd, np.where(rev < phi_n, rev, phi_n))


# ----------------------------------------------------------------------------------------- eq. (5)

def reuss_moduli(p: NiTiParams, phi):
    """Eq. (5) mixing: 1/E = φ/E_M + (1−φ)/E_A, 1/G likewise; λ = (E − 2G)G/(3G − E). Returns (λ, G)."""
    G_A = p.E_A / (2.0 * (1.0 + p.nu))
    G_M = p.E_M / (2.0 * (1.0 + p.nu))
    E = 1.0 / (phi / p.E_M + (1.0 - phi) / p.E_A)
    G = 1.0 / (phi / G_M + (1.0 - phi) / G_A)
    lam = (E - 2.0 * G) * G / (3.0 * G - E)
    return lam, G


# ----------------------------------------------------------------------------------------- state

@dataclass
class NiTiState:
    """Internal state per quadrature point (arrays of shape ``shape`` or ``shape + (ncomp,)``, ncomp 4 or 6).

    phi: martensite fraction; e_ph: phase strain; S: stress deviator at the last converged step;
    sigma_i: stress intensity there; phi0, e0: values at the start of the current reverse transformation
    (eq. 4); reversing: whether a reverse transformation is under way.
    """

    phi: np.ndarray
    e_ph: np.ndarray
    S: np.ndarray
    sigma_i: np.ndarray
    phi0: np.ndarray
    e0: np.ndarray
    reversing: np.ndarray

    @classmethod
    def initial(cls, shape, phi=0.0, ncomp: int = 4):
        """Austenite at rest (φ = ``phi``, no phase strain), tensors with ``ncomp`` = 4 (plane strain) or 6 (3-D)."""
        identity(ncomp)  # validates the layout
        z = np.zeros(shape)
        z4 = np.zeros(tuple(shape) + (ncomp,))
        return cls(phi=np.full(shape, float(phi)), e_ph=z4.copy(), S=z4.copy(), sigma_i=z.copy(),
                   phi0=z.copy(), e0=z4.copy(), reversing=np.zeros(shape, dtype=bool))

    def copy(self) -> "NiTiState":
        return NiTiState(**{k: v.copy() for k, v in self.__dict__.items()})


@dataclass
class StepCoefficients:
    """The NiTi law frozen over one step: T = λ*·tr(E)·g + 2G*·E + T0 (4 or 6 components, as the state).

    Also carries what :func:`finish_step` needs to update the state once the step has converged.
    """

    lam: np.ndarray      # λ* (effective Lamé parameter)
    G: np.ndarray        # G* (effective shear modulus)
    T0: np.ndarray       # prestress, in the layout of the state
    phi: np.ndarray      # φ at the step end
    d_hat: np.ndarray    # deviatoric phase-strain predictor (forward branch)
    w1: np.ndarray       # weight of S_{n+1} in the deviatoric update (0 off the forward branch)
    tr_e: np.ndarray     # trace of the phase strain at the step end
    e_fixed: np.ndarray  # phase strain at the step end where it does not depend on S (reverse / frozen)
    forward: np.ndarray  # bool: forward transformation in this step
    reverse: np.ndarray  # bool: reverse transformation in this step
    phi0: np.ndarray     # φ at the start of the current reverse transformation (eq. 4), for finish_step
    e0: np.ndarray       # phase strain there


def exp_weights(a0, dphi, integrator="exp-trapezoid"):
    """Weights of the exponential integrator of eq. (3) over Δφ ≥ 0.

    e_{n+1} = A·e_n + (B − w1)·f_n + w1·f_{n+1},  A = exp(a0 Δφ),  B = (A − 1)/a0,
    with w1 = B − A/a0 + (A − 1)/(a0² Δφ) for f linear in φ (second order) or w1 = B (first order).
    """
    dphi = np.asarray(dphi, dtype=float)
    A = np.exp(a0 * dphi)
    B = np.expm1(a0 * dphi) / a0
    if integrator == "exp-euler":
        return A, B, B.copy()
    x = a0 * dphi
    small = np.abs(x) < 1e-4
    xs = np.where(small, 1.0, x)
    # w1 = (e^x − 1 − x)/(a0·x) with x = a0·Δφ; for small x its series Δφ·(1/2 + x/6 + x²/24) (error O(x³·Δφ))
    w1_big = (np.expm1(xs) - xs) / (a0 * xs)
    w1_small = dphi * (0.5 + x / 6.0 + x * x / 24.0)
    w1 = np.where(small, w1_small, w1_big)
    return A, B, w1


def step_coefficients(p: NiTiParams, state: NiTiState, theta, integrator="exp-trapezoid") -> StepCoefficients:
    """Freeze the NiTi law for a step that ends at temperature Θ (eq. 1–5).

    The phase fraction at the step end uses the stress intensity of the last converged step in eq. (2)
    (lagged; exact for κ = 0, the paper's case).
    """
    phi1 = next_phase_fraction(p, state.phi, theta, state.sigma_i)
    dphi = phi1 - state.phi
    forward = dphi > 0.0
    reverse = dphi < 0.0
    lam, G = reuss_moduli(p, phi1)
    K = lam + 2.0 * G / 3.0

    # forward branch, eq. (3)
    A, B, w1 = exp_weights(p.a0, np.where(forward, dphi, 0.0), integrator)
    I = identity(state.e_ph.shape[-1])
    tr_fwd = A * trace(state.e_ph) + 3.0 * p.beta * B
    d_hat = A[..., None] * deviator(state.e_ph) + (p.c0 * (B - w1))[..., None] * state.S
    w1 = np.where(forward, w1, 0.0)

    # reverse branch, eq. (4), exact; starts a new reverse process where none is under way
    starting = reverse & ~state.reversing
    phi0 = np.where(starting, state.phi, state.phi0)
    e0 = np.where(starting[..., None], state.e_ph, state.e0)
    denom = np.expm1(p.a0 * phi0)
    ratio = np.where(denom > 0.0, np.expm1(p.a0 * phi1) / np.where(denom > 0.0, denom, 1.0), 0.0)
    e_rev = ratio[..., None] * e0
    e_fixed = np.where(reverse[..., None], e_rev, state.e_ph)

    tr_e = np.where(forward, tr_fwd, trace(e_fixed))
    Gs = G / (1.0 + 2.0 * G * p.c0 * w1)
    lam_s = K - 2.0 * Gs / 3.0
    # T0 = −K·tr(e)·g − 2G*·(deviatoric phase strain part)
    dev_part = np.where(forward[..., None], d_hat, deviator(e_fixed))
    T0 = -(K * tr_e)[..., None] * I - 2.0 * Gs[..., None] * dev_part
    return StepCoefficients(lam=lam_s, G=Gs, T0=T0, phi=phi1, d_hat=d_hat, w1=w1, tr_e=tr_e,
                            e_fixed=e_fixed, forward=forward, reverse=reverse, phi0=phi0, e0=e0)


def stress(c: StepCoefficients, E):
    """NiTi stress T for a Green–Lagrange strain E (4 components with E_zz = 0 in plane strain, or 6 in 3-D)
    under frozen coefficients (eq. 5 with the step's λ*, G*, prestress)."""
    return (c.lam * trace(E))[..., None] * identity(E.shape[-1]) + 2.0 * c.G[..., None] * E + c.T0


stress4 = stress


def finish_step(p: NiTiParams, state: NiTiState, c: StepCoefficients, E4) -> NiTiState:
    """Update the state once the step has converged with strain E4 (4 or 6 components; returns a new state)."""
    T = stress(c, E4)
    S = deviator(T)
    e_fwd = c.d_hat + (p.c0 * c.w1)[..., None] * S + (c.tr_e / 3.0)[..., None] * identity(E4.shape[-1])
    e_ph = np.where(c.forward[..., None], e_fwd, c.e_fixed)
    reversing = np.where(c.forward, False, np.where(c.reverse, True, state.reversing))
    return NiTiState(phi=c.phi.copy(), e_ph=e_ph, S=S, sigma_i=stress_intensity(T),
                     phi0=c.phi0.copy(), e0=c.e0.copy(), reversing=reversing)


# ----------------------------------------------------------------------------------------- closed forms

def eq3_closed_form(p: NiTiParams, e0, S, phi):
    """Eq. (3) integrated from φ = 0 at constant deviatoric stress S: e = A·e0 + (β g + c0 S)(A − 1)/a0."""
    A = np.exp(p.a0 * phi)
    S = np.asarray(S)
    return A * np.asarray(e0) + (p.beta * identity(S.shape[-1]) + p.c0 * S) * (A - 1.0) / p.a0


def eq4_closed_form(p: NiTiParams, e_start, phi_start, phi):
    """Eq. (4) integrated exactly: e = e_start·(exp(a0 φ) − 1)/(exp(a0 φ_start) − 1)."""
    return np.asarray(e_start) * np.expm1(p.a0 * phi) / np.expm1(p.a0 * phi_start)
