"""Physics checks of the FE cantilever (gripper_twin.fe.solver) against known solutions.

Dimensionless units: h = 1 (total thickness), G_MAE = 1; the magnetic body couple per unit volume is
c = M̄r·H̄y with M̄r = 0.275. Meshes are coarse (each case < ~3 s on one core); every tolerance says
where its number comes from.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from skfem import FacetBasis, LinearForm

from gripper_twin.fe import (Cantilever, Geometry, MAEParams, Model, NiTiParams, Program, Segment,
                             SolverSettings, paper_program)
from gripper_twin.fe.analytic import (bilayer_bending_stiffness, composite_beam_tip_deflection_under_couple,
                                      composite_beam_tip_rotation_under_couple, mae_young_poisson,
                                      magnetic_elastica)

MR = MAEParams().Mr                      # 0.275
E_MAE, NU_MAE = mae_young_poisson(100.0, 1.0)   # 2.990, 0.4950
EI_MAE, _ = bilayer_bending_stiffness(0.0, 1.0, 0.3, E_MAE, NU_MAE)   # E'h³/12 = 0.3301
SOFT_NITI = NiTiParams(E_A=30.0, E_M=10.0)      # moduli of the order of the MAE's (plane strain 33 vs 4)

# Corner-singularity exponent of the clamped/free 90° corner (plane strain): u ~ r^λ with
# 1 + κ² + 2κ cos(λπ) = 4λ², κ = 3 − 4ν (Williams 1952). For the MAE (ν = 0.495) λ = 0.597, so the
# error of a goal functional such as the tip deflection decays no faster than h^{2λ} ≈ h^1.19 asymptotically.
KAPPA_MAE = 3.0 - 4.0 * NU_MAE


def _williams_lambda(kappa):
    from scipy.optimize import brentq
    return brentq(lambda lam: 1 + kappa ** 2 + 2 * kappa * math.cos(lam * math.pi) - 4 * lam ** 2, 0.3, 0.99)


def model(length=10.0, h_N=0.1, niti=None, mesh="coarse", **solver):
    return Model(Geometry(length=length, h_N=h_N), niti or NiTiParams(), MAEParams(),
                 SolverSettings(mesh=mesh, **solver))


def field_on(cl: Cantilever, H, steps=1):
    """Ramp the field 0 → H along +y at 313 K (austenite, no transformation); return the final record."""
    res = cl.run(Program((Segment("on", steps, H=H),)))
    return res.stages["on"], res


# ------------------------------------------------------------------------------------------ (a) load vector

def traction_equivalent(cl: Cantilever) -> np.ndarray:
    """½(−n_y, n_x) per unit c integrated over the MAE boundary (interleaved dofs), by skfem facet bases.

    Divergence theorem: ∫_Ω δω dV = ½∫_Ω (∂_x δu_y − ∂_y δu_x) dV = ½∮ (n_x δu_y − n_y δu_x) ds. The MAE
    boundary is the MAE part of the outer boundary (outward normals) plus, for h_N > 0, the interface
    y = h_N, whose normal out of the MAE is −y: there the traction is (½, 0).
    """
    mesh, elem = cl.mesh, cl.basis.elem
    is_mae = np.zeros(mesh.t.shape[1], dtype=bool)
    is_mae[cl.g_mae.elements] = True
    f2t = mesh.f2t
    bnd = mesh.boundary_facets()
    outer = bnd[is_mae[f2t[0, bnd]]]
    inner = np.flatnonzero(f2t[1] >= 0)
    iface = inner[is_mae[f2t[0, inner]] != is_mae[f2t[1, inner]]]

    @LinearForm
    def tx(v, w):
        return -0.5 * w.n[1] * v

    @LinearForm
    def ty(v, w):
        return 0.5 * w.n[0] * v

    @LinearForm
    def half(v, w):
        return 0.5 * v

    f = np.zeros(cl.ndof)
    fb = FacetBasis(mesh, elem, facets=outer, intorder=4)
    f[0::2] += tx.assemble(fb)
    f[1::2] += ty.assemble(fb)
    if iface.size:
        assert np.allclose(mesh.p[1, mesh.facets[:, iface]], cl.model.geometry.h_N)
        f[0::2] += half.assemble(FacetBasis(mesh, elem, facets=iface, intorder=4))
    return f


@pytest.mark.parametrize("h_N,order,pattern", [(0.0, 2, "diag"), (0.1, 2, "diag"), (0.3, 1, "diag"), (0.1, 2, "x")])
def test_magnetic_dead_load_equals_boundary_tractions(h_N, order, pattern):
    cl = Cantilever(model(length=4.0, h_N=h_N, mesh=(8, 2, 3), order=order, pattern=pattern))
    f_vol = cl.omega_vector
    f_bnd = traction_equivalent(cl)
    # both sides integrate polynomials exactly (gradients of P2 are P1; facet rule of order 4), so they agree
    # to round-off: 1e-13 relative to the largest entry
    np.testing.assert_allclose(f_vol, f_bnd, rtol=0, atol=1e-13 * np.abs(f_vol).max())
    # a pure couple: no net force, and its work on the rigid rotation δu = (−y, x) (δω = 1) is the MAE area
    x, y = cl.basis.doflocs
    assert abs(f_vol[0::2].sum()) < 1e-13 and abs(f_vol[1::2].sum()) < 1e-13
    assert f_vol[0::2] @ (-y) + f_vol[1::2] @ x == pytest.approx(4.0 * (1.0 - h_N), rel=1e-13)


# ------------------------------------------------------------------------------------------ (b) Euler–Bernoulli

@pytest.mark.parametrize("h_N,niti,mesh", [(0.0, NiTiParams(), (120, 2, 4)), (0.3, SOFT_NITI, (120, 3, 5))],
                         ids=["pure-MAE", "bilayer-soft-NiTi"])
def test_small_field_tip_deflection_matches_composite_euler_bernoulli(h_N, niti, mesh):
    # Slender (L = 30) cantilever, H = 1e-4 (α = mL²/EI ≈ 0.07: geometric nonlinearity changes y by
    # ≈ α²/9 < 0.1 %). Beam reference: transformed section with plane-strain moduli, w(L) = mL³/(3EI).
    # Expected differences: transverse shear: none for a distributed couple in beam theory (V = 0; in the
    # continuum the load acts as surface tractions whose shear part gives ≈ 0.6 (h/L)² < 0.1 %); the clamp
    # (u = 0 on the whole end face) suppresses the Poisson contraction (ν_MAE ≈ 0.5) in a boundary layer
    # of length ~h, a relative stiffening O(h/L): measured −1.1 %, −0.67 %, −0.39 % for L = 15, 30, 60;
    # P2 discretisation error at this mesh ≈ 0.1–0.3 %. Measured here: −0.67 % (pure MAE), −0.77 % (bilayer).
    # So the FE must be slightly stiffer than EB, by less than 2 %.
    L, H = 30.0, 1e-4
    cl = Cantilever(model(length=L, h_N=h_N, niti=niti, mesh=mesh))
    rec, _ = field_on(cl, H)
    c = MR * H
    w = composite_beam_tip_deflection_under_couple(L, c, h_N, niti.E_A, niti.nu, E_MAE, NU_MAE)
    th = composite_beam_tip_rotation_under_couple(L, c, h_N, niti.E_A, niti.nu, E_MAE, NU_MAE)
    err = rec.tip_uy / w - 1.0
    assert -0.02 < err < 0.0, err
    # tip rotation (chord of the end face) vs mL²/(2EI): measured −0.49 % / −0.54 %, same bound
    assert -0.02 < rec.tip_rotation / th - 1.0 < 0.0
    # axial displacement of the end-face midpoint (y = ½): rotation about the neutral axis y_n,
    # −θ(½ − y_n) (zero for h_N = 0), plus the second-order shortening of an inextensible beam,
    # −½∫ w'² dx = −(3/5) w(L)²/L (w' = m(Lx − x²/2)/EI). Measured ratios 1.002 (pure MAE), 0.998
    # (bilayer); bound 3 % (nonlinear terms of relative size α², clamp layer).
    _, yn = bilayer_bending_stiffness(h_N, niti.E_A, niti.nu, E_MAE, NU_MAE)
    ux_beam = -rec.tip_rotation * (0.5 - yn) - 0.6 * rec.tip_uy ** 2 / L
    assert rec.tip_ux == pytest.approx(ux_beam, rel=0.03)


def test_fe_approaches_beam_theory_with_slenderness():
    # The clamp boundary-layer error is O(h/L): halving the slenderness must roughly double it
    # (measured −1.13 % at L = 15, −0.67 % at L = 30 with 4 cells per h along x; ratio 1.7).
    errs = []
    for L in (15.0, 30.0):
        H = 1e-4 * (30.0 / L) ** 2   # same α
        rec, _ = field_on(Cantilever(model(length=L, h_N=0.0, mesh=(int(4 * L), 2, 4))), H)
        w = composite_beam_tip_deflection_under_couple(L, MR * H, 0.0, 1.0, 0.3, E_MAE, NU_MAE)
        errs.append(rec.tip_uy / w - 1.0)
    assert errs[0] < errs[1] < 0.0
    assert 1.3 < errs[0] / errs[1] < 2.5, errs


# ------------------------------------------------------------------------------------------ (c) elastica

@pytest.mark.parametrize("alpha,steps", [(3.0, 4), (5.0, 6)])
def test_large_rotation_matches_magnetic_elastica(alpha, steps):
    # Pure MAE, L = 30 h, field chosen so that α = c A L²/EI (EI plane strain, A = h): tip rotations
    # of 56° and 70°. Differences from the inextensible elastica: axial stretch and shear of the SVK strip
    # (max bending strain κh/2 ≈ 4 %), and the linearised R rotates M_r exactly only without stretch;
    # plus the clamp layer O(h/L) as in the small-field test. Measured: y/L −0.56 % / −0.43 %, θ −0.33 % /
    # −0.21 %, x/L +0.0022 / +0.0025 (absolute). Bounds (≈ 3× the measured): 1.5 % relative on y, 1 % on
    # θ, 0.01 on x/L.
    L = 30.0
    H = alpha * EI_MAE / (L ** 2 * MR)
    cl = Cantilever(model(length=L, h_N=0.0, mesh=(60, 1, 3)))
    rec, res = field_on(cl, H, steps=steps)
    x_e, y_e, th_e = magnetic_elastica(alpha)
    x_fe, y_fe = (L + rec.tip_ux) / L, rec.tip_uy / L     # end-face midpoint = centreline (y = h/2)
    assert y_fe == pytest.approx(y_e, rel=0.015)
    assert rec.tip_rotation == pytest.approx(th_e, rel=0.01)
    assert abs(x_fe - x_e) < 0.01
    # still far from the SVK compressive instability (stretch 1/√3 = 0.577): measured min stretch ≥ 0.93
    assert rec.min_stretch_mae > 0.85


# ------------------------------------------------------------------------------------------ (d) symmetry

def _mirror_permutation(cl):
    """Scalar dof i at (x, y) ↦ dof at (x, 1 − y) (the 'x' pattern mesh of a pure MAE strip is mirror-symmetric)."""
    locs = cl.basis.doflocs.T
    key = {(round(x, 9), round(y, 9)): i for i, (x, y) in enumerate(locs)}
    return np.array([key[(round(x, 9), round(1.0 - y, 9))] for x, y in locs])


def test_reversed_field_mirrors_the_pure_mae_cantilever():
    # h_N = 0 on the mirror-symmetric mesh: reflecting y ↦ 1 − y maps the problem with +H onto the
    # problem with −H, also at large rotation (H = 0.05: tip rotation ≈ 80°). So u_x(−H)(x, 1−y) = u_x(H)(x, y)
    # and u_y(−H)(x, 1−y) = −u_y(H)(x, y). Tolerance: Newton tolerance (rtol 1e-9 on residual) and
    # round-off; measured 4e-15 absolute on |u| ≈ 7. Bound 1e-9 absolute.
    kw = dict(length=10.0, h_N=0.0, mesh=(20, 2, 2), pattern="x")
    cl_p, cl_m = Cantilever(model(**kw)), Cantilever(model(**kw))
    _, rp = field_on(cl_p, 0.05, steps=2)
    _, rm = field_on(cl_m, -0.05, steps=2)
    up, um = rp.final_state.u, rm.final_state.u
    perm = _mirror_permutation(cl_p)
    np.testing.assert_allclose(um[0::2][perm], up[0::2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(um[1::2][perm], -up[1::2], rtol=0, atol=1e-9)
    a, b = rp.stages["on"], rm.stages["on"]
    assert a.tip_uy > 5.0 and b.tip_uy == pytest.approx(-a.tip_uy, abs=1e-9)
    assert b.tip_ux == pytest.approx(a.tip_ux, abs=1e-9)
    assert b.tip_rotation == pytest.approx(-a.tip_rotation, abs=1e-9)


def test_reversed_field_antisymmetry_of_bilayer_in_linear_limit():
    # The bi-layer has no mirror symmetry, but the linearised problem is odd in H: u(−H) = −u(H) + O(H²).
    # The relative asymmetry (u_y(H) + u_y(−H))/u_y(H) is then ∝ H: measured 9.3e-7 at H = 1e-5 and
    # 9.3e-5 at H = 1e-3. Bounds: < 1e-5 at H = 1e-5, and a 100× field ratio gives a ratio in [50, 200].
    def asym(H):
        cl = Cantilever(model(h_N=0.1, mesh="coarse"))
        a, _ = field_on(cl, H)
        b, _ = field_on(Cantilever(cl.model), -H)
        return (a.tip_uy + b.tip_uy) / a.tip_uy, (a.tip_ux + b.tip_ux) / a.tip_ux

    sy1, sx1 = asym(1e-5)
    sy2, _ = asym(1e-3)
    assert abs(sy1) < 1e-5
    assert abs(sx1) < 1e-3   # u_x: linear part −θ(½ − y_n); the quadratic shortening is relatively 1.5e-4
    assert 50.0 < sy2 / sy1 < 200.0


# ------------------------------------------------------------------------------------------ paper program

@pytest.fixture(scope="module")
def paper_run():
    """The paper's program (field on, cool, field off; H = 0.1, h_N = 0.1, L = 10) on the coarse mesh."""
    cl = Cantilever(model(mesh="coarse"))
    return cl, cl.run(paper_program(H=0.1, steps=4))


def test_paper_program_stage_ordering(paper_run):
    # §3 / Fig. 6: the deflection grows during cooling (NiTi softens and the phase strain follows the
    # stress) and part of it remains after the field is removed (residual bending). Paper (fine mesh):
    # 5.5 and 4.6 h at their optimal h_N; on this coarse mesh ≈ 5.4 and 4.2 at h_N = 0.1 (see NOTES).
    _, res = paper_run
    on, cooled, off = (res.stages[k].tip_uy for k in ("field_on", "cooled", "field_off"))
    assert 0.0 < on < off < cooled
    assert res.stages["cooled"].mean_phase_fraction == 1.0 and res.stages["field_on"].mean_phase_fraction == 0.0
    assert 0.5 < on < 1.5 and 3.5 < off < 5.5 and 4.5 < cooled < 6.5


def test_heating_recovers_initial_shape(paper_run):
    # Paper §3: on heating to the austenite the phase strains vanish (eq. 4 integrates exactly to zero at
    # φ = 0) and, with no field, the cantilever returns to its initial configuration. Here heating goes
    # 293 → 333 K (φ = ½, partial recovery) → 343 K (= Af) in one step each, continuing from the saved
    # state. Bound 1e-6 h on the tip (measured ≈ 5e-15).
    cl, res = paper_run
    heat = Program((Segment("heat_half", 1, Theta=333.0), Segment("heated", 1, Theta=343.0)))
    out = cl.run(heat, state=res.final_state)
    half = out.stages["heat_half"]
    assert half.mean_phase_fraction == pytest.approx(0.5, abs=1e-12)
    assert 0.0 < half.tip_uy < res.stages["field_off"].tip_uy     # partial recovery at φ = ½
    rec = out.stages["heated"]
    assert math.hypot(rec.tip_ux, rec.tip_uy) < 1e-6
    np.testing.assert_array_equal(out.final_state.niti.e_ph, 0.0)
    assert np.abs(out.final_state.u).max() < 1e-6


def test_paper_program_with_heating_returns_to_initial_shape():
    # The paper's program with the heating segment (293 → 353 K in 4 steps), as the CLI runs it. The first
    # heating steps lie below As and change nothing; this used to stall Newton at its round-off floor
    # (fixed in solver.py by commit 7b088c5, see report). Bound 1e-6 h on the tip (measured ≈ 1e-14).
    cl = Cantilever(model(mesh="coarse"))
    res = cl.run(paper_program(H=0.1, steps=4, heat=True))
    rec = res.stages["heated"]
    assert rec.mean_phase_fraction == 0.0
    assert math.hypot(rec.tip_ux, rec.tip_uy) < 1e-6
    np.testing.assert_array_equal(res.final_state.niti.e_ph, 0.0)
    _assert_all_finite(res)


# ------------------------------------------------------------------------------------------ (f) convergence

def test_mesh_convergence_of_tip_deflection():
    # Pure MAE, L = 10, H = 0.05 (α ≈ 4.2, large rotation), P2, meshes (10,1,1) → (20,2,2) → (40,4,4).
    # Observed order p = log2(|q1 − q2| / |q2 − q3|): measured 2.03 here (1.69 and 1.39 on the next two
    # refinements, tending to the asymptotic rate 2λ ≈ 1.19 set by the clamp-corner singularity, see
    # KAPPA_MAE). Bounds: p between 2λ − 0.1 and the smooth-solution goal-functional rate 2·(P2 order) = 4.
    # The Richardson error estimate of the finest mesh, |q3 − q*| with q* = q3 + (q3 − q2)/(2^p − 1), is
    # ≈ 0.2 % of q; bound 1 %.
    q = []
    for k in range(3):
        n = 2 ** k
        rec, _ = field_on(Cantilever(model(length=10.0, h_N=0.0, mesh=(10 * n, n, n))), 0.05, steps=2)
        q.append(rec.tip_uy)
    d1, d2 = q[1] - q[0], q[2] - q[1]
    assert d1 > 0 and d2 > 0            # monotone: the coarse P2 mesh is too stiff
    p = math.log2(d1 / d2)
    lam = _williams_lambda(KAPPA_MAE)
    assert lam == pytest.approx(0.597, abs=2e-3)
    assert 2 * lam - 0.1 < p < 4.0, p
    q_star = q[2] + d2 / (2 ** p - 1)
    assert abs(q[2] - q_star) < 0.01 * q_star


def _cooled_tip(n_cool, integrator):
    cl = Cantilever(model(h_N=0.1, mesh=(10, 1, 2), integrator=integrator))
    prog = Program((Segment("field_on", 1, H=0.02), Segment("cooled", n_cool, Theta=293.0)), paper_program().initial)
    return cl.run(prog).stages["cooled"].tip_uy


def test_cooling_step_convergence_orders():
    # Paper geometry (h_N = 0.1, L = 10), H = 0.02, cooling Ms → Mf in N equal steps; field_on is elastic
    # and step-independent. 'cooled' tip deflection:
    #  exp-trapezoid, N = 4, 8, 16, 32: Richardson orders 1.93, 1.98 (measured) → last one within 2 ± 0.2;
    #  exp-euler, N = 8, 16, 32, errors against the extrapolated trapezoid limit q* = q32 + (q32 − q16)/3:
    #  orders 0.94, 0.97 (measured) → within 1 ± 0.2.
    qt = {n: _cooled_tip(n, "exp-trapezoid") for n in (4, 8, 16, 32)}
    p_t = [math.log2((qt[a] - qt[b]) / (qt[b] - qt[c])) for a, b, c in ((4, 8, 16), (8, 16, 32))]
    assert abs(p_t[1] - 2.0) < 0.2, p_t
    assert abs(p_t[0] - 2.0) < 0.3, p_t
    q_star = qt[32] + (qt[32] - qt[16]) / 3.0
    err_e = np.array([_cooled_tip(n, "exp-euler") - q_star for n in (8, 16, 32)])
    p_e = np.log2(err_e[:-1] / err_e[1:])
    assert np.all(np.abs(p_e - 1.0) < 0.2), p_e
    # at equal N the trapezoid is much closer to the limit (measured: 6.3e-4 vs 3.2e-2 at N = 16)
    assert abs(qt[16] - q_star) < 0.05 * abs(err_e[1])


# ------------------------------------------------------------------------------------------ (g) finiteness

@pytest.mark.parametrize("mae", [MAEParams(law="neohooke"), MAEParams(magnetization="polar")],
                         ids=["neohooke", "polar"])
def test_results_are_finite_for_other_laws(mae):
    m = Model(Geometry(), NiTiParams(), mae, SolverSettings(mesh="coarse"))
    res = Cantilever(m).run(paper_program(steps=3))
    _assert_all_finite(res)
    # neo-Hookean gives smaller deflections than SVK (NOTES); the polar rotation ≈ linear R (small strain)
    assert 0.0 < res.stages["field_off"].tip_uy < res.stages["cooled"].tip_uy


def test_paper_program_results_are_finite(paper_run):
    _, res = paper_run
    _assert_all_finite(res)


def _assert_all_finite(res):
    for rec in res.history:
        for k, v in rec.__dict__.items():
            if isinstance(v, float):
                assert math.isfinite(v), (rec.stage, rec.step, k, v)
    f = res.fields
    for arr in (f.displacement, f.stress_intensity, f.phase_strain_xx, res.final_state.u, res.final_state.niti.e_ph,
                res.final_state.niti.S):
        assert np.all(np.isfinite(arr))
