"""3-D forms: residual = gradient of the stored energy, tangent = derivative of the residual, dead magnetic loads.

Each law's energy density is written out here independently of the code under test (SVK: λ/2 (tr E)² + G E:E;
neo-Hooke: G/2 (I1 − 3) − G ln J + λ/2 (ln J)²; the NiTi step law: Hooke + prestress, λ*/2 (tr E)² + G* E:E + T0:E)
and integrated with the same quadrature; central differences of it must match the residual, and central
differences of the residual the tangent. Tiny meshes of both element types (hexahedra, tetrahedra).
"""
from __future__ import annotations

import numpy as np
import pytest
from skfem import CellBasis, ElementHex2, ElementTetP2, FacetBasis, LinearForm

from gripper_twin.fe import forms, forms3d, niti
from gripper_twin.fe.assembly import assemble_vector, make_group
from gripper_twin.fe.kinematics import from6, to6
from gripper_twin.fe.mesh3d import make_mesh3d
from gripper_twin.fe.params import Geometry, NiTiParams

GEO = Geometry(length=2.0, h_N=0.25, width=1.0)


def _group(element):
    from gripper_twin.fe.finger3d import ELEMENT_CLASSES, INTORDER
    mesh, _ = make_mesh3d(GEO, (2, 1, 1, 1), element)
    basis = CellBasis(mesh, ELEMENT_CLASSES[element](), intorder=INTORDER[element])
    return basis, forms3d.make_group3(basis, np.arange(mesh.t.shape[1]))


def _energy_density(law, k):
    E = k.E
    trE = np.trace(E, axis1=-2, axis2=-1)
    EE = np.sum(E * E, axis=(-2, -1))
    if isinstance(law, forms3d.Hooke3):
        w = 0.5 * law.lam * trE ** 2 + law.G * EE
        if law.S0 is not None:
            w = w + np.sum(law.S0 * E, axis=(-2, -1))
        return w
    C = np.matmul(np.swapaxes(k.F, -1, -2), k.F)
    lnJ = np.log(np.linalg.det(k.F))
    return 0.5 * law.G * (np.trace(C, axis1=-2, axis2=-1) - 3.0) - law.G * lnJ + 0.5 * law.lam * lnJ ** 2


def _niti_law(g, rng):
    """The frozen NiTi law of a forward-transformation step from a state with phase strain and stress."""
    p = NiTiParams()
    shape = g.W.shape
    st = niti.NiTiState.initial(shape, phi=0.3, ncomp=6)
    st.e_ph = 1e-3 * rng.standard_normal(shape + (6,))
    st.S = niti.deviator(10.0 * rng.standard_normal(shape + (6,)))
    c = niti.step_coefficients(p, st, 300.0)
    assert c.forward.all() and (c.w1 > 0).all()     # the step transforms: G* < G and a prestress
    return forms3d.Hooke3(c.lam, c.G, from6(c.T0))


@pytest.mark.parametrize("element", ["hex2", "hex20r", "tet2"])
@pytest.mark.parametrize("which", ["svk", "neohooke", "niti-step"])
def test_residual_is_energy_gradient_and_tangent_its_derivative(element, which):
    rng = np.random.default_rng(1)
    basis, g = _group(element)
    ndof = 3 * basis.N
    law = {"svk": lambda: forms3d.Hooke3(100.0, 1.0), "neohooke": lambda: forms3d.NeoHooke3(100.0, 1.0),
           "niti-step": lambda: _niti_law(g, rng)}[which]()
    u = 0.02 * rng.standard_normal(ndof)   # finite strains of a few %, det F > 0
    du = rng.standard_normal(ndof)

    def energy(v):
        return float(np.sum(g.W * _energy_density(law, forms3d.group_kinematics3(g, v))))

    def residual(v):
        (re, _), _ = forms3d.element_residual_tangent3(g, forms3d.group_kinematics3(g, v), law, want_tangent=False)
        return assemble_vector([g], [re], ndof)

    (re, _), ke = forms3d.element_residual_tangent3(g, forms3d.group_kinematics3(g, u), law)
    ke = ke.reshape(g.n_elements, 3 * g.dN.shape[2], -1)
    r = assemble_vector([g], [re], ndof)
    h = 1e-6
    fd_energy = (energy(u + h * du) - energy(u - h * du)) / (2 * h)
    assert r @ du == pytest.approx(fd_energy, rel=1e-7)
    fd_r = (residual(u + h * du) - residual(u - h * du)) / (2 * h)
    Kdu = assemble_vector([g], [np.einsum("emn,en->em", ke, du[g.edofs])], ndof)
    np.testing.assert_allclose(Kdu, fd_r, rtol=0, atol=1e-6 * np.abs(Kdu).max())
    np.testing.assert_allclose(ke, ke.transpose(0, 2, 1), rtol=0, atol=1e-12 * np.abs(ke).max())  # conservative


def test_small_strain_moduli_agree_with_hooke():
    # at u = 0 the neo-Hookean tangent is Hooke's (same λ, G); a uniaxial linearised check of the moduli
    basis, g = _group("hex2")
    k = forms3d.group_kinematics3(g, np.zeros(3 * basis.N))
    _, K_svk = forms3d.element_residual_tangent3(g, k, forms3d.Hooke3(100.0, 1.0))
    _, K_nh = forms3d.element_residual_tangent3(g, k, forms3d.NeoHooke3(100.0, 1.0))
    K_svk, K_nh = np.asarray(K_svk), np.asarray(K_nh)
    np.testing.assert_allclose(K_nh, K_svk, rtol=0, atol=1e-10 * np.abs(K_svk).max())


@pytest.mark.parametrize("element", ["hex2", "tet2"])
def test_zhao_load_is_the_end_face_traction_M_B(element):
    # NOTES: with M_r along the finger axis the dead Piola stress −B⊗M_r has the traction (B⊗M_r)n = B (M_r·n),
    # i.e. M·B per unit area along B on the end face x = l (and on the clamp face, where u is fixed), none on
    # the lateral faces. Compare with a facet-basis integral of that traction (field at 70°, in the x–y plane).
    geo = Geometry(length=2.0, h_N=0.0, width=1.0)
    mesh, _ = make_mesh3d(geo, (3, 1, 1, 1), element)
    el = ElementHex2() if element == "hex2" else ElementTetP2()
    basis = CellBasis(mesh, el, intorder=5 if element == "hex2" else 2)
    g = make_group(basis, np.arange(mesh.t.shape[1]))
    ndof = 3 * basis.N
    V = forms.dead_gradient_vectors(g, ndof)
    M, H = forms.magnetization_vector(0.275, 0.0, 3), 0.3 * np.array([np.cos(1.2), np.sin(1.2), 0.0])
    f = forms.magnetic_dead_load("zhao", V, M, H)
    fb = FacetBasis(mesh, el, facets=mesh.facets_satisfying(lambda x: np.isclose(x[0], geo.length)), intorder=4)
    scalar = LinearForm(lambda v, w: v).assemble(fb)
    expected = np.zeros(ndof)
    expected[0::3], expected[1::3] = 0.275 * H[0] * scalar, 0.275 * H[1] * scalar
    free = ~np.isclose(np.repeat(basis.doflocs[0], 3), 0.0)           # the clamp face carries −B M too
    np.testing.assert_allclose(f[free], expected[free], rtol=0, atol=1e-13)
    assert expected[1::3].sum() == pytest.approx(0.275 * H[1] * 0.5, rel=1e-12)   # M B × face area (h × w/2)


def test_linear_and_zhao_loads_share_the_torque_and_linear_is_its_antisymmetric_part():
    # For a rigid infinitesimal rotation about z, δu = ω e_z × X, both loads do the work of the body torque
    # (M_r × B)_z per unit volume; translations get the net force of zhao's end tractions (zero over a closed
    # magnet) and linear's (zero). The linear load is exactly the antisymmetric part: zhao minus its transpose-
    # tensor counterpart.
    basis, g = _group("hex2")
    ndof = 3 * basis.N
    V = forms.dead_gradient_vectors(make_group(basis, g.elements), ndof)   # (interleaved layout)
    M = forms.magnetization_vector(0.275, 0.4, 3)
    H = np.array([0.1, 0.25, 0.0])
    f_lin, f_zhao = (forms.magnetic_dead_load(k, V, M, H) for k in ("linear", "zhao"))
    x, y = basis.doflocs[0], basis.doflocs[1]
    rot = np.zeros(ndof)
    rot[0::3], rot[1::3] = -y, x
    vol = GEO.length * 1.0 * 0.5
    torque = M[0] * H[1] - M[1] * H[0]
    assert f_lin @ rot == pytest.approx(vol * torque, rel=1e-12)
    assert f_zhao @ rot == pytest.approx(vol * torque, rel=1e-12)
    for c in range(3):
        assert abs(f_lin[c::3].sum()) < 1e-14 and abs(f_zhao[c::3].sum()) < 1e-14
    f_sym = forms.magnetic_dead_load("zhao", V, H, M)        # (M⊗H):∇δu, the transposed tensor
    np.testing.assert_allclose(f_lin, 0.5 * (f_zhao - f_sym), rtol=0, atol=1e-15)


def test_six_component_niti_law_reduces_to_the_plane_strain_layout():
    # the same law on [xx, yy, zz, xy] and on [xx, yy, zz, xy, yz = 0, xz = 0] gives the same answers
    p = NiTiParams()
    rng = np.random.default_rng(3)
    e4 = 1e-3 * rng.standard_normal((5, 4))
    S4 = niti.deviator(20.0 * rng.standard_normal((5, 4)))
    pad = lambda a: np.concatenate([a, np.zeros(a.shape[:-1] + (2,))], axis=-1)  # noqa: E731
    s4, s6 = niti.NiTiState.initial((5,), 0.2), niti.NiTiState.initial((5,), 0.2, ncomp=6)
    s4.e_ph, s4.S, s6.e_ph, s6.S = e4, S4, pad(e4), pad(S4)
    c4, c6 = niti.step_coefficients(p, s4, 305.0), niti.step_coefficients(p, s6, 305.0)
    E4 = 1e-3 * rng.standard_normal((5, 4))
    n4, n6 = niti.finish_step(p, s4, c4, E4), niti.finish_step(p, s6, c6, pad(E4))
    np.testing.assert_allclose(pad(n4.e_ph), n6.e_ph, rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(n4.sigma_i, n6.sigma_i, rtol=1e-14)
    # and a 3-D shear enters the stress intensity like the in-plane one: σ_i of pure shear τ is √3 τ
    t = np.zeros(6)
    t[4] = 2.0
    assert niti.stress_intensity(t) == pytest.approx(2.0 * np.sqrt(3.0), rel=1e-14)
    assert np.allclose(to6(from6(pad(E4))), pad(E4))


def test_closed_form_smallest_eigenvalue_matches_lapack():
    from gripper_twin.fe.kinematics import sym3_min_eigenvalue
    rng = np.random.default_rng(5)
    A = rng.standard_normal((500, 3, 3))
    C = np.concatenate([A @ A.transpose(0, 2, 1), np.diag([1.0, 1.0, 3.0])[None], np.eye(3)[None] * 2.0])
    np.testing.assert_allclose(sym3_min_eigenvalue(C), np.linalg.eigvalsh(C)[:, 0], rtol=1e-7, atol=1e-12)
