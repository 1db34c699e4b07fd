"""FE contact with rigid obstacles (issue 18): geometry, consistent tangent, beam theory, held-patch limit, hard cases.

Expected values come from closed forms (distance to a circle / box, Euler–Bernoulli cantilever with the
plane-strain modulus E' = 4G(λ+G)/(λ+2G)), finite differences, equilibrium (clamp reaction = contact force)
and the independent held-patch computation of fe/grip.py (fixed dofs instead of contact).
"""
import json

import numpy as np
import pytest

from gripper_twin.errors import ConvergenceError, ParameterError
from gripper_twin.fe.contact import ContactSettings
from gripper_twin.fe.contact_solver import ContactCantilever
from gripper_twin.fe.obstacles import Circle, Rectangle, box_mm, circle_mm, obstacle_from_spec
from gripper_twin.fe.params import Geometry, Model, SolverSettings
from gripper_twin.fe.program import LoadState, Program, Segment

L = 20.0
MR = 0.275
EP = 4.0 * 101.0 / 102.0          # plane-strain E' of the MAE (λ = 100, G = 1)
K_EB = 3.0 * EP / 12.0 / L ** 3   # 3E'I/L³ per unit width, I = h³/12


def mae_beam():
    return Model(geometry=Geometry(length=L, h_N=0.0), solver=SolverSettings(mesh="coarse"))


# ---------------------------------------------------------------- obstacles
def test_circle_gap_normal_curvature():
    c = Circle(1.0, 2.0, 0.5)
    x = np.array([[1.0, 3.0], [1.2, 2.0], [4.0, 6.0]])
    g, n, H = c.gap(x)
    assert np.allclose(g, [0.5, -0.3, 4.5])
    assert np.allclose(n, [[0, 1], [1, 0], [0.6, 0.8]])
    assert np.allclose(H[2], (np.eye(2) - np.outer([0.6, 0.8], [0.6, 0.8])) / 5.0)


@pytest.mark.parametrize("ob", [Rectangle(0.5, -0.2, 1.0, 0.4, 0.3), Circle(0.1, 0.2, 0.7),
                                Rectangle(0.5, -0.2, 1.0, 0.4, 0.3, edge_radius=0.25)])
def test_normal_and_curvature_are_gradients(ob):
    rng = np.random.default_rng(1)
    x = rng.uniform(-3, 3, (40, 2))
    g, n, H = ob.gap(x)
    h = 1e-6
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        gp, np_, _ = ob.gap(x + e)
        gm, nm, _ = ob.gap(x - e)
        smooth = np.abs(g) > 1e-3  # away from a box's inner medial lines
        assert np.allclose(((gp - gm) / (2 * h))[smooth], n[smooth, j], atol=1e-6)
        outside = g > 1e-3
        assert np.allclose(((np_ - nm) / (2 * h))[outside], H[outside, :, j], atol=1e-5)


def test_box_corner_distance_and_si_constructors():
    r = Rectangle(0.0, 0.0, 1.0, 0.5)
    g, n, _ = r.gap(np.array([[4.0, 4.5], [0.0, 0.2], [0.9, 0.0]]))
    assert np.allclose(g, [5.0, -0.3, -0.1])
    assert np.allclose(n, [[0.6, 0.8], [0, 1], [1, 0]])
    c = circle_mm(10.0, (50.0, 10.0))  # h = 5 mm: D = 2 h
    assert (c.cx, c.cy, c.r) == pytest.approx((10.0, 2.0, 1.0))
    b = box_mm((20.0, 10.0), (0.0, 5.0))
    assert (b.a, b.b, b.cy) == pytest.approx((2.0, 1.0, 1.0))
    ob, length = obstacle_from_spec("cylinder", (10.0, 20.0), (50.0, 10.0))
    assert (ob, length) == (c, 20.0)
    with pytest.raises(ParameterError, match="object = 'sphere'; allowed: cylinder, box"):
        obstacle_from_spec("sphere", 10.0, (0.0, 0.0))
    with pytest.raises(ParameterError, match="cylinder diameter"):
        circle_mm(-1.0, (0.0, 0.0))
    with pytest.raises(ParameterError, match="friction coefficient mu"):
        ContactSettings(mu=-0.1)


def test_rounded_box_is_the_inner_box_grown_by_its_edge_radius():
    """Closed form: beyond a corner the gap is the distance to the arc's centre minus r, radial normal, curvature
    1/distance; over a face it is the sharp box's; a radius of half the short side or more is refused."""
    r = Rectangle(0.0, 0.0, 1.0, 0.5, edge_radius=0.2)
    g, n, H = r.gap(np.array([[0.8 + 0.6, 0.3 + 0.8], [0.0, 0.7], [1.3, 0.0]]))
    assert np.allclose(g, [1.0 - 0.2, 0.2, 0.3])
    assert np.allclose(n, [[0.6, 0.8], [0, 1], [1, 0]])
    assert np.allclose(H[0], (np.eye(2) - np.outer([0.6, 0.8], [0.6, 0.8])) / 1.0)
    with pytest.raises(ParameterError, match="edge radius"):
        Rectangle(0.0, 0.0, 1.0, 0.5, edge_radius=0.5)


@pytest.mark.parametrize("n", [3, 5, 6, 9, 17, 33])
def test_lobatto_rules_of_any_order_are_exact_to_degree_2n_minus_3(n):
    from gripper_twin.fe.contact import lobatto_facet_rule

    x, w = lobatto_facet_rule(n)
    x = x[0]
    assert x[0] == 0.0 and x[-1] == 1.0 and np.all(np.diff(x) > 0)
    for k in range(2 * n - 2):                       # ∫_0^1 x^k dx = 1/(k + 1)
        assert (w * x ** k).sum() == pytest.approx(1.0 / (k + 1), rel=1e-12, abs=1e-14)
    with pytest.raises(ParameterError, match="points per facet"):
        ContactSettings(points=2)


# ---------------------------------------------------------------- consistent tangent
CIRCLE, FLAT = Circle(3.5, 1.9, 1.0), Rectangle(2.0, 1.95, 5.0, 1.0, 0.1)


@pytest.mark.parametrize("kw,ob,exact", [(dict(), CIRCLE, True), (dict(), FLAT, True), (dict(bonded=True), FLAT, True),
                                         (dict(mu=0.4), FLAT, True), (dict(mu=0.4), CIRCLE, False),
                                         (dict(bonded=True), CIRCLE, False)])
def test_contact_tangent_is_the_derivative_of_the_residual(kw, ob, exact):
    """Face terms only, finite differences of the contact residual. Exact for the normal part (a circle: its
    curvature term acts) and for friction / ties on a flat; on a curved obstacle the tangential part leaves out
    dt/dx (module doc), so it is only close there."""
    c = ContactCantilever(Model(geometry=Geometry(length=4.0, h_N=0.0), solver=SolverSettings(mesh=(8, 1, 2))),
                          ob, ContactSettings(**kw))
    fc = c.contact
    rng = np.random.default_rng(0)
    u = 0.05 * rng.standard_normal(c.ndof)
    hist = fc.surface.initial_history()
    lam_n = np.full(hist.lam_n.shape, 0.02)
    lam_t = np.full(hist.lam_n.shape, 0.001)
    cp = fc.evaluate(u, hist, lam_n, lam_t)
    assert cp.active.any() and (kw.get("bonded") or not cp.active.all())
    re, _, ke = fc.element_terms(cp, True)
    ed = fc.surface.edofs
    d = 1e-3 * rng.standard_normal(c.ndof)
    h = 1e-6

    def rvec(v):
        r, _, _ = fc.element_terms(fc.evaluate(v, hist, lam_n, lam_t), False)
        return np.bincount(ed.ravel(), r.ravel(), minlength=c.ndof)

    fd = (rvec(u + h * d) - rvec(u - h * d)) / (2 * h)
    Kd = np.bincount(ed.ravel(), np.einsum("fab,fb->fa", ke, d[ed]).ravel(), minlength=c.ndof)
    if not exact:
        assert np.linalg.norm(Kd - fd) <= 0.1 * np.linalg.norm(fd)
    else:
        assert np.linalg.norm(Kd - fd) <= 1e-6 * np.linalg.norm(fd)
    assert np.allclose(ke, np.swapaxes(ke, 1, 2))  # symmetric: the symmetric solvers apply


# ---------------------------------------------------------------- beam theory
def _flat_push(gap: float, P: float, settings=None, model=None):
    """Pure-MAE cantilever, magnetic load equivalent to a tip force P = M_r·H·h, flat plate above the tip."""
    plate = Rectangle(cx=L, cy=1.0 + gap + 5.0, a=3.0, b=5.0)
    c = ContactCantilever(model or mae_beam(), plate, settings or ContactSettings())
    res = c.run(Program((Segment("grip", 4, H=P / MR),), LoadState(H=0.0)))
    return c, res


@pytest.mark.parametrize("gap_factor", [0.0, 0.25])
def test_flat_at_the_tip_matches_euler_bernoulli(gap_factor):
    """F = P − 3E'I δ/L³ (small deflection; at δ = 0 the force is the equivalent tip load, no stiffness in it)."""
    P = 2.0 * K_EB * 0.5
    delta = gap_factor * P / K_EB
    c, res = _flat_push(delta, P)
    e = c.contact_log[-1]
    F = e["force_normal"][1]
    assert F == pytest.approx(P - K_EB * delta, rel=0.015)
    assert e["penetration"] <= c.contact_settings.tol
    assert e["patch"][1] == pytest.approx(L, abs=0.2)  # the tip corner (s = l) touches
    # equilibrium, independent of the contact bookkeeping: the clamp carries the contact force
    assert res.reactions["grip"]["clamp"][1] == pytest.approx(F, rel=1e-6)
    # frictionless on a flat: no tangential force, so the clamp's axial reaction vanishes to round-off
    assert abs(res.reactions["grip"]["clamp"][0]) <= 1e-9 * F
    assert np.all(e["force_tangential"] == 0.0)


def test_penetration_tolerance_is_met_and_force_converges_with_it():
    """A soft penalty violates a tight tolerance unless the multipliers are updated (Uzawa): the stated
    tolerance is met, and the force converges as the tolerance shrinks (penalty fixed)."""
    P = 2.0 * K_EB * 0.5
    forces = []
    for tol in (1e-5, 1e-7):
        s = ContactSettings(tol=tol)  # the default penalty alone penetrates ≈ 4e-5 h here (> both tolerances)
        c, _ = _flat_push(0.0, P, s)
        e = c.contact_log[-1]
        assert e["penetration"] <= tol
        assert e["uzawa"] > 1
        forces.append(e["force_normal"][1])
    assert abs(forces[1] - P) < abs(forces[0] - P) + 1e-3 * P


# ---------------------------------------------------------------- held-patch limit (paper §4)
def test_bonded_end_face_reproduces_the_held_end_face_force():
    """A box tied to the whole end face (bilateral, no slip) gives the §4 held-end-face force of grip.py
    (fixed dofs there, penalty ties at Lobatto points here) within 2 %."""
    from gripper_twin.fe.grip import grip_force
    from gripper_twin.fe.grip_contact import contact_grip, end_face_box

    m = Model(solver=SolverSettings(mesh="coarse"))
    held = grip_force(m, 0.1, 0.1, steps=2)
    r = contact_grip(m, end_face_box, H_grip=0.1, H_program=0.1, steps=2, grip_steps=2,
                     settings=ContactSettings(faces=("tip",), bonded=True))
    v = np.array(r.history[-1].force_vector_N)
    per_width = v / (1e6 * 5e-3 * r.width_mm * 1e-3)
    assert np.linalg.norm(per_width) == pytest.approx(held.magnitude, rel=0.02)
    assert per_width[1] == pytest.approx(held.fy, rel=0.02)
    d = json.loads(json.dumps(r.to_dict()))  # JSON-ready, with the per-step history
    assert d["force_N"] == pytest.approx(r.force_N) and len(d["history"]) == 2 and d["history"][-1]["patch_mm"]


# ---------------------------------------------------------------- hard cases
def test_object_touched_only_at_large_field_then_released_by_reversal():
    """Contact starts late in the ramp (zero force before), and a field reversal opens the grip (force → 0)."""
    P = 2.0 * K_EB * 0.5
    delta = 0.5 * P / K_EB  # closed at about half of the ramp (step 3 of 5)
    plate = Rectangle(cx=L, cy=1.0 + delta + 5.0, a=3.0, b=5.0)
    c = ContactCantilever(mae_beam(), plate, ContactSettings())
    c.run(Program((Segment("grip", 5, H=P / MR), Segment("open", 4, H=-P / MR)), LoadState(H=0.0)))
    f = [e["force_normal"][1] for e in c.contact_log]
    assert f[:2] == [0.0] * 2 and min(f[2:5]) > 0.0
    assert f[4] == pytest.approx(P - K_EB * delta, rel=0.05)
    assert all(np.isfinite(f)) and f[-1] == 0.0 and c.contact_log[-1]["patch"] is None


def test_finger_slides_off_a_cylinder_or_refuses_clearly():
    """A frictionless cylinder whose left flank overhangs the tip corner by 0.02 h: the rising tip pushes it,
    slides along it and past it. Each step converges (force finite) or the refusal names the contact; never NaN.
    The field goes to 4× the blocked-tip value so that the tip must pass the cylinder on any solution path (at 2×
    the extrapolating predictor jumped past it while the tangent predictor followed the slide, still in contact)."""
    c = ContactCantilever(mae_beam(), Circle(L + 0.48, 1.3, 0.5), ContactSettings())
    try:
        c.run(Program((Segment("grip", 16, H=4.0 * K_EB / MR),), LoadState(H=0.0)))
    except ConvergenceError as e:
        assert "contact with cylinder" in str(e)
        return
    f = np.array([np.linalg.norm(e["force_normal"]) for e in c.contact_log])
    assert np.all(np.isfinite(f))
    assert f.max() > 0.0 and f[-1] == 0.0  # touched, then slid off


@pytest.mark.slow
def test_pressed_points_touch_and_the_slide_off_does_not_depend_on_the_load_steps():
    """The cylinder of the slide-off case with 4 and 8 load steps. Every accepted step meets the complementarity
    g·p = 0 within the tolerance (no point pushes from more than tol away: before this check the held multiplier
    pushed from 2.2·10⁻³ h at 8 steps), and the release is a detected contact jump, cut to 1/32 of the nominal step,
    so that the field where the tip slides off is the same for both step counts (to that resolution), where before
    the force was lost one step earlier with 4 steps than with 8."""
    H_max = 4.0 * K_EB / MR
    release = []
    for n in (4, 8):
        c = ContactCantilever(mae_beam(), Circle(L + 0.48, 1.3, 0.5), ContactSettings())
        sep = []
        c.run(Program((Segment("grip", n, H=H_max),), LoadState(H=0.0)),
              on_step=lambda st, info: sep.append(float(np.max(st.points.g[st.points.p > 0.0], initial=0.0))))
        assert max(sep) <= c.contact_settings.tol
        jumps = [j for e in c.contact_log for j in e["jumps"]]
        assert len(jumps) == 1 and "all contact lost" in jumps[0]
        release.append(float(jumps[0].split(":")[0].split("=")[1]))
        assert c.contact_log[-1]["patch"] is None
    assert release[0] == pytest.approx(release[1], abs=H_max / 4 / 32)


def test_contact_force_converges_with_the_mesh_toward_beam_theory():
    """Refining the mesh by 2 brings the flat-at-the-tip force closer to Euler–Bernoulli (measured order ≈ 1.6,
    gripper_twin/bench/contact.py), and the coarse mesh is already within 3 %."""
    from gripper_twin.bench.contact import flat_push_force

    e1 = flat_push_force((10, 1, 2))["rel_error_vs_eb"]
    e2 = flat_push_force((20, 1, 4))["rel_error_vs_eb"]
    assert abs(e1) < 0.03 and abs(e2) < 0.6 * abs(e1)


def test_cli_grip_force_contact_writes_force_patch_history(tmp_path, capsys):
    """`grip-force --contact` (thin adapter in gripper_twin/cli/fe.py) writes force_N, tangential_N, patch_mm,
    history; bad object input exits 2 with one line."""
    from gripper_twin.cli import main

    out = tmp_path / "cg.json"
    rc = main(["grip-force", "--contact", "--object", "box", "--object-size-mm", "10", "--object-at-mm", "45,40",
               "--object-gap-mm", "0", "--mesh", "coarse", "--steps", "2", "--json", str(out)])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["force_N"] > 0.0 and d["tangential_N"] == 0.0 and d["patch_mm"] and len(d["history"]) == 2
    assert main(["grip-force", "--contact", "--object-at-mm", "1"]) == 2
    assert "--object-at-mm = '1'" in capsys.readouterr().err


def test_object_wedged_at_the_clamp_converges_or_is_refused_in_one_line():
    """Pressed 0.02 h into the MAE face next to the clamp: converges, meets the tolerance, and the clamp carries the
    contact force (equilibrium, both components). Overlapping the clamped face points themselves (they cannot move
    out of it): refused when the run starts, with a ParameterError naming the object, not after a cascade of step cuts."""
    c = ContactCantilever(mae_beam(), Circle(0.5, 1.48, 0.5), ContactSettings())
    res = c.run(Program((Segment("grip", 4, H=4.0 * K_EB / MR),), LoadState(H=0.0)))
    e = c.contact_log[-1]
    F = np.asarray(e["force_normal"])
    assert np.all(np.isfinite(F)) and np.linalg.norm(F) > 0.0
    assert e["penetration"] <= c.contact_settings.tol and e["patch"][1] < 1.0   # within h of the clamp
    assert np.allclose(res.reactions["grip"]["clamp"], F, rtol=1e-6, atol=1e-9 * np.linalg.norm(F))
    for ob in (Circle(0.0, 1.45, 0.5), Rectangle(-0.5, 1.98, 1.0, 1.0)):
        c = ContactCantilever(mae_beam(), ob, ContactSettings())
        with pytest.raises(ParameterError, match="overlaps the clamped end") as ei:
            c.run(Program((Segment("grip", 4, H=4.0 * K_EB / MR),), LoadState(H=0.0)))
        assert "\n" not in str(ei.value)


def test_contact_runs_take_pardiso_by_default_and_agree_with_superlu():
    """Contact runs use the model's solver again ("auto" = PARDISO where MKL is found; they had been forced onto
    SuperLU before the MKL thread-count fix): the same flat push gives the same force with either solver."""
    from gripper_twin.fe.linsolve import PardisoSolver, pardiso_available

    if not pardiso_available():
        pytest.skip("MKL PARDISO is not installed here")
    P = 2.0 * K_EB * 0.5
    forces = {}
    for ls in ("auto", "superlu"):
        m = Model(geometry=Geometry(length=L, h_N=0.0), solver=SolverSettings(mesh="coarse", linear_solver=ls))
        c, _ = _flat_push(0.25 * P / K_EB, P, model=m)
        forces[ls] = c.contact_log[-1]["force_normal"][1]
        if ls == "auto":
            assert all(isinstance(s, PardisoSolver) for s in c._linsolvers.values()) and c._linsolvers
    assert forces["auto"] == pytest.approx(forces["superlu"], rel=1e-9)


@pytest.mark.parametrize("bad", [None, 2.5, "5", True, -1, 11])
def test_contact_jump_cuts_refuses_non_integers_in_one_line(bad):
    """jump_cuts is a count of halvings in [0, 10]: None, a fraction, a string or a bool are refused with the
    ParameterError naming it (a TypeError from int(None) before)."""
    from gripper_twin.errors import ParameterError
    from gripper_twin.fe.contact import ContactSettings

    with pytest.raises(ParameterError, match="jump_cuts"):
        ContactSettings(jump_cuts=bad)
