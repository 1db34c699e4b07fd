"""The element residual is the gradient of the stored energy, and the assembled tangent is its derivative.

These hold for every law the solver assembles (paper's SVK MAE, the NiTi step law with prestress, the
neo-Hookean MAE, the polar magnet), checked by central differences at a large random deformation
(|∇u| ~ 0.1) on a coarse P2 mesh. Central differences have an O(ε²) truncation error; with ε = 1e-6 the
agreement is limited by round-off (≈ 1e-8 relative here), so the tolerance is 1e-6.
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.fe import Cantilever, Geometry, MAEParams, Model, NiTiParams, SolverSettings
from gripper_twin.fe import forms, kinematics as kin, niti
from gripper_twin.fe.assembly import ReducedScatter
from gripper_twin.fe.program import LoadState

MODELS = {
    "svk": MAEParams(),
    "neo-hooke": MAEParams(law="neohooke"),
    "polar": MAEParams(magnetization="polar"),
}


def _setup(mae: MAEParams, theta=309.0):
    m = Model(Geometry(length=4.0, h_N=0.2), NiTiParams(), mae, SolverSettings(mesh="coarse"))
    c = Cantilever(m)
    rng = np.random.default_rng(1)
    x = c.basis.doflocs
    # a smooth large deformation (bending + stretch) plus a small random part
    u = np.zeros(c.ndof)
    u[0::2] = 0.05 * x[0] * x[1] - 0.02 * x[0] ** 2 / 4.0
    u[1::2] = 0.08 * x[0] ** 2 / 4.0 + 0.03 * x[1]
    u += 1e-3 * rng.standard_normal(c.ndof)
    state = c.initial_state()
    # a NiTi state that has already transformed part-way (nonzero phase strain and stress history)
    state.niti.e_ph[..., 0] = 2e-3
    state.niti.e_ph[..., 3] = -1e-3
    state.niti.S[..., 0] = 0.5
    state.niti.phi[:] = 0.2
    load = LoadState(H=0.1, field_angle=60.0, Theta=theta)
    coeffs = niti.step_coefficients(m.niti, state.niti, load.Theta)
    return c, u, c.laws(coeffs, load), rng


def _energy(c, u, laws):
    """Stored energy Σ_q W ψ(E) (+ the polar magnet's energy) of the laws that have one (Hooke, neo-Hooke)."""
    total = 0.0
    for g, law, magnet in laws:
        k = forms.group_kinematics(g, u)
        E = k.E
        tr = E[..., 0, 0] + E[..., 1, 1]
        EE = E[..., 0, 0] ** 2 + E[..., 1, 1] ** 2 + 2 * E[..., 0, 1] ** 2
        if isinstance(law, forms.Hooke):
            psi = 0.5 * law.lam * tr ** 2 + law.G * EE
            if law.S0 is not None:
                psi = psi + law.S0[..., 0] * E[..., 0, 0] + law.S0[..., 1] * E[..., 1, 1] + 2 * law.S0[..., 2] * E[..., 0, 1]
        else:
            C = np.einsum("...ki,...kj->...ij", k.F, k.F)
            lnJ = np.log(k.detF)
            psi = 0.5 * law.G * (C[..., 0, 0] + C[..., 1, 1] - 2.0) - law.G * lnJ + 0.5 * law.lam * lnJ ** 2
        if magnet is not None:
            a = k.F[..., 1, 0] - k.F[..., 0, 1]
            b = k.F[..., 0, 0] + k.F[..., 1, 1]
            r = np.hypot(a, b)
            psi = psi - magnet.Mr * (magnet.Hx * b / r + magnet.Hy * a / r)
        total += float(np.sum(psi * g.W))
    return total


def _internal_force(c, u, laws):
    r, _, _ = c.residual_and_tangent(u, laws, np.zeros(c.ndof), None)
    return r


@pytest.mark.parametrize("name", list(MODELS))
def test_residual_is_energy_gradient(name):
    c, u, laws, rng = _setup(MODELS[name])
    f = _internal_force(c, u, laws)
    for _ in range(3):
        v = rng.standard_normal(c.ndof)
        eps = 1e-6
        dW = (_energy(c, u + eps * v, laws) - _energy(c, u - eps * v, laws)) / (2 * eps)
        assert dW == pytest.approx(float(f @ v), rel=1e-6, abs=1e-9 * np.abs(f).sum())


@pytest.mark.parametrize("name", list(MODELS))
def test_tangent_is_residual_derivative(name):
    c, u, laws, rng = _setup(MODELS[name])
    free = np.ones(c.ndof, dtype=bool)
    free[c.clamp_dofs] = False
    for upper in (False, True):
        sc = ReducedScatter(c.groups, free, upper=upper)
        _, K, _ = c.residual_and_tangent(u, laws, np.zeros(c.ndof), sc)
        if upper:
            K = K + K.T - np.diag(K.diagonal())
        for _ in range(2):
            v = np.zeros(c.ndof)
            v[sc.free] = rng.standard_normal(sc.nfree)
            eps = 1e-6
            fd = (_internal_force(c, u + eps * v, laws) - _internal_force(c, u - eps * v, laws))[sc.free] / (2 * eps)
            Kv = np.asarray(K @ v[sc.free]).ravel()
            assert np.linalg.norm(Kv - fd) <= 1e-6 * np.linalg.norm(fd)


def test_hooke_tangent_equals_strain_matrix_form():
    """The B-free Hooke tangent (forms.hooke_material_tangent) equals Σ_q W Bᵀ D B formed with B."""
    from gripper_twin.fe.mae import hooke_voigt_tangent

    c, u, laws, _ = _setup(MODELS["svk"])
    for g, law, _ in laws:
        k = forms.group_kinematics(g, u)
        ne, nq, nb, _ = g.dN.shape
        coef = np.zeros((ne, 4, nq, 3))
        ke = forms.hooke_material_tangent(g, k.F, law.lam, law.G, coef)
        R = np.matmul(coef.reshape(ne, 4, nq * 3), g.grad_products).reshape(ne, 4, nb, nb)
        ke4 = ke.reshape(ne, nb, 2, nb, 2)
        ke4[:, :, 0, :, 0] += R[:, 0]
        ke4[:, :, 1, :, 1] += R[:, 1]
        ke4[:, :, 0, :, 1] += R[:, 2]
        ke4[:, :, 1, :, 0] += R[:, 2]
        B = kin.strain_matrix(k.F, g.dN)
        D = hooke_voigt_tangent(law.lam, law.G)
        ref = np.einsum("eqvm,eqvw,eqwn,eq->emn", B, np.broadcast_to(D, (ne, nq, 3, 3)), B, g.W)
        assert np.abs(ke - ref).max() <= 1e-12 * np.abs(ref).max()


def test_affine_kernel_equals_strain_matrix_form():
    """The component-first Hooke kernel on affine groups (reference gradients × a 2×2 map per element) gives
    the residual Σ_q W Bᵀ S and the tangent Σ_q W (Bᵀ D B + ∇N S ∇Nᵀ ⊗ I) formed with B from the physical
    gradients, to round-off; the kinematics equal Hu = Σ_a u_a ⊗ ∇N_a."""
    from gripper_twin.fe.assembly import ElementGroup
    from gripper_twin.fe.mae import hooke_voigt_tangent

    c, u, laws, _ = _setup(MODELS["svk"])
    for g, law, _ in laws:
        assert g.affine is not None
        ne, nq, nb, _ = g.dN.shape
        k = forms.group_kinematics(g, u)
        Hu = np.einsum("eai,eqaj->eqij", u[g.edofs].reshape(ne, nb, 2), g.dN)
        assert np.abs(k.F - Hu - np.eye(2)).max() <= 1e-13 * (1.0 + np.abs(Hu).max())
        (re, re_abs), ke = forms.element_residual_tangent(g, k, law, None)
        assert ke.shape in ((ne, 2 * nb, 2 * nb), (ne, nb, 2, nb, 2))
        ke = np.reshape(ke, (ne, 2 * nb, 2 * nb))
        B = kin.strain_matrix(k.F, g.dN)
        S, _ = forms.mae.svk_stress(k.E, law.lam, law.G)
        S = S + (law.S0 if law.S0 is not None else 0.0)
        D = np.broadcast_to(hooke_voigt_tangent(law.lam, law.G), (ne, nq, 3, 3))
        r_ref = np.einsum("eqvm,eqv,eq->em", B, S, g.W)
        S2 = np.stack([np.stack([S[..., 0], S[..., 2]], -1), np.stack([S[..., 2], S[..., 1]], -1)], -2)
        geo = np.einsum("eqaj,eqjl,eqbl,eq->eab", g.dN, S2, g.dN, g.W)
        k_ref = np.einsum("eqvm,eqvw,eqwn,eq->emn", B, D, B, g.W)
        k_ref.reshape(ne, nb, 2, nb, 2)[:, :, 0, :, 0] += geo
        k_ref.reshape(ne, nb, 2, nb, 2)[:, :, 1, :, 1] += geo
        assert np.abs(re - r_ref).max() <= 1e-12 * np.abs(re_abs).max()
        assert np.abs(ke - k_ref).max() <= 1e-12 * np.abs(k_ref).max()
    # a group whose gradients are not one reference set times a 2×2 map per element is not affine
    g = laws[0][0]
    dN = g.dN.copy()
    dN[1, 0, 1, 0] += 1e-3 * np.abs(dN).max()
    assert ElementGroup(g.elements, dN, g.W, g.edofs, g.xq).affine is None
