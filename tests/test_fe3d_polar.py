"""The ``polar`` magnet in 3-D (gripper_twin.fe.polar3d): W = −H·(R M_r) with R the polar rotation of F.

Independent references: the polar rotation from SciPy (``scipy.linalg.polar``) for the energy; central differences
for the first and second derivatives; the 2-D definition (``mae.polar_magnetic_energy_derivatives``) for a
plane-strain F; Euler–Bernoulli and the tip-load elastica for a pure-MAE beam (as for ``linear`` / ``zhao`` in
tests/test_fe3d_physics.py); the 2-D polar finger for the 3-D one with u_z = 0 on its side faces (plane strain).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import polar
from scipy.spatial.transform import Rotation
from skfem import CellBasis

from gripper_twin.fe import Cantilever, Geometry, MAEParams, Model, Program, Segment, SolverSettings, forms3d
from gripper_twin.fe.analytic import magnetic_elastica, mae_young_poisson
from gripper_twin.fe.assembly import assemble_vector
from gripper_twin.fe.finger3d import ELEMENT_CLASSES, INTORDER, Finger3D
from gripper_twin.fe.mae import polar_magnetic_energy_derivatives
from gripper_twin.fe.mesh3d import make_mesh3d
from gripper_twin.fe.polar3d import PolarMagnet3, element_terms, polar_decomposition, stress_and_tangent
from gripper_twin.fe.program import LoadState

MAG = PolarMagnet3(M=np.array([0.3, 0.1, -0.2]), H=np.array([0.5, -0.4, 0.2]))
LAM = 1000.0
EI_NARROW = mae_young_poisson(LAM)[0] / 12.0     # per unit width, h = 1, Young's modulus E (narrow beam)


def _scipy_energy(F, mag):
    return -np.array([mag.H @ polar(f)[0] @ mag.M for f in F.reshape(-1, 3, 3)]).reshape(F.shape[:-2])


def test_pointwise_derivatives_against_scipy_energy_and_central_differences():
    rng = np.random.default_rng(0)
    F = np.eye(3) + 0.3 * rng.standard_normal((5, 3, 3))
    assert (np.linalg.det(F) > 0).all()
    P, A = stress_and_tangent(F, MAG)
    h = 1e-6
    for n in range(3):
        for k in range(3):
            d = np.zeros((3, 3))
            d[n, k] = h
            dW = (_scipy_energy(F + d, MAG) - _scipy_energy(F - d, MAG)) / (2 * h)
            assert np.allclose(P[:, n, k], dW, rtol=1e-6, atol=1e-9)
            dP = (stress_and_tangent(F + d, MAG, False)[0] - stress_and_tangent(F - d, MAG, False)[0]) / (2 * h)
            assert np.allclose(A[..., n, k], dP, rtol=1e-6, atol=1e-9)
    assert np.allclose(A, A.transpose(0, 3, 4, 1, 2), atol=1e-13)     # a Hessian: symmetric


def test_rotation_of_a_rigid_and_of_a_stretched_motion():
    Q = Rotation.from_rotvec([[0.3, -1.1, 0.7], [2.5, 0.2, 0.1]]).as_matrix()
    assert np.allclose(polar_decomposition(Q).R, Q, atol=1e-14)
    rng = np.random.default_rng(2)
    B = rng.standard_normal((2, 3, 3))
    U = np.eye(3) + 0.2 * (B + np.swapaxes(B, 1, 2))               # symmetric positive definite
    assert (np.linalg.eigvalsh(U) > 0).all()
    pk = polar_decomposition(Q @ U)
    assert np.allclose(pk.R, Q, atol=1e-12) and np.allclose(pk.U, U, atol=1e-12)


def test_plane_strain_F_gives_the_2d_polar_energy_derivatives():
    """For F = diag(F_2d, 1) and M_r, H in the plane, ∂W/∂F is the 2-D polar magnet's: W depends on
    a = F21 − F12, b = F11 + F22 (mae.polar_magnetic_energy_derivatives), so P11 = P22 = W_b, P21 = −P12 = W_a."""
    rng = np.random.default_rng(3)
    F2 = np.eye(2) + 0.4 * rng.standard_normal((6, 2, 2))
    F2 = F2[np.linalg.det(F2) > 0]
    F = np.zeros(F2.shape[:-2] + (3, 3))
    F[..., :2, :2], F[..., 2, 2] = F2, 1.0
    Mr, Hx, Hy = 0.7, 0.3, -0.45
    P, _ = stress_and_tangent(F, PolarMagnet3(M=np.array([Mr, 0.0, 0.0]), H=np.array([Hx, Hy, 0.0])), False)
    Wa, Wb, *_ = polar_magnetic_energy_derivatives(F2, Mr, Hx, Hy)
    assert np.allclose(P[..., 0, 0], Wb) and np.allclose(P[..., 1, 1], Wb)
    assert np.allclose(P[..., 1, 0], Wa) and np.allclose(P[..., 0, 1], -Wa)
    assert np.allclose(P[..., 2, :], 0.0) and np.allclose(P[..., :, 2], 0.0)


@pytest.mark.parametrize("element", ["hex20r", "tet2"])
def test_element_residual_is_the_energy_gradient_and_tangent_its_derivative(element):
    geo = Geometry(length=2.0, h_N=0.25, width=1.0)
    mesh, _ = make_mesh3d(geo, (2, 1, 1, 1), element)
    basis = CellBasis(mesh, ELEMENT_CLASSES[element](), intorder=INTORDER[element])
    g = forms3d.make_group3(basis, np.arange(mesh.t.shape[1]))
    ndof = 3 * basis.N
    rng = np.random.default_rng(1)
    u, du = 0.05 * rng.standard_normal(ndof), rng.standard_normal(ndof)

    def F_of(v):
        return forms3d.group_kinematics3(g, v).F

    def energy(v):
        return float(np.sum(g.W * _scipy_energy(F_of(v), MAG)))

    def residual(v):
        (re, _), _ = element_terms(g, F_of(v), MAG, want_tangent=False, want_abs=False)
        return assemble_vector([g], [re], ndof)

    (re, re_abs), ke = element_terms(g, F_of(u), MAG)
    r = assemble_vector([g], [re], ndof)
    h = 1e-6
    assert r @ du == pytest.approx((energy(u + h * du) - energy(u - h * du)) / (2 * h), rel=1e-7)
    fd_r = (residual(u + h * du) - residual(u - h * du)) / (2 * h)
    Kdu = assemble_vector([g], [np.einsum("emn,en->em", ke, du[g.edofs])], ndof)
    assert np.allclose(Kdu, fd_r, rtol=1e-6, atol=1e-8 * np.abs(fd_r).max())
    assert (re_abs >= np.abs(re) - 1e-15).all()


# ------------------------------------------------------------------------------------------ the finger


def _beam(magnetization, mesh=(20, 1, 2, 1)):
    m = Model(geometry=Geometry(length=20.0, h_N=0.0, width=1.0), mae=MAEParams(lam=LAM, Mr=1.0,
              magnetization=magnetization), solver=SolverSettings(dimension=3, mesh=mesh))
    return Finger3D(m)


def _field_on(f, H, steps=1):
    res = f.run(Program((Segment("on", steps, H=H, field_angle=90.0),), LoadState(H=0.0, field_angle=90.0)))
    return res.stages["on"]


def test_small_field_polar_linear_and_zhao_agree_to_first_order():
    # At small rotation R ≈ g + skew(∇u): the polar energy's gradient is the linear term's dead couple plus
    # O(|∇u|) (measured: polar = linear to 2e-10, zhao 0.1 % away: its different shear force); both on the
    # narrow beam's Euler–Bernoulli deflection with E within (−2 %, 0) (tests/test_fe3d_physics.py).
    H = 1e-6
    tip = {m: _field_on(_beam(m), H).tip_uy for m in ("polar", "linear", "zhao")}
    assert tip["polar"] == pytest.approx(tip["linear"], rel=1e-5)
    assert tip["polar"] == pytest.approx(tip["zhao"], rel=5e-3)
    err = tip["polar"] / (H * 20.0 ** 3 / (3.0 * EI_NARROW)) - 1.0
    assert -0.02 < err < 0.0, err


@pytest.mark.slow
def test_large_field_polar_is_the_tip_load_elastica():
    # An inextensible, unsheared strip with M_r along its axis: R M_r = F M_r, so the polar and Zhao energies
    # coincide and the polar finger is the tip-load elastica (α = 3, θ = 56°). Measured: y −0.7 %, θ −0.4 %,
    # x/L +0.0024 (the same extensibility / clamp effects as zhao: −0.6 %, −0.45 %); bounds as for zhao.
    alpha, L = 3.0, 20.0
    rec = _field_on(_beam("polar"), alpha * EI_NARROW / L ** 2, steps=3)
    x_e, y_e, th_e = magnetic_elastica(alpha)
    assert rec.tip_uy / L == pytest.approx(y_e, rel=0.02)
    assert rec.tip_rotation == pytest.approx(th_e, rel=0.02)
    assert abs((L + rec.tip_ux) / L - x_e) < 0.01


@pytest.mark.slow
def test_side_faces_held_in_z_give_the_2d_polar_finger():
    # u_z = 0 on both side faces: plane strain. The paper's bilayer (h_N = 0.1, λ = 100), polar magnet, field
    # 0 → 0.2 at 313 K (tip rotation ≈ 20°, where polar and linear differ), against the 2-D polar finger on
    # xfine; the linear magnet's check (tests/test_fe3d_physics.py) holds 1 % on this 3-D mesh.
    prog = Program((Segment("on", 2, H=0.2),))
    mae = MAEParams(magnetization="polar")
    w2 = Cantilever(Model(geometry=Geometry(length=10.0, h_N=0.1), mae=mae,
                          solver=SolverSettings(mesh="xfine"))).run(prog).stages["on"]
    f3 = Finger3D(Model(geometry=Geometry(length=10.0, h_N=0.1, width=0.5), mae=mae,
                        solver=SolverSettings(dimension=3, mesh=(20, 2, 3, 1))), side_uz=True)
    w3 = f3.run(prog).stages["on"]
    assert w3.tip_uy == pytest.approx(w2.tip_uy, rel=0.01)
    assert w3.tip_rotation == pytest.approx(w2.tip_rotation, rel=0.01)
    assert math.degrees(w2.tip_rotation) > 10.0
