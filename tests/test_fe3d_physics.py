"""Physics checks of the 3-D finger (gripper_twin.fe.finger3d) against closed forms and the 2-D model.

Dimensionless units (h = 1, G_MAE = 1). Small meshes (a few s each), the default element (20-node hexahedra, 2×2×2 Gauss points; the fully
integrated 20- and 27-node ones measured within 0.5 % of it); every tolerance says where it comes from.
The narrow-beam references use Young's modulus E = G(3λ + 2G)/(λ + G) (not the plane-strain E/(1 − ν²)).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.fe import (Cantilever, Geometry, MAEParams, Model, NiTiParams, Program, Segment, SolverSettings,
                             paper_program)
from gripper_twin.fe.analytic import bimetal_curvature, mae_young_poisson, magnetic_elastica
from gripper_twin.fe.finger3d import Finger3D, make_finger
from gripper_twin.fe.program import LoadState

LAM = 1000.0                              # λ/G = 10³ (nearly incompressible, ν = 0.4995)
E_NARROW, _ = mae_young_poisson(LAM)      # 2.999
EI_NARROW = E_NARROW / 12.0               # per unit width, h = 1


def finger(length=20.0, h_N=0.0, width=1.0, mesh=(40, 1, 2, 1), niti=None, element="hex20r", half=True,
           side_uz=False, **mae):
    mae = {"lam": LAM, "Mr": 1.0, **mae}
    m = Model(geometry=Geometry(length=length, h_N=h_N, width=width), niti=niti or NiTiParams(),
              mae=MAEParams(**mae), solver=SolverSettings(dimension=3, mesh=mesh))
    return Finger3D(m, element=element, half=half, side_uz=side_uz)


def field_on(f, H, angle=90.0, steps=1):
    res = f.run(Program((Segment("on", steps, H=H, field_angle=angle),), LoadState(H=0.0, field_angle=angle)))
    return res.stages["on"], res


# ------------------------------------------------------------------------------------------ narrow limit

@pytest.mark.parametrize("magnetization", ["linear", "zhao"])
def test_narrow_pure_mae_beam_small_field_matches_euler_bernoulli_with_E(magnetization):
    # width = thickness, L = 20, H = 1e-6 (α = c A L²/EI = 1.6e-3: linear). w(L) = c h L³/(3 EI) with EI = E h³/12
    # per unit width. Expected: the clamp (u = 0 on the end face) suppresses the Poisson contraction of the
    # nearly incompressible MAE in a boundary layer ~h, a stiffening O(h/L) (2-D: −0.9 % at this L); measured
    # −1.1 % / −1.0 % here, −1.0 % with hex27 on (80, 1, 2, 1), the same at λ/G = 10⁴ and 10⁵ (no volumetric
    # locking); zhao's
    # tip force adds the shear deflection E h²/(8 κ G L²) ≈ 0.1 %. So −2 % < error < 0.
    H = 1e-6
    rec, _ = field_on(finger(magnetization=magnetization), H)
    err = rec.tip_uy / (H * 20.0 ** 3 / (3.0 * EI_NARROW)) - 1.0
    assert -0.02 < err < 0.0, err


def test_zhao_large_field_matches_the_tip_load_elastica():
    # Zhao's energy is a dead end-face force M B h w along B: the tip-load elastica, α = P L²/EI = c L² A/EI.
    # α = 3 (tip rotation 56°). Measured: y −0.6 %, θ −0.45 %, x/L +0.0026 (extensibility, shear, clamp layer);
    # bounds 2 % on y and θ, 0.01 on x/L.
    alpha, L = 3.0, 20.0
    rec, _ = field_on(finger(mesh=(20, 1, 2, 1), magnetization="zhao"), alpha * EI_NARROW / L ** 2, steps=3)
    x_e, y_e, th_e = magnetic_elastica(alpha)
    assert rec.tip_uy / L == pytest.approx(y_e, rel=0.02)
    assert rec.tip_rotation == pytest.approx(th_e, rel=0.02)
    assert abs((L + rec.tip_ux) / L - x_e) < 0.01


def test_linear_and_zhao_agree_at_small_rotation_and_mr_angle_rotates_the_magnetization():
    # Same moment; they differ in shear force only (linear: half the end force plus surface shears), ≈ 0.1 %
    # of the deflection at L/h = 20 (measured 0.1 %). The linear term depends on skew(H⊗M) = M × H only, so
    # M_r along y with H along −x gives exactly the same load as M_r along x with H along y; for zhao it moves
    # the traction to the top and bottom faces (same moment; measured −0.2 %).
    H = 1e-6
    base = {m: field_on(finger(mesh=(20, 1, 2, 1), magnetization=m), H)[0].tip_uy for m in ("linear", "zhao")}
    assert base["zhao"] == pytest.approx(base["linear"], rel=0.005)
    lin_y, _ = field_on(finger(mesh=(20, 1, 2, 1), magnetization="linear", Mr_angle=math.pi / 2), H, angle=180.0)
    assert lin_y.tip_uy == pytest.approx(base["linear"], rel=1e-9)
    zhao_y, _ = field_on(finger(mesh=(20, 1, 2, 1), magnetization="zhao", Mr_angle=math.pi / 2), H, angle=180.0)
    assert zhao_y.tip_uy == pytest.approx(base["zhao"], rel=0.005)


# ------------------------------------------------------------------------------------------ plane strain

def test_side_faces_held_in_z_give_the_plane_strain_model():
    # u_z = 0 on both side faces: plane strain. Paper bilayer (h_N = 0.1, λ = 100), field 0 → 0.1 at 313 K.
    # The 2-D reference on its finest converging mesh (xfine, 19 762 dofs; its own mesh error ≈ 0.05 %:
    # fine → xfine +0.05 %). The 3-D mesh (20, 2, 3, 1) is 0.22 % below it, (28, 2, 4, 1) 0.11 % (with full
    # integration 0.65 % and 0.38 %): bound 1 %, and the finer 3-D mesh must be closer.
    prog = Program((Segment("on", 1, H=0.1),))
    ref = Cantilever(Model(geometry=Geometry(length=10.0, h_N=0.1), solver=SolverSettings(mesh="xfine"))).run(prog)
    w2 = ref.stages["on"].tip_uy

    def w3(mesh):
        f = Finger3D(Model(geometry=Geometry(length=10.0, h_N=0.1, width=0.5),
                           solver=SolverSettings(dimension=3, mesh=mesh)), side_uz=True)
        return f.run(prog).stages["on"].tip_uy

    coarse, finer = w3((20, 2, 3, 1)), w3((28, 2, 4, 1))
    assert coarse == pytest.approx(w2, rel=0.01)
    assert abs(finer - w2) < abs(coarse - w2)


def test_half_model_equals_the_full_width_model():
    # The symmetry plane u_z = 0 at mid-width is exact for loads in the x–y plane: the full-width mesh (the
    # half mesh mirrored) must give the same tip to Newton's tolerance. Bilayer, zhao, field at 60°.
    kw = dict(length=6.0, h_N=0.2, width=2.0, mesh=(6, 1, 2, 2), magnetization="zhao", lam=100.0, Mr=0.275)
    a, _ = field_on(finger(**kw), 0.3, angle=60.0, steps=2)
    b, _ = field_on(finger(half=False, **kw), 0.3, angle=60.0, steps=2)
    for k in ("tip_ux", "tip_uy", "tip_rotation"):
        assert getattr(b, k) == pytest.approx(getattr(a, k), rel=1e-7, abs=1e-10)


# ------------------------------------------------------------------------------------------ bimetal

@pytest.mark.parametrize("side_uz", [False, True], ids=["narrow", "plane-strain"])
def test_zero_field_cooling_matches_timoshenko_bimetal(side_uz):
    # Cooling 313 → 293 K at H = 0 (φ: 0 → 1). With c0 = 0, eq. (3) reads de/dφ = a0 e + β g: the phase strain is
    # the isotropic eigenstrain ε* = β (e^{a0} − 1)/a0 = 1.68e-3 (each normal component) in the NiTi only.
    # Timoshenko: κ from (ε*, m = h_N/h_MAE, n = E_N/E_MAE), narrow: E and ε*; plane strain: E/(1 − ν²) and
    # (1 + ν) ε*. Equal Poisson's ratios (0.3, MAE λ = 1.5) so that no lateral mismatch enters; NiTi E = 30
    # (n = 11.5). Small deflection (κL ≈ 5e-3). Measured: deflection +0.9 % / +0.1 %, rotation −0.6 % / −1.0 %
    # (the clamp layer, O(h/L): +0.6 % at L = 20); bound 2 %.
    p = NiTiParams(c0=0.0, E_A=30.0, E_M=30.0)
    eps = p.beta * math.expm1(p.a0) / p.a0
    E_mae, nu_mae = mae_young_poisson(1.5)
    assert nu_mae == pytest.approx(p.nu)
    L = 10.0
    f = finger(length=L, h_N=0.1, mesh=(20, 2, 3, 1), niti=p, lam=1.5, side_uz=side_uz)
    rec = f.run(Program((Segment("cool", 2, Theta=293.0),), LoadState(H=0.0, Theta=313.0))).stages["cool"]
    assert rec.mean_phase_fraction == pytest.approx(1.0)
    k = bimetal_curvature(0.1, 0.9, p.E_M, E_mae, eps * (1.0 + p.nu) if side_uz else eps)
    assert rec.tip_uy == pytest.approx(k * L ** 2 / 2.0, rel=0.02)
    assert rec.tip_rotation == pytest.approx(k * L, rel=0.02)


# ------------------------------------------------------------------------------------------ symmetry

@pytest.mark.parametrize("magnetization", ["linear", "zhao"])
def test_reversed_field_mirrors_the_pure_mae_finger(magnetization):
    # Pure MAE on a mesh symmetric about y = ½: the reversed field gives the mirror image, u_y(−H)(x, 1−y, z) =
    # −u_y(H)(x, y, z), u_x and u_z mirrored. Moderate field (rotation ≈ 30°: nonlinear). Tolerance: Newton's.
    f = finger(length=8.0, mesh=(8, 1, 2, 1), magnetization=magnetization)
    H = 1.0 * EI_NARROW / 8.0 ** 2
    _, rp = field_on(f, H, steps=2)
    _, rm = field_on(f, -H, steps=2)
    locs = f.basis.doflocs.T
    key = {(round(x, 9), round(y, 9), round(z, 9)): i for i, (x, y, z) in enumerate(locs)}
    perm = np.array([key[(round(x, 9), round(1.0 - y, 9), round(z, 9))] for x, y, z in locs])
    up, um = rp.final_state.u, rm.final_state.u
    scale = np.abs(up).max()
    assert scale > 1.0
    for c, sign in ((0, 1.0), (1, -1.0), (2, 1.0)):
        np.testing.assert_allclose(um[c::3][perm], sign * up[c::3], rtol=0, atol=1e-8 * scale)
    assert rm.stages["on"].tip_rotation == pytest.approx(-rp.stages["on"].tip_rotation, abs=1e-9)


# ------------------------------------------------------------------------------------------ program, refusals

def test_paper_program_in_3d_heats_back_to_the_initial_shape():
    # The paper's program with heating on a coarse 3-D mesh: the stages order as in 2-D (cooling in the field
    # deflects more, removing the field keeps most of it) and full reverse transformation (eq. 4) restores the
    # straight finger (to Newton's tolerance, 1e-6 of the deflection).
    f = Finger3D(Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh="coarse")))
    res = f.run(paper_program(H=0.1, steps=2, field_steps=1, heat=True))
    s = res.stages
    assert 0.0 < s["field_on"].tip_uy < s["field_off"].tip_uy < s["cooled"].tip_uy
    assert abs(s["heated"].tip_uy) < 1e-6 * s["cooled"].tip_uy
    assert res.history[-1].negative_pivots == 0
    assert set(res.reactions) == set(s)
    assert res.fields.points.shape[1] == 2 and len(res.fields.triangles) > 0


def test_make_finger_and_refusals():
    assert isinstance(make_finger(Model()), Cantilever) and not isinstance(make_finger(Model()), Finger3D)
    m3 = Model(geometry=Geometry(width=2.0), solver=SolverSettings(dimension=3, mesh="coarse"))
    assert isinstance(make_finger(m3), Finger3D)
    with pytest.raises(ParameterError, match="width"):
        Finger3D(Model(solver=SolverSettings(dimension=3, mesh="coarse")))
    with pytest.raises(ParameterError, match="order"):
        Finger3D(Model(geometry=Geometry(width=2.0), solver=SolverSettings(dimension=3, mesh="coarse", order=1)))
    with pytest.raises(ParameterError, match="nz"):
        SolverSettings(dimension=3, mesh=(10, 1, 2, 3, 4))
    # a 2-D (nx, nN, nM) in 3-D: nz = 1 up to w = 2 h, growing like sqrt(w/2h) (the levels' rule): 2 at w = 8
    f = Finger3D(Model(geometry=Geometry(length=4.0, width=8.0), solver=SolverSettings(dimension=3, mesh=(4, 1, 1))))
    assert f.mesh_spec.nz == 2
    with pytest.raises(ParameterError, match="element"):
        Finger3D(m3, element="hex8")
    with pytest.raises(ParameterError, match="3-D finger only"):
        make_finger(Model(), element="tet2")


def test_a_step_that_cannot_converge_is_refused_with_the_2d_message():
    # α = 2 in one step without step cuts: the first Newton iterate (the linear solution) rotates the strip by
    # ~40° without the matching shortening, which λ/G = 10³ turns into an inverted element: a ConvergenceError
    # in one line naming the segment, the cause and its (x, y, z), as in 2-D (measured ~2 s). The displacement
    # formulation: the mixed one (the neo-Hookean default) converges this step (tests/test_fe3d_mixed.py)
    from gripper_twin.errors import ConvergenceError
    f = Finger3D(Model(geometry=Geometry(length=20.0, h_N=0.0, width=1.0),
                       mae=MAEParams(lam=LAM, Mr=1.0, magnetization="zhao", law="neohooke"),
                       solver=SolverSettings(dimension=3, mesh=(12, 1, 2, 1), max_cuts=0,
                                             formulation="displacement")))
    with pytest.raises(ConvergenceError) as ei:
        field_on(f, 2.0 * EI_NARROW / 20.0 ** 2)
    msg = str(ei.value)
    assert "\n" not in msg and "segment 'on'" in msg and "inverted element" in msg and "(x, y, z) =" in msg
    assert len(ei.value.where) == 3


def test_tip_compliance_of_the_narrow_beam_from_the_3d_tangent():
    # response.tip_compliance on the 3-D finger at rest: per unit width, C_yy = L³/(3EI) + L/(κ G h) (Timoshenko,
    # κ = 5/6) and C_θθ = L/(EI), EI = E h³/12 (narrow, E). L = 20: shear adds 0.6 % to C_yy; the clamp layer
    # stiffens by ~1 % (as in the field test): bounds 3 %.
    from gripper_twin.fe.response import tip_compliance
    f = finger()
    C = tip_compliance(f, f.initial_state())
    L = 20.0
    assert C[1, 1] == pytest.approx(L ** 3 / (3 * EI_NARROW) + L / (5.0 / 6.0), rel=0.03)
    assert C[2, 2] == pytest.approx(L / EI_NARROW, rel=0.03)
    # Maxwell–Betti holds for the work-conjugate measures (face-averaged u_y and rotation); the probed midpoint
    # and chord differ from them by the end face's warping: measured 2.6e-4
    assert C[1, 2] == pytest.approx(C[2, 1], rel=1e-3)


@pytest.mark.parametrize("mesh,h_N", [((1, 1, 1, 1), 0.0), ((3, 1, 1, 1), 0.2)])
def test_reduced_integration_has_no_zero_energy_mode(mesh, h_N):
    # 2×2×2 Gauss points on the 20-node hexahedron (the default) could admit spurious (hourglass) modes; the
    # clamped tangent at rest must stay positive definite with its smallest eigenvalue of the order of the
    # fully integrated element's (measured ratios 0.38 and 0.77; a spurious mode would give ~1e-16 of the largest)
    from gripper_twin.fe.program import LoadState as LS
    ev = {}
    for el in ("hex20r", "hex20"):
        f = Finger3D(Model(geometry=Geometry(length=4.0, h_N=h_N, width=1.0),
                           solver=SolverSettings(dimension=3, mesh=mesh, linear_solver="superlu")), element=el)
        st = f.initial_state()
        from gripper_twin.fe import niti
        coeffs = niti.step_coefficients(f.model.niti, st.niti, 313.0) if f.g_niti.n_elements else None
        sc = f.scatter(f.constraints(None, st.u))
        _, K, _ = f.residual_and_tangent(st.u, f.laws(coeffs, LS()), np.zeros(f.ndof), sc, want_noise=False)
        Kd = K.toarray()
        if sc.upper:
            Kd = Kd + Kd.T - np.diag(np.diag(Kd))
        e = np.linalg.eigvalsh(Kd)
        ev[el] = e[0] / e[-1]
    assert ev["hex20r"] > 0.1 * ev["hex20"] > 0.0


def test_blocked_force_of_a_pure_zhao_magnet_is_M_B_h_per_width():
    # zhao's load is the end-face traction M B along B; holding the end face where it is (straight finger, no
    # field before) and ramping B along y, the face carries exactly that force: M·B·h per unit width
    # (f̄ = Mr·H̄), whatever the elastic response — a dead load reacted entirely at the held face (the clamp takes
    # none of it, the finger does not move). Via grip.grip_force on the 3-D finger, H_program = 0.
    from gripper_twin.fe.grip import grip_force
    m = Model(geometry=Geometry(length=6.0, h_N=0.0, width=1.0), mae=MAEParams(magnetization="zhao"),
              solver=SolverSettings(dimension=3, mesh=(6, 1, 1, 1)))
    g = grip_force(m, H_program=0.0, H_grip=0.05, steps=1)
    assert g.fy == pytest.approx(MAEParams().Mr * 0.05, rel=1e-9)
    assert abs(g.fx) < 1e-12
