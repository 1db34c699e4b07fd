"""Material-point physics of the NiTi law (gripper_twin.fe.niti), paper eq. (1)–(5).

Everything here is a single quadrature point (arrays of shape (1,)), so the whole file runs in a few
seconds. Units: moduli and stresses in G_MAE, temperatures in K, strains dimensionless.
"""
from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from gripper_twin.fe import niti
from gripper_twin.fe.params import NiTiParams

P = NiTiParams()  # paper's §3 values: Ms 313, Mf 293, As 323, Af 343 K, a0 0.718, β 1.17e-3, c0 0.283e-3
INTEGRATORS = ("exp-trapezoid", "exp-euler")
E4_REF = np.array([[2e-3, -1e-3, 0.0, 1.5e-3]])  # a generic plane-strain total strain (E_zz = 0)


# ------------------------------------------------------------------------------------------ helpers

def _step(p, state, theta, E4, integrator="exp-trapezoid"):
    c = niti.step_coefficients(p, state, theta, integrator)
    return niti.finish_step(p, state, c, E4), c


def drive_strain(p, E4, thetas, integrator="exp-trapezoid", state=None):
    """Strain-driven point: first an equilibrium step at Ms (no transformation, sets S), then ``thetas``."""
    if state is None:
        state, _ = _step(p, niti.NiTiState.initial((1,)), p.Ms, E4, integrator)
    for th in thetas:
        state, _ = _step(p, state, th, E4, integrator)
    return state


def strain_for_deviator(c: niti.StepCoefficients, S_target):
    """The plane-strain total strain E4 (E_zz = 0) for which the step's stress deviator is ``S_target``.

    dev T = 2G*·dev E + dev T0, so dev E = D := (S* − dev T0)/(2G*) (traceless); with E_zz = 0 this is
    E = D − D_zz·g, i.e. E_xx = D_xx − D_zz, E_yy = D_yy − D_zz, E_xy = D_xy.
    """
    D = (S_target - niti.deviator4(c.T0)) / (2.0 * c.G[..., None])
    E4 = np.empty_like(D)
    E4[..., 0] = D[..., 0] - D[..., 2]
    E4[..., 1] = D[..., 1] - D[..., 2]
    E4[..., 2] = 0.0
    E4[..., 3] = D[..., 3]
    return E4


def deviator_of(S3):
    """A traceless 4-component deviator from (S_xx, S_yy, S_xy) with S_zz = −S_xx − S_yy."""
    sxx, syy, sxy = S3
    return np.array([[sxx, syy, -sxx - syy, sxy]])


def exact_linear_forcing(a0, e0, f0, f1, phi):
    """Solution of de/dφ = a0·e + f0 + f1·φ, e(0) = e0:  e = (e0 + f0/a0 + f1/a0²)·e^{a0 φ} − (f0 + f1 φ)/a0 − f1/a0²."""
    return (e0 + f0 / a0 + f1 / a0 ** 2) * np.exp(a0 * phi) - (f0 + f1 * phi) / a0 - f1 / a0 ** 2


def reference_strain_driven(p, E4, rtol=1e-13):
    """Eq. (3) at fixed total strain E4, integrated in φ from 0 to 1 by a stiff ODE solver (Radau).

    de/dφ = a0 e + β g + c0 dev T,  T = λ(φ) tr(E − e) g + 2 G(φ) (E − e)   (eq. 3 and 5, Reuss moduli).
    """
    E = E4[0]

    def rhs(phi, e):
        lam, G = niti.reuss_moduli(p, phi)
        Ee = E - e
        T = lam * niti.trace4(Ee) * niti.IDENTITY4 + 2.0 * G * Ee
        return p.a0 * e + p.beta * niti.IDENTITY4 + p.c0 * niti.deviator4(T)

    sol = solve_ivp(rhs, (0.0, 1.0), np.zeros(4), method="Radau", rtol=rtol, atol=1e-16)
    assert sol.success
    return sol.y[:, -1]


# ------------------------------------------------------------------------------------------ eq. (1), (2)

def test_phase_law_cooling_branch_values():
    # eq. (1) with ζ = (Ms − Θ)/(Ms − Mf): ζ = 0, ½, 1 → φ = 0, ½(1 − cos π/2) = ½, 1 (exact)
    assert niti.phi_forward(P, P.Ms) == 0.0
    assert niti.phi_forward(P, 0.5 * (P.Ms + P.Mf)) == pytest.approx(0.5, abs=1e-15)
    assert niti.phi_forward(P, P.Mf) == 1.0
    assert niti.phi_forward(P, P.Ms + 10.0) == 0.0 and niti.phi_forward(P, P.Mf - 10.0) == 1.0
    # quarter point: ζ = ¼ → φ = ½(1 − cos π/4)
    assert niti.phi_forward(P, P.Ms - 0.25 * (P.Ms - P.Mf)) == pytest.approx(0.5 * (1 - np.cos(np.pi / 4)), abs=1e-15)


def test_phase_law_heating_branch_values():
    # ζ = 1 + (As − Θ)/(Af − As): Θ = As → ζ = 1 → φ = 1; midpoint → ½; Af → 0
    assert niti.phi_reverse(P, P.As) == 1.0
    assert niti.phi_reverse(P, 0.5 * (P.As + P.Af)) == pytest.approx(0.5, abs=1e-15)
    assert niti.phi_reverse(P, P.Af) == 0.0
    assert niti.phi_reverse(P, P.Af + 20.0) == 0.0 and niti.phi_reverse(P, P.As - 20.0) == 1.0


def test_phase_law_hysteresis():
    # φ is an internal variable: after cooling to the midpoint (φ = ½), heating to a temperature below the
    # point where the heating branch reaches ½ (Θ = (As + Af)/2 = 333 K) leaves φ unchanged
    phi = niti.next_phase_fraction(P, np.array([0.0]), 303.0)
    assert phi[0] == pytest.approx(0.5, abs=1e-15)
    for th in (310.0, 320.0, 330.0):
        assert niti.next_phase_fraction(P, phi, th)[0] == phi[0]
    assert niti.next_phase_fraction(P, phi, 338.0)[0] < 0.5        # heating branch below ½: reverse
    assert niti.next_phase_fraction(P, phi, 298.0)[0] > 0.5        # cooling branch above ½: forward


def test_kappa_shifts_critical_temperatures():
    # eq. (2): all four temperatures shift by κ·σ_i; with κ = 0.5 K and σ_i = 10 the shift is 5 K
    p = NiTiParams(kappa=0.5)
    ms, mf, as_, af = niti.critical_temperatures(p, 10.0)
    assert (ms, mf, as_, af) == (P.Ms + 5.0, P.Mf + 5.0, P.As + 5.0, P.Af + 5.0)
    assert niti.phi_forward(p, P.Ms + 5.0, 10.0) == 0.0
    assert niti.phi_forward(p, 0.5 * (P.Ms + P.Mf) + 5.0, 10.0) == pytest.approx(0.5, abs=1e-15)
    assert niti.phi_reverse(p, 0.5 * (P.As + P.Af) + 5.0, 10.0) == pytest.approx(0.5, abs=1e-15)
    # κ = 0 (paper): no stress dependence
    assert niti.phi_forward(P, 303.0, 1e3) == niti.phi_forward(P, 303.0, 0.0)


def test_von_mises_intensity_of_uniaxial_and_shear_stress():
    # σ_i = sqrt(3/2 S:S): uniaxial σ → σ; pure shear τ → sqrt(3)·τ
    assert niti.stress_intensity4(np.array([7.0, 0, 0, 0])) == pytest.approx(7.0, rel=1e-15)
    assert niti.stress_intensity4(np.array([0, 0, 0, 2.0])) == pytest.approx(2.0 * np.sqrt(3.0), rel=1e-15)
    # hydrostatic stress has no intensity
    assert niti.stress_intensity4(np.array([3.0, 3.0, 3.0, 0])) == pytest.approx(0.0, abs=1e-14)


# ------------------------------------------------------------------------------------------ eq. (5) Reuss

def test_reuss_mixing_end_points_and_poisson_ratio():
    G_A = P.E_A / (2 * (1 + P.nu))
    G_M = P.E_M / (2 * (1 + P.nu))
    lam0, G0 = niti.reuss_moduli(P, 0.0)
    lam1, G1 = niti.reuss_moduli(P, 1.0)
    assert G0 == pytest.approx(G_A, rel=1e-14) and G1 == pytest.approx(G_M, rel=1e-14)
    for phi in (0.0, 0.3, 0.5, 1.0):
        lam, G = niti.reuss_moduli(P, phi)
        E = G * (3 * lam + 2 * G) / (lam + G)
        nu = lam / (2 * (lam + G))
        # Reuss: 1/E = φ/E_M + (1 − φ)/E_A exactly
        assert 1 / E == pytest.approx(phi / P.E_M + (1 - phi) / P.E_A, rel=1e-12)
        # E and G mix with the same weights and E/G = 2(1 + ν) in both phases, so ν stays 0.3
        assert nu == pytest.approx(0.3, rel=1e-12)


# ------------------------------------------------------------------------------------------ eq. (3) integrator

@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(a0=st.floats(1e-3, 10.0), dphi=st.floats(0.0, 1.0),
       e0=st.floats(-1e-2, 1e-2), f0=st.floats(-1e-2, 1e-2), f1=st.floats(-1e-2, 1e-2))
def test_exp_trapezoid_is_exact_for_forcing_linear_in_phi(a0, dphi, e0, f0, f1):
    # e_{n+1} = A e_n + (B − w1) f_n + w1 f_{n+1} must equal the exact solution of e' = a0 e + f0 + f1 φ
    # over one step (also in the small-x series branch, x = a0 Δφ < 1e-4). Tolerance: a few ulp of the
    # terms (|e|, |f|/a0 up to 1e-2/1e-3 = 10, times e^{10}) → 1e-12 relative to that scale.
    A, B, w1 = niti.exp_weights(a0, dphi, "exp-trapezoid")
    phi_n = 0.3
    e_n = exact_linear_forcing(a0, e0, f0, f1, phi_n)
    e_exact = exact_linear_forcing(a0, e0, f0, f1, phi_n + dphi)
    fn, fn1 = f0 + f1 * phi_n, f0 + f1 * (phi_n + dphi)
    e_num = A * e_n + (B - w1) * fn + w1 * fn1
    scale = (abs(e_n) + abs(fn) / a0 + abs(f1) / a0 ** 2 + 1e-12) * float(A)
    assert abs(e_num - e_exact) <= 1e-12 * scale


@pytest.mark.parametrize("a0,dphi", [(0.718, 1e-6), (0.718, 0.05), (0.718, 1.0), (5.0, 0.7), (1e-3, 0.5)])
def test_exp_weights_against_quadrature(a0, dphi):
    # B = ∫_0^Δ e^{a0(Δ−s)} ds and w1 = ∫_0^Δ e^{a0(Δ−s)} s/Δ ds (weight of f_{n+1} for linear f)
    A, B, w1 = niti.exp_weights(a0, dphi, "exp-trapezoid")
    B_q = quad(lambda s: np.exp(a0 * (dphi - s)), 0, dphi, epsabs=0, epsrel=1e-13)[0]
    w1_q = quad(lambda s: np.exp(a0 * (dphi - s)) * s / dphi, 0, dphi, epsabs=0, epsrel=1e-13)[0]
    assert A == pytest.approx(np.exp(a0 * dphi), rel=1e-15)
    assert B == pytest.approx(B_q, rel=1e-12)
    # series branch (x < 1e-4) truncated after x²: relative error ~x³/60 < 1e-13
    assert w1 == pytest.approx(w1_q, rel=1e-12)
    _, B_e, w1_e = niti.exp_weights(a0, dphi, "exp-euler")
    assert B_e == pytest.approx(B, rel=1e-15) and w1_e == pytest.approx(B, rel=1e-15)


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("n_steps", [1, 3, 17])
def test_constant_deviator_reproduces_eq3_closed_form(integrator, n_steps):
    # Stress-controlled point: at every step the total strain is chosen (closed form, see
    # strain_for_deviator) so that the converged deviator is S*. f = βg + c0 S* is then constant and both
    # exponential integrators are exact: e_ph(φ_n) = eq3_closed_form(0, S*, φ_n) at every step, whatever
    # the step size. Tolerance: round-off, 1e-12 relative to max|e_ph| (≈ 1e-2).
    S_star = deviator_of((150.0, -40.0, 60.0))
    state = niti.NiTiState.initial((1,))
    state.S[...] = S_star
    for th in np.linspace(P.Ms, P.Mf, n_steps + 1)[1:]:
        c = niti.step_coefficients(P, state, th, integrator)
        E4 = strain_for_deviator(c, S_star)
        state = niti.finish_step(P, state, c, E4)
        np.testing.assert_allclose(state.S, S_star, rtol=0, atol=1e-9)
        expected = niti.eq3_closed_form(P, np.zeros(4), S_star[0], state.phi[0])
        np.testing.assert_allclose(state.e_ph[0], expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    assert state.phi[0] == 1.0


@pytest.mark.parametrize("n_steps", [1, 4, 25])
def test_deviator_linear_in_phi_is_integrated_exactly_by_exp_trapezoid(n_steps):
    # S(φ) = S_a + S_b φ imposed through the strain at each step: f = βg + c0 S(φ) is linear in φ, and
    # the exp-trapezoid reproduces exact_linear_forcing at each step (the cosine phase law makes the
    # steps in φ unequal, which must not matter). Tolerance: round-off, 1e-11 relative.
    S_a, S_b = deviator_of((100.0, -20.0, 30.0)), deviator_of((-250.0, 80.0, 45.0))
    f0 = P.beta * niti.IDENTITY4 + P.c0 * S_a[0]
    f1 = P.c0 * S_b[0]
    state = niti.NiTiState.initial((1,))
    state.S[...] = S_a
    for th in np.linspace(P.Ms, P.Mf, n_steps + 1)[1:]:
        c = niti.step_coefficients(P, state, th, "exp-trapezoid")
        state = niti.finish_step(P, state, c, strain_for_deviator(c, S_a + S_b * c.phi[0]))
        expected = exact_linear_forcing(P.a0, np.zeros(4), f0, f1, state.phi[0])
        np.testing.assert_allclose(state.e_ph[0], expected, rtol=0, atol=1e-11 * np.abs(expected).max())
    # exp-euler is not exact for a varying deviator (first order): check that it does differ
    state_e = niti.NiTiState.initial((1,))
    state_e.S[...] = S_a
    for th in np.linspace(P.Ms, P.Mf, n_steps + 1)[1:]:
        c = niti.step_coefficients(P, state_e, th, "exp-euler")
        state_e = niti.finish_step(P, state_e, c, strain_for_deviator(c, S_a + S_b * c.phi[0]))
    assert np.abs(state_e.e_ph[0] - expected).max() > 1e-3 * np.abs(expected).max() / n_steps


def test_converged_stress_is_hooke_on_elastic_strain():
    # The closed-form implicit update must satisfy eq. (5) at the step end:
    # T = λ(φ) tr(E − e_ph) g + 2 G(φ) (E − e_ph) with the new φ and e_ph (tolerance: round-off on T ~ 1e2)
    state = drive_strain(P, E4_REF, np.linspace(P.Ms, 303.0, 4)[1:])
    c = niti.step_coefficients(P, state, 300.0)
    new = niti.finish_step(P, state, c, E4_REF)
    T = niti.stress4(c, E4_REF)
    lam, G = niti.reuss_moduli(P, new.phi)
    Ee = E4_REF - new.e_ph
    T_hooke = (lam * niti.trace4(Ee))[..., None] * niti.IDENTITY4 + 2.0 * G[..., None] * Ee
    np.testing.assert_allclose(T, T_hooke, rtol=0, atol=1e-10 * np.abs(T).max())
    assert np.all(c.G <= G) and np.all(c.G > 0)  # G* = G/(1 + 2 G c0 w1) ≤ G


# ------------------------------------------------------------------------------------------ orders

@functools.lru_cache(maxsize=None)
def _reference_cooled():
    return reference_strain_driven(P, E4_REF)


def _cooling_errors(integrator, Ns):
    ref = _reference_cooled()
    return np.array([np.abs(drive_strain(P, E4_REF, np.linspace(P.Ms, P.Mf, n + 1)[1:], integrator).e_ph[0] - ref).max()
                     for n in Ns])


def test_strain_driven_cooling_exp_trapezoid_is_second_order():
    # Fixed total strain, cooling Ms → Mf in N equal temperature steps, error at φ = 1 against a Radau
    # solution (rtol 1e-13). Measured errors 6.6e-9, 1.7e-9, 4.2e-10 for N = 64, 128, 256: orders 1.99, 2.00.
    # Coarser N are pre-asymptotic (the stress relaxation rate 2 G c0 ≈ 18 per unit φ makes the ODE stiff).
    errs = _cooling_errors("exp-trapezoid", [64, 128, 256])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(np.abs(orders - 2.0) < 0.1), orders


def test_strain_driven_cooling_exp_euler_is_first_order():
    # Same point; measured orders 1.08, 1.04 for N = 128 → 256 → 512 (→ 1 from above: the O(Δφ) term
    # has a small constant, so coarser N look steeper). Bound ±0.15 around 1.
    errs = _cooling_errors("exp-euler", [128, 256, 512])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(np.abs(orders - 1.0) < 0.15), orders
    # and at equal N the second-order scheme is far more accurate (measured ratio ≈ 80 at N = 128)
    assert _cooling_errors("exp-trapezoid", [128])[0] < 0.05 * errs[0]


# ------------------------------------------------------------------------------------------ eq. (4)

@pytest.mark.parametrize("theta_cold,phi_start", [(P.Mf, 1.0), (303.0, 0.5)])
def test_reverse_transformation_follows_eq4_and_recovers_exactly(theta_cold, phi_start):
    # Cool (in field-free strain E4_REF) to θ_cold, then heat. Eq. (4) integrates exactly to
    # e = e_start (e^{a0 φ} − 1)/(e^{a0 φ_start} − 1) (independent of the stress); at Θ ≥ Af, φ = 0 and the
    # phase strain is exactly zero (expm1(0) = 0, no round-off). Tolerance at intermediate φ: 1e-13 relative.
    cold = drive_strain(P, E4_REF, np.linspace(P.Ms, theta_cold, 9)[1:])
    assert cold.phi[0] == pytest.approx(phi_start, abs=1e-15)
    e_start = cold.e_ph[0].copy()
    state = cold
    other_strain = np.array([[-3e-3, 2e-3, 0.0, 0.0]])  # reverse branch must not depend on the stress
    for k, th in enumerate(np.linspace(theta_cold, P.Af + 10.0, 13)[1:]):
        state, _ = _step(P, state, th, E4_REF if k % 2 else other_strain)
        if 0.0 < state.phi[0] < phi_start:
            expected = niti.eq4_closed_form(P, e_start, cold.phi[0], state.phi[0])
            np.testing.assert_allclose(state.e_ph[0], expected, rtol=0, atol=1e-13 * np.abs(e_start).max())
        elif state.phi[0] == phi_start:
            np.testing.assert_array_equal(state.e_ph[0], e_start)  # no reverse yet (Θ below the branch)
    assert state.phi[0] == 0.0
    np.testing.assert_array_equal(state.e_ph, 0.0)


# ------------------------------------------------------------------------------------------ properties

@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(E=st.lists(st.floats(-5e-3, 5e-3), min_size=3, max_size=3),
       theta_cold=st.floats(P.Mf - 15.0, P.Ms + 5.0), n_cool=st.integers(1, 30), n_heat=st.integers(1, 30),
       kappa=st.sampled_from([0.0, 0.01, 0.05]), integrator=st.sampled_from(INTEGRATORS),
       jitter=st.lists(st.floats(0.0, 1.0), min_size=30, max_size=30))
def test_random_cycles_stay_physical_and_recover(E, theta_cold, n_cool, n_heat, kappa, integrator, jitter):
    # Random strain, cooling depth, unequal steps (random jitter), κ and integrator:
    # all quantities finite, φ ∈ [0, 1], φ non-decreasing on cooling and non-increasing on heating,
    # 0 < G* ≤ G(φ), and heating well above Af^σ (κ σ_i ≤ 0.05·|T| < 25 K here) restores φ = 0, e_ph = 0.
    p = NiTiParams(kappa=kappa)
    E4 = np.array([[E[0], E[1], 0.0, E[2]]])
    w = np.cumsum(np.asarray(jitter[:n_cool]) + 0.05)
    cool = p.Ms + 5.0 + (theta_cold - p.Ms - 5.0) * w / w[-1]
    state = niti.NiTiState.initial((1,))
    state, _ = _step(p, state, p.Ms + 5.0, E4, integrator)
    for th in cool:
        phi_prev = state.phi.copy()
        state, c = _step(p, state, th, E4, integrator)
        _, G = niti.reuss_moduli(p, c.phi)
        assert np.all(c.G > 0) and np.all(c.G <= G * (1 + 1e-15))
        assert np.all(state.phi >= phi_prev) and np.all((0.0 <= state.phi) & (state.phi <= 1.0))
        assert all(np.all(np.isfinite(v)) for v in (state.e_ph, state.S, state.sigma_i, state.phi))
    for th in np.linspace(theta_cold, p.Af + 60.0, n_heat + 1)[1:]:
        phi_prev = state.phi.copy()
        state, _ = _step(p, state, th, E4, integrator)
        assert np.all(state.phi <= phi_prev) and np.all(state.phi >= 0.0)
        assert all(np.all(np.isfinite(v)) for v in (state.e_ph, state.S, state.sigma_i))
    state, _ = _step(p, state, p.Af + 200.0, E4, integrator)  # surely above Af + κ σ_i
    assert state.phi[0] == 0.0
    np.testing.assert_array_equal(state.e_ph, 0.0)
