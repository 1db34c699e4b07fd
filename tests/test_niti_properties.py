"""Property-based tests of the NiTi material-point update over the whole valid parameter range.

gripper_twin.fe.niti.step_coefficients / finish_step, driven by random strain and temperature histories at
several quadrature points at once, for random NiTiParams (any valid moduli, Poisson ratio, transformation
temperatures, κ, β, a0, c0 — not only the paper's; the temperatures obey Mf < Ms ≤ Af, Mf ≤ As < Af,
which NiTiParams enforces). Properties:
  * everything stays finite, 0 ≤ φ ≤ 1, the step's effective moduli satisfy 0 < G* ≤ G(φ) and K* > 0;
  * heating above Af^σ = Af + κ·σ_i after any history gives φ = 0 and exactly zero phase strain;
  * for κ = 0, heating at fixed strain only shrinks the phase strain (eq. 4: e = e0·r with 0 ≤ r ≤ 1).
Units: moduli and stresses in G_MAE, temperatures in K.
"""
from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gripper_twin.fe import niti
from gripper_twin.fe.params import NiTiParams

N_POINTS = 3
SETTINGS = dict(max_examples=80, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@st.composite
def niti_params(draw, kappa=None):
    # valid temperatures: Mf < Ms, As < Af, Mf <= As and Ms <= Af (the heating branch above the cooling one)
    Mf = draw(st.floats(150.0, 400.0))
    Ms = Mf + draw(st.floats(0.5, 80.0))
    As = Mf + draw(st.floats(0.0, 80.0))
    Af = max(As + draw(st.floats(0.5, 80.0)), Ms + draw(st.floats(0.0, 20.0)))
    return NiTiParams(
        E_A=draw(st.floats(1e2, 1e6)), E_M=draw(st.floats(1e2, 1e6)), nu=draw(st.floats(-0.5, 0.49)),
        Mf=Mf, Ms=Ms, As=As, Af=Af,
        kappa=draw(st.floats(0.0, 0.1)) if kappa is None else kappa,
        beta=draw(st.floats(-0.01, 0.01)), a0=draw(st.floats(0.01, 5.0)), c0=draw(st.floats(0.0, 2e-3)))


strain = st.lists(st.floats(-0.03, 0.03), min_size=3 * N_POINTS, max_size=3 * N_POINTS)


def _E4(v):
    a = np.asarray(v, dtype=float).reshape(N_POINTS, 3)
    return np.stack([a[:, 0], a[:, 1], np.zeros(N_POINTS), a[:, 2]], axis=-1)


def _step(p, state, theta, E4, integrator):
    c = niti.step_coefficients(p, state, theta, integrator)
    return niti.finish_step(p, state, c, E4), c


def _assert_physical(p, state, c):
    for name, v in state.__dict__.items():
        if v.dtype.kind == "f":
            assert np.all(np.isfinite(v)), name
    assert np.all((state.phi >= 0.0) & (state.phi <= 1.0))
    _, G = niti.reuss_moduli(p, c.phi)
    assert np.all(c.G > 0.0) and np.all(c.G <= G * (1.0 + 1e-12))
    assert np.all(c.lam + 2.0 * c.G / 3.0 > 0.0)  # bulk modulus is untouched by eq. (3)'s deviatoric coupling


def _heat_above_af(p, state, E4, integrator):
    # Af^σ = Af + κ·σ_i with the lagged σ_i of the state (see step_coefficients)
    theta = p.Af + p.kappa * float(state.sigma_i.max()) + 1.0
    return _step(p, state, theta, E4, integrator)


@settings(**SETTINGS)
@given(p=niti_params(), strains=st.lists(strain, min_size=1, max_size=12),
       thetas=st.lists(st.floats(100.0, 600.0), min_size=1, max_size=12),
       integrator=st.sampled_from(["exp-trapezoid", "exp-euler"]))
def test_any_history_stays_physical_and_heating_above_af_recovers(p, strains, thetas, integrator):
    state = niti.NiTiState.initial((N_POINTS,))
    E4 = _E4(strains[0])
    for k, theta in enumerate(thetas):
        E4 = _E4(strains[k % len(strains)])
        state, c = _step(p, state, theta, E4, integrator)
        _assert_physical(p, state, c)
    state, c = _heat_above_af(p, state, E4, integrator)
    _assert_physical(p, state, c)
    np.testing.assert_array_equal(state.phi, 0.0)
    np.testing.assert_array_equal(state.e_ph, 0.0)


@settings(**SETTINGS)
@given(p=niti_params(), e=strain, depth=st.floats(0.0, 1.2), n_cool=st.integers(1, 25),
       n_heat=st.integers(1, 25), integrator=st.sampled_from(["exp-trapezoid", "exp-euler"]))
def test_cooling_then_heating_recovers_at_af(p, e, depth, n_cool, n_heat, integrator):
    # cool from above Ms to a random depth (up to 20 % past Mf^σ), then heat in n_heat steps to above Af^σ
    E4 = _E4(e)
    state, _ = _step(p, niti.NiTiState.initial((N_POINTS,)), p.Ms + 1.0, E4, integrator)
    shift = p.kappa * float(state.sigma_i.max())
    theta_cold = p.Ms + shift - depth * (p.Ms - p.Mf)
    for theta in np.linspace(p.Ms + 1.0, theta_cold, n_cool + 1)[1:]:
        phi_prev = state.phi.copy()
        state, c = _step(p, state, theta, E4, integrator)
        _assert_physical(p, state, c)
        if p.kappa == 0.0:
            assert np.all(state.phi >= phi_prev)
    for theta in np.linspace(theta_cold, p.Af, n_heat + 1)[1:]:
        state, c = _step(p, state, theta, E4, integrator)
        _assert_physical(p, state, c)
    state, c = _heat_above_af(p, state, E4, integrator)
    np.testing.assert_array_equal(state.phi, 0.0)
    np.testing.assert_array_equal(state.e_ph, 0.0)


@settings(**SETTINGS)
@given(p=niti_params(kappa=0.0), e=strain, theta_cold=st.floats(0.0, 1.0), n_heat=st.integers(1, 20))
def test_heating_only_shrinks_the_phase_strain_without_kappa(p, e, theta_cold, n_heat):
    E4 = _E4(e)
    state, _ = _step(p, niti.NiTiState.initial((N_POINTS,)), p.Ms + 1.0, E4, "exp-trapezoid")
    cold = p.Mf + theta_cold * (p.Ms - p.Mf)
    state, _ = _step(p, state, cold, E4, "exp-trapezoid")
    e_prev = state.e_ph.copy()
    for theta in np.linspace(cold, p.Af + 5.0, n_heat + 1)[1:]:
        phi_prev = state.phi.copy()
        state, c = _step(p, state, theta, E4, "exp-trapezoid")
        _assert_physical(p, state, c)
        assert np.all(state.phi <= phi_prev)
        # same direction, no larger: e = r·e0 with 0 <= r <= 1 (eq. 4 integrated exactly)
        assert np.all(np.abs(state.e_ph) <= np.abs(e_prev) * (1 + 1e-12) + 1e-300)
        assert np.all(state.e_ph * e_prev >= 0.0)
        e_prev = state.e_ph.copy()
    np.testing.assert_array_equal(state.e_ph, 0.0)
