"""The mixed (u, p) neo-Hookean MAE in 3-D (gripper_twin/fe/mixed3d.py).

The condensed energy is written out here independently of the code under test: ∫ [G/2 (I1 − 3) − G ln J] dV
+ λ/2 ∫ (Π ln J)² dV with Π the element-wise L2 projection onto the pressure space (a weighted least-squares
fit per element); the uniaxial closed form of the compressible neo-Hookean law is solved here by bisection.
"""
from __future__ import annotations

import numpy as np
import pytest
from skfem import CellBasis

from gripper_twin.errors import ParameterError
from gripper_twin.fe import Geometry, MAEParams, Model, Program, Segment, SolverSettings, forms3d, mixed3d
from gripper_twin.fe.analytic import mae_young_poisson
from gripper_twin.fe.assembly import assemble_vector
from gripper_twin.fe.finger3d import ELEMENT_CLASSES, INTORDER, Finger3D
from gripper_twin.fe.mesh3d import make_mesh3d
from gripper_twin.fe.program import LoadState

GEO = Geometry(length=2.0, h_N=0.25, width=1.0)


def _group(element, mesh=(2, 1, 1, 1), geo=GEO):
    m, _ = make_mesh3d(geo, mesh, element)
    basis = CellBasis(m, ELEMENT_CLASSES[element](), intorder=INTORDER[element])
    return basis, forms3d.make_group3(basis, np.arange(m.t.shape[1]))


def _condensed_energy(g, X, F, lam, G, space, simplex, law="neohooke"):
    """∫ W_G dV + λ/2 ∫ (Π m)² dV with m = ln J (neo-Hooke, W_G = G/2 (I1 − 3) − G ln J) or tr E (SVK,
    W_G = G E:E), Π by weighted least squares per element (independent of mixed3d)."""
    C = np.matmul(np.swapaxes(F, -1, -2), F)
    if law == "neohooke":
        lnJ = np.log(np.linalg.det(F))
        wG = 0.5 * G * (np.trace(C, axis1=-2, axis2=-1) - 3.0) - G * lnJ
    else:
        E = 0.5 * (C - np.eye(3))
        lnJ = np.trace(E, axis1=-2, axis2=-1)          # (the measure m)
        wG = G * np.sum(E * E, axis=(-2, -1))
    cols = [np.ones(X.shape[1])]
    if space == "p1":
        cols += list(X if simplex else 2.0 * X - 1.0)
    A = np.stack(cols, axis=1)                                 # (nq, n_p)
    total = float(np.sum(g.W * wG))
    for e in range(F.shape[0]):
        sw = np.sqrt(g.W[e])
        c, *_ = np.linalg.lstsq(sw[:, None] * A, sw * lnJ[e], rcond=None)
        total += 0.5 * lam * float(np.sum(g.W[e] * (A @ c) ** 2))
    return total


@pytest.mark.parametrize("element, space, which", [("hex20r", "p1", "neohooke"), ("hex20r", "p0", "neohooke"),
                                                   ("hex2", "p1", "neohooke"), ("tet2", "p0", "neohooke"),
                                                   ("hex20r", "p1", "svk"), ("tet2", "p0", "svk")])
def test_condensed_residual_is_the_energy_gradient_and_tangent_its_derivative(element, space, which):
    rng = np.random.default_rng(2)
    basis, g = _group(element)
    ndof = 3 * basis.N
    lam, G = 1000.0, 1.0
    simplex = element == "tet2"
    cls = mixed3d.MixedNeoHooke3 if which == "neohooke" else mixed3d.MixedSVK3
    law = cls.for_group(g, basis.X, lam, G, space, simplex=simplex)
    u = 0.02 * rng.standard_normal(ndof)
    du = rng.standard_normal(ndof)

    def kin(v):
        return forms3d.group_kinematics3(g, v)

    def energy(v):
        return _condensed_energy(g, basis.X, kin(v).F, lam, G, space, simplex, which)

    def residual(v):
        k = kin(v)
        (re, _), _ = law.element_terms(g, k.F, k.detF, want_tangent=False)
        return assemble_vector([g], [re], ndof)

    k = kin(u)
    (re, _), ke = law.element_terms(g, k.F, k.detF)
    law.stop()                              # outside a load step: the tangent at p = p̂ (the exact Hessian)
    r = assemble_vector([g], [re], ndof)
    h = 1e-6
    assert r @ du == pytest.approx((energy(u + h * du) - energy(u - h * du)) / (2 * h), rel=1e-7)
    fd_r = (residual(u + h * du) - residual(u - h * du)) / (2 * h)
    Kdu = assemble_vector([g], [np.einsum("emn,en->em", ke, du[g.edofs])], ndof)
    assert np.linalg.norm(Kdu - fd_r) <= 1e-6 * np.linalg.norm(fd_r)
    assert np.abs(ke - ke.transpose(0, 2, 1)).max() <= 1e-12 * np.abs(ke).max()


def test_newton_pressure_is_the_linear_update_of_the_last_tangent_assembly():
    # (M3): after a tangent assembly at u0, the pressure at u0 + ε du is p̂(u0) + λ M⁻¹ Bᵀ ε du, which differs
    # from the projection p̂(u0 + ε du) by O(ε²); a residual-only call does not move the linearisation point
    rng = np.random.default_rng(3)
    basis, g = _group("hex20r")
    law = mixed3d.MixedNeoHooke3.for_group(g, basis.X, 1000.0, 1.0)
    u0 = 0.02 * rng.standard_normal(3 * basis.N)
    du = rng.standard_normal(3 * basis.N)
    k0 = forms3d.group_kinematics3(g, u0)
    errs = []
    for eps in (1e-4, 5e-5):
        law.start(k0.F, k0.detF, g)
        k1 = forms3d.group_kinematics3(g, u0 + eps * du)
        law.element_terms(g, k1.F, k1.detF, want_tangent=False)      # (a predictor's residual)
        p_it = law.iterate_pressure(g, k1.F, law.projected_pressure(g, k1.F, k1.detF))
        dp = law.projected_pressure(g, k1.F, k1.detF) - law.projected_pressure(g, k0.F, k0.detF)
        errs.append(np.abs(p_it - law.projected_pressure(g, k1.F, k1.detF)).max() / np.abs(dp).max())
    law.stop()
    assert errs[0] < 1e-2 and errs[1] / errs[0] == pytest.approx(0.5, rel=0.05)   # relative error O(ε)


def _uniaxial_closed_form(stretch, lam, G):
    """Lateral stretch and nominal stress P11 of W = G/2 (I1 − 3) − G ln J + λ/2 (ln J)² in uniaxial tension
    (P22 = P33 = 0: G (l2 − 1/l2) + λ ln(stretch l2²)/l2 = 0), by bisection."""
    def p22(l2):
        return G * (l2 - 1.0 / l2) + lam * np.log(stretch * l2 * l2) / l2
    lo, hi = 0.5, 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if p22(mid) < 0.0 else (lo, mid)
    l2 = 0.5 * (lo + hi)
    J = stretch * l2 * l2
    return l2, G * (stretch - 1.0 / stretch) + lam * np.log(J) / stretch


def _uniaxial_svk(stretch, lam, G):
    """SVK (S = λ tr E g + 2G E) in uniaxial tension: S22 = 0 gives E22 = −λ E11 / (2 (λ + G)), S11 = Y E11
    with Y = G (3λ + 2G)/(λ + G); returns the lateral stretch and P11 = stretch · S11."""
    E11 = 0.5 * (stretch ** 2 - 1.0)
    E22 = -lam * E11 / (2.0 * (lam + G))
    return np.sqrt(1.0 + 2.0 * E22), stretch * G * (3.0 * lam + 2.0 * G) / (lam + G) * E11


@pytest.mark.parametrize("lam, which", [(10.0, "neohooke"), (1000.0, "neohooke"), (1000.0, "svk")])
def test_uniaxial_stretch_patch_matches_the_closed_form(lam, which):
    # a 2 × 1 × 1 block of hex20r, u_x = 0 / (s − 1) L on x = 0 / L, symmetry u_y = 0 on y = 0, u_z = 0 on
    # z = 0, other faces free: Newton (condensed tangent, Newton pressure) in 10 load steps to the homogeneous state
    s, G = 1.3, 1.0
    geo = Geometry(length=2.0, h_N=0.0, width=1.0)
    basis, g = _group("hex20r", (2, 1, 1, 1), geo)
    law = (mixed3d.MixedNeoHooke3 if which == "neohooke" else mixed3d.MixedSVK3).for_group(g, basis.X, lam, G)
    d = basis.doflocs
    ndof = 3 * basis.N
    fixed = np.zeros(ndof, dtype=bool)
    u = np.zeros(ndof)
    for comp, mask, val in ((0, np.isclose(d[0], 0.0), 0.0), (0, np.isclose(d[0], 2.0), (s - 1.0) * 2.0),
                            (1, np.isclose(d[1], 0.0), 0.0), (2, np.isclose(d[2], 0.0), 0.0)):
        fixed[3 * np.flatnonzero(mask) + comp] = True
        u[3 * np.flatnonzero(mask) + comp] = val
    free = ~fixed
    rows = g.edofs[:, :, None].repeat(g.edofs.shape[1], 2)
    target = u.copy()
    u = np.zeros(ndof)
    for step in range(1, 11):          # 10 load steps, each: start at the converged state, Newton, stop
        k0 = forms3d.group_kinematics3(g, u)
        law.start(k0.F, k0.detF, g)
        u[fixed] = step / 10.0 * target[fixed]
        for _ in range(30):
            k = forms3d.group_kinematics3(g, u)
            (re, _), ke = law.element_terms(g, k.F, k.detF)
            r = assemble_vector([g], [re], ndof)
            if np.linalg.norm(r[free]) < 1e-11 * lam:
                break
            K = np.zeros((ndof, ndof))
            np.add.at(K, (rows, rows.transpose(0, 2, 1)), ke)
            u[free] -= np.linalg.solve(K[np.ix_(free, free)], r[free])
        law.stop()
    l2, P11 = (_uniaxial_closed_form if which == "neohooke" else _uniaxial_svk)(s, lam, G)
    assert np.linalg.norm(r[free]) < 1e-11 * lam
    top = np.isclose(d[1], 1.0)
    assert u[3 * np.flatnonzero(top) + 1] + 1.0 == pytest.approx(np.full(top.sum(), l2), rel=1e-10)
    end = 3 * np.flatnonzero(np.isclose(d[0], 2.0))
    assert r[end].sum() == pytest.approx(P11 * 0.5, rel=1e-9)   # reaction = P11 × the (1 × ½) face


# ------------------------------------------------------------------------------------------ the finger

def _finger(lam, formulation, mesh, length=20.0, width=1.0, law="neohooke", magnetization="zhao", **kw):
    m = Model(geometry=Geometry(length=length, h_N=0.0, width=width),
              mae=MAEParams(lam=lam, Mr=1.0, law=law, magnetization=magnetization),
              solver=SolverSettings(dimension=3, mesh=mesh, formulation=formulation))
    return Finger3D(m, **kw)


def _field(f, H, steps):
    return f.run(Program((Segment("on", steps, H=H, field_angle=90.0),), LoadState(H=0.0, field_angle=90.0)))


def test_narrow_beam_at_lambda_1e3_matches_euler_bernoulli_with_E():
    # w = h, L = 20 h, small field (linear response), λ/G = 10³: E = G (3λ + 2G)/(λ + G) = 2.999 G. As for the
    # displacement formulation (test_fe3d_physics), the clamp's boundary layer stiffens by O(h/L) ≈ −1 %, and
    # zhao's end force adds ~0.1 % shear deflection: −2 % < error < 0. The tangent stays positive definite.
    lam, L, H = 1000.0, 20.0, 1e-6
    EI = mae_young_poisson(lam)[0] / 12.0
    res = _field(_finger(lam, "mixed", (40, 1, 2, 1)), H, 1)
    err = res.stages["on"].tip_uy / (H * L ** 3 / (3.0 * EI)) - 1.0
    assert -0.02 < err < 0.0, err
    assert all(r.negative_pivots == 0 for r in res.history)


def test_mixed_and_displacement_agree_at_moderate_lambda():
    # λ/G = 10, a large deflection (zhao, α = 2, θ_tip ≈ 45°) on (20, 1, 2, 1), hex20r: the two formulations
    # discretise the same law; they differ by less than the displacement formulation changes from (10, 1, 1, 1)
    # to (20, 1, 2, 1) (its discretisation error there is at least that change's order)
    lam, L = 10.0, 20.0
    H = 2.0 * mae_young_poisson(lam)[0] / 12.0 / L ** 2
    tips = {}
    for form, mesh in (("mixed", (20, 1, 2, 1)), ("displacement", (20, 1, 2, 1)), ("displacement", (10, 1, 1, 1))):
        rec = _field(_finger(lam, form, mesh), H, 3).stages["on"]
        tips[form, mesh] = np.array([rec.tip_uy, rec.tip_rotation])
    disp, mixed, coarse = tips["displacement", (20, 1, 2, 1)], tips["mixed", (20, 1, 2, 1)], tips["displacement", (10, 1, 1, 1)]
    assert np.all(np.abs(mixed - disp) < np.abs(coarse - disp))
    assert np.all(np.abs(mixed / disp - 1.0) < 5e-3)


def test_mixed_newton_needs_fewer_iterations_at_lambda_1e3():
    # the reason the formulation exists (README): at λ/G = 10³ the displacement Newton's tangent sees the
    # volumetric error of a linearised rotation as λ-sized pressures; the mixed one carries the linear pressure
    # update. Same coarse beam and path (zhao, α = 3 in 4 steps): fewer iterations and no more cuts, same tip.
    lam, L = 1000.0, 20.0
    H = 3.0 * mae_young_poisson(lam)[0] / 12.0 / L ** 2
    runs = {form: _field(_finger(lam, form, (10, 1, 1, 1)), H, 4) for form in ("mixed", "displacement")}
    assert runs["mixed"].newton_iterations < 0.7 * runs["displacement"].newton_iterations
    assert runs["mixed"].cuts <= runs["displacement"].cuts
    a, b = runs["mixed"].stages["on"], runs["displacement"].stages["on"]
    assert a.tip_rotation == pytest.approx(b.tip_rotation, rel=0.02)


def test_mixed_newton_takes_alpha_5_in_one_step_and_refuses_alpha_10_in_one_line():
    # the step the displacement formulation cannot take without cuts (α = 2 in one step, test_fe3d_physics):
    # the mixed one takes α = 5 (θ_tip ≈ 70°) in one step, on the tip-load elastica within 2 % (measured y −0.3 %,
    # θ −0.25 %); α = 10 in one step inverts an element at the first iterate: the one-line ConvergenceError
    from gripper_twin.errors import ConvergenceError
    from gripper_twin.fe.analytic import magnetic_elastica

    lam, L = 1000.0, 20.0
    EI = mae_young_poisson(lam)[0] / 12.0

    def finger():
        m = Model(geometry=Geometry(length=L, h_N=0.0, width=1.0),
                  mae=MAEParams(lam=lam, Mr=1.0, law="neohooke", magnetization="zhao"),
                  solver=SolverSettings(dimension=3, mesh=(12, 1, 2, 1), max_cuts=0, formulation="mixed"))
        return Finger3D(m)

    rec = _field(finger(), 5.0 * EI / L ** 2, 1).stages["on"]
    _, y_e, th_e = magnetic_elastica(5.0)
    assert rec.tip_uy / L == pytest.approx(y_e, rel=0.02)
    assert rec.tip_rotation == pytest.approx(th_e, rel=0.02)
    with pytest.raises(ConvergenceError) as ei:
        _field(finger(), 10.0 * EI / L ** 2, 1)
    msg = str(ei.value)
    assert "\n" not in msg and "segment 'on'" in msg and "inverted element" in msg


def test_formulation_settings_are_validated_in_one_line():
    with pytest.raises(ParameterError, match=r"^formulation = 'hybrid'; allowed: 'auto', 'displacement', 'mixed'$"):
        SolverSettings(dimension=3, formulation="hybrid")
    with pytest.raises(ParameterError, match="3-D finger only"):
        SolverSettings(formulation="mixed")
    with pytest.raises(ParameterError, match="pressure = 'p2'; allowed"):
        _finger(1000.0, "mixed", (4, 1, 1, 1), length=4.0, pressure="p2")
    with pytest.raises(ParameterError, match="mixed formulation only"):
        _finger(1000.0, "displacement", (4, 1, 1, 1), length=4.0, pressure="p0")


def test_auto_formulation_is_mixed_for_the_neohookean_mae_only():
    # the default (README: measured faster at equal accuracy for the neo-Hookean MAE; the SVK paper finger
    # keeps the displacement formulation)
    assert SolverSettings().formulation == "auto"
    assert _finger(1000.0, "auto", (4, 1, 1, 1), length=4.0).formulation == "mixed"
    f = _finger(1000.0, "auto", (4, 1, 1, 1), length=4.0, law="svk")
    assert f.formulation == "displacement" and f.mixed is None
    assert _finger(1000.0, "mixed", (4, 1, 1, 1), length=4.0, law="svk").mixed is not None


def test_model_file_key_solver_formulation(tmp_path):
    from gripper_twin.model_file import model_from_tables, model_to_tables
    from gripper_twin.units import Scales

    tables = {"geometry": {"length_mm": 50.0, "thickness_mm": 5.0, "niti_thickness_mm": 0.0, "width_mm": 10.0},
              "mae": {"shear_modulus_kPa": 100.0, "lame_kPa": 1e5, "remanent_magnetization_kA_m": 100.0,
                      "law": "neohooke"},
              "solver": {"dimension": 3, "formulation": "mixed"}}
    mf = model_from_tables(tables)
    assert mf.model.solver.formulation == "mixed"
    assert model_to_tables(mf.model, Scales(G_MAE_Pa=1e5, h_m=5e-3))["solver"]["formulation"] == "mixed"
    bad = {**tables, "solver": {"dimension": 3, "formulation": "mixd"}}
    with pytest.raises(ParameterError) as ei:
        model_from_tables(bad)
    msg = str(ei.value)
    assert "\n" not in msg and "solver.formulation = 'mixd'" in msg and "'auto', 'displacement', 'mixed'" in msg


def test_mixed_with_the_lagged_krylov_solver_matches_the_direct_one():
    # the condensed tangent is symmetric positive definite: CG preconditioned by an earlier factorisation
    # converges to the direct path's states (Newton tolerance), with exact inertia at the converged states
    lam, L = 1000.0, 20.0
    H = 2.0 * mae_young_poisson(lam)[0] / 12.0 / L ** 2
    recs = {lin: _field(_finger(lam, "mixed", (10, 1, 1, 1), linear=lin), H, 2) for lin in ("direct", "krylov")}
    a, b = recs["direct"].stages["on"], recs["krylov"].stages["on"]
    assert b.tip_uy == pytest.approx(a.tip_uy, rel=1e-7) and b.tip_rotation == pytest.approx(a.tip_rotation, rel=1e-7)
    assert all(r.negative_pivots == 0 for r in recs["krylov"].history)
