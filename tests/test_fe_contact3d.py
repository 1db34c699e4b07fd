"""FE contact in the 3-D finger (issue 18): obstacles, consistent tangent, plane-strain and beam limits, the held
end face, friction, tolerance, hard cases, the CLI.

Expected values come from closed forms (distances to a cylinder / box / sphere; Euler–Bernoulli with the
plane-strain modulus E' = 4G(λ+G)/(λ+2G) for u_z = 0 on the side faces and with Young's modulus
E = G(3λ+2G)/(λ+G) for a free narrow beam), finite differences, the 2-D contact solver (an independent
discretisation: P2 triangles, line contact), equilibrium (clamp reaction = contact force), the mirror image
(half model = full width) and the independent held-patch computation of fe/grip.py (fixed dofs).
"""
import json

import numpy as np
import pytest
import scipy.sparse as sp

from gripper_twin.errors import ConvergenceError, ParameterError
from gripper_twin.fe.contact import ContactSettings
from gripper_twin.fe.contact_solver import ContactCantilever
from gripper_twin.fe.contact_solver3d import ContactFinger3D
from gripper_twin.fe.obstacles import Circle, Rectangle
from gripper_twin.fe.obstacles3d import Prism, Sphere, obstacle3d_from_spec
from gripper_twin.fe.params import Geometry, Model, SolverSettings
from gripper_twin.fe.program import LoadState, Program, Segment

L = 20.0
MR = 0.275
EP = 4.0 * 101.0 / 102.0          # plane-strain E' of the MAE (λ = 100, G = 1)
E_Y = 302.0 / 101.0               # Young's modulus G(3λ + 2G)/(λ + G)
I = 1.0 / 12.0                    # per unit width (h³/12)


def beam3d(mesh=(10, 1, 2, 1), width=1.0, length=L):
    return Model(geometry=Geometry(length=length, h_N=0.0, width=width),
                 solver=SolverSettings(dimension=3, mesh=mesh))


def flat(delta, length=L):
    return Rectangle(cx=length, cy=1.0 + delta + 5.0, a=3.0, b=5.0)


def push(obstacle, P, settings=None, model=None, steps=4, **kw):
    """The pure-MAE beam under the magnetic load equivalent to a tip force P = M_r·H·h (per unit width)."""
    c = ContactFinger3D(model or beam3d(), obstacle, settings or ContactSettings(), **kw)
    res = c.run(Program((Segment("grip", steps, H=P / MR),), LoadState(H=0.0)))
    return c, res


# ---------------------------------------------------------------- obstacles
def test_prism_and_sphere_gaps_are_the_closed_form_distances():
    x = np.array([[1.0, 3.0, 0.2], [1.2, 2.0, 5.0], [4.0, 6.0, -1.0]])
    g, n, H = Prism(Circle(1.0, 2.0, 0.5)).gap(x)           # a cylinder along z: the section's distance
    assert np.allclose(g, [0.5, -0.3, 4.5]) and np.allclose(n[:, 2], 0.0)
    assert np.allclose(H[2], np.array([[0.64, -0.48, 0.0], [-0.48, 0.36, 0.0], [0.0, 0.0, 0.0]]) / 5.0)
    # finite box 2 × 1 × 2·0.5: beyond its end cap, beyond the rim (edge along x), inside nearest the cap
    b = Prism(Rectangle(0.0, 0.0, 1.0, 0.5), half_length=0.5)
    g, n, _ = b.gap(np.array([[0.0, 0.0, 2.0], [0.0, 0.5 + 0.3, -0.5 - 0.4], [0.0, 0.0, 0.45]]))
    assert np.allclose(g, [1.5, 0.5, -0.05])
    assert np.allclose(n, [[0, 0, 1], [0, 0.6, -0.8], [0, 0, 1]])
    s = Sphere(1.0, 2.0, 0.5, cz=1.0)
    g, n, H = s.gap(np.array([[1.0, 2.0, 4.0], [1.0, 2.3, 1.4]]))
    assert np.allclose(g, [2.5, 0.0]) and np.allclose(n[1], [0, 0.6, 0.8])
    assert np.allclose(H[0], np.diag([1.0, 1.0, 0.0]) / 3.0)
    assert obstacle3d_from_spec("cylinder", (10.0, 20.0), (50.0, 10.0)) == Prism(Circle(10.0, 2.0, 1.0), 2.0)
    assert obstacle3d_from_spec("sphere", 10.0, (50.0, 10.0)) == Sphere(10.0, 2.0, 1.0)
    with pytest.raises(ParameterError, match="object = 'cone'; allowed: cylinder, box, sphere"):
        obstacle3d_from_spec("cone", 10.0, (0.0, 0.0))


@pytest.mark.parametrize("ob", [Prism(Circle(0.1, 0.2, 0.7)), Prism(Rectangle(0.5, -0.2, 1.0, 0.4, 0.3), 0.8),
                                Sphere(0.3, -0.1, 0.9, 0.2)])
def test_normal_and_curvature_are_gradients(ob):
    rng = np.random.default_rng(3)
    x = rng.uniform(-3, 3, (60, 3))
    g, n, H = ob.gap(x)
    h = 1e-6
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        gp, np_, _ = ob.gap(x + e)
        gm, nm, _ = ob.gap(x - e)
        smooth = np.abs(g) > 1e-3
        assert np.allclose(((gp - gm) / (2 * h))[smooth], n[smooth, j], atol=1e-6)
        outside = g > 1e-3
        assert np.allclose(((np_ - nm) / (2 * h))[outside], H[outside, :, j], atol=1e-5)


# ---------------------------------------------------------------- the consistent tangent
@pytest.mark.parametrize("kw, ob", [(dict(), Prism(Circle(3.0, 1.45, 0.5))), (dict(), Sphere(3.5, 1.5, 0.6)),
                                    (dict(mu=0.5), Prism(Rectangle(3.5, 1.4, 1.0, 0.5))),
                                    (dict(bonded=True), Prism(Rectangle(3.5, 1.4, 1.0, 0.5)))])
def test_contact_tangent_is_the_derivative_of_the_residual(kw, ob):
    """Central differences of the contact residual (multipliers held): exact for the normal part on curved
    obstacles and for friction / a tie on a flat one; symmetric."""
    c = ContactFinger3D(beam3d((4, 1, 2, 1), 1.0, 4.0), ob, ContactSettings(**kw))
    rng = np.random.default_rng(0)
    u = 0.02 * rng.standard_normal(c.ndof)
    u[c.support_dofs] = 0.0
    h = c.with_history(c.initial_state()).contact
    h.lam_n[:] = 0.3
    h.lam_t[:] = 0.01 * rng.standard_normal(h.lam_t.shape)
    sc = c.scatter(c.constraints(None, u))

    def res(v, want):
        r = np.zeros(c.ndof)
        K = sp.csr_matrix((np.zeros(sc.nnz), sc.indices, sc.indptr), shape=(sc.nfree, sc.nfree)) if want else None
        cp, _ = c.contact.add_to(v, h, h.lam_n, h.lam_t, r, K, sc, c.ndof)
        return r, K, cp

    _, K, cp = res(u, True)
    assert cp.active.any()
    K = K.toarray()
    if sc.upper:
        K = K + np.triu(K, 1).T
    d = np.zeros(c.ndof)
    d[sc.free] = rng.standard_normal(sc.nfree)
    e = 1e-7
    fd = ((res(u + e * d, False)[0] - res(u - e * d, False)[0]) / (2 * e))[sc.free]
    assert np.linalg.norm(K @ d[sc.free] - fd) <= 1e-6 * np.linalg.norm(fd)
    assert np.allclose(K, K.T, atol=1e-12 * abs(K).max())


# ---------------------------------------------------------------- plane strain, beam theory, symmetry
def test_plane_strain_limit_reproduces_the_2d_contact_force_per_width():
    """u_z = 0 on both side faces: a cylinder (D = 4 h) spanning the width, centred over the tip, gives the 2-D
    contact force per width (2-D: P2 triangles, (20, 1, 4), −1.1 % from Euler–Bernoulli, README) within 1 %, and
    F = P − 3E'Iδ/L³ within 1.5 %; frictionless: no tangential force, the clamp carries the contact force."""
    K_EB = 3.0 * EP * I / L ** 3
    P = K_EB
    delta = 0.25
    cyl = Circle(L, 1.0 + delta + 2.0, 2.0)
    c, res = push(Prism(cyl), P, steps=2, side_uz=True)
    e = c.contact_log[-1]
    F = e["force_normal"][1]
    c2 = ContactCantilever(Model(geometry=Geometry(length=L, h_N=0.0), solver=SolverSettings(mesh=(20, 1, 4))),
                           cyl, ContactSettings())
    c2.run(Program((Segment("grip", 4, H=P / MR),), LoadState(H=0.0)))
    F2 = c2.contact_log[-1]["force_normal"][1]
    assert F == pytest.approx(F2, rel=0.01)
    assert F == pytest.approx(P - K_EB * delta, rel=0.015)
    assert e["penetration"] <= c.contact_settings.tol and e["patch"] == (L, L)    # the tip corner
    assert e["patch_z"] == (0.0, 0.5)                                              # across the whole width
    assert np.all(e["force_tangential"] == 0.0)
    assert res.reactions["grip"]["clamp"][1] == pytest.approx(F, rel=1e-6)


def test_narrow_free_beam_against_a_flat_follows_beam_theory_with_youngs_modulus():
    """Side faces free, width = thickness: Euler–Bernoulli with E (not E'): F = P − 3EIδ/L³ within 2 %."""
    K_E = 3.0 * E_Y * I / L ** 3
    P = K_E
    delta = 0.25 * P / K_E
    c, res = push(Prism(flat(delta)), P)
    F = c.contact_log[-1]["force_normal"][1]
    assert F == pytest.approx(P - K_E * delta, rel=0.02)
    assert abs(res.reactions["grip"]["clamp"][0]) <= 1e-9 * F


def test_half_model_equals_the_full_width_for_a_sphere_on_the_mid_line():
    """The symmetry plane: a sphere centred on mid-width gives the same force on the half model as on the full
    width (mirror image), and the half model refuses a sphere off mid-width in one line."""
    m = beam3d((4, 1, 1, 1), 2.0, 6.0)
    P = 3.0 * E_Y * I / 6.0 ** 3 * 0.4
    ball = Sphere(5.5, 1.0 + 0.02 + 1.0, 1.0)
    fh = push(ball, P, model=m, steps=2)[0].contact_log[-1]["force_normal"]
    ff = push(ball, P, model=m, steps=2, half=False)[0].contact_log[-1]["force_normal"]
    assert fh[1] > 0.0 and fh == pytest.approx(ff, rel=1e-6, abs=1e-9 * fh[1])
    with pytest.raises(ParameterError, match="symmetric about mid-width"):
        ContactFinger3D(m, Sphere(5.5, 2.0, 1.0, cz=0.3))


# ---------------------------------------------------------------- tolerance, friction
def test_penetration_tolerance_is_met_by_augmentation():
    """A soft penalty (0.5 G/h) penetrates more than tol = 10⁻⁵ h alone: the Uzawa updates meet the stated
    tolerance, and the force moves toward the tighter tolerance's (0.5 % between 10⁻³ and 10⁻⁵ h at most)."""
    m = beam3d((4, 1, 1, 1), 1.0, 10.0)
    P = 3.0 * EP * I / 10.0 ** 3
    forces = []
    for tol in (1e-3, 1e-5):
        c, _ = push(Prism(flat(0.0, 10.0)), P, ContactSettings(penalty=0.5, tol=tol), m, steps=2, side_uz=True)
        e = c.contact_log[-1]
        assert e["penetration"] <= tol
        forces.append(e["force_normal"][1])
    assert c.contact_log[-1]["uzawa"] > 1
    assert forces[1] == pytest.approx(P, rel=0.015)       # δ = 0: the equivalent tip load (beam theory)
    assert abs(forces[1] - P) <= abs(forces[0] - P) + 1e-6 * P


def test_coulomb_friction_bounds_the_tangential_force():
    """μ = 0.1 against a flat inclined 30° over the tip: the tangential resultant ≤ μ × the normal one, and the
    clamp carries the total (normal + friction) force."""
    ang = np.radians(30.0)
    plate = Rectangle(cx=10.0 + 5.0 * np.sin(ang), cy=1.0 + 0.05 + 5.0 * np.cos(ang), a=3.0, b=5.0, angle=-ang)
    P = 3.0 * E_Y * I / 10.0 ** 3
    c, res = push(Prism(plate), P, ContactSettings(mu=0.1), beam3d((4, 1, 1, 1), 1.0, 10.0), steps=1)
    e = c.contact_log[-1]
    fn, ft = e["force_normal"], e["force_tangential"]
    assert np.linalg.norm(fn) > 0.0 and np.linalg.norm(ft) > 0.0
    assert np.linalg.norm(ft) <= 0.1 * np.linalg.norm(fn) * (1.0 + 1e-6)
    tot = fn + ft
    assert res.reactions["grip"]["clamp"][0] == pytest.approx(tot[0], rel=1e-5, abs=1e-9)
    assert res.reactions["grip"]["clamp"][1] == pytest.approx(tot[1], rel=1e-5)


# ---------------------------------------------------------------- the paper's finger: held end face (§4)
def paper3d(mesh="coarse"):
    return Model(geometry=Geometry(width=2.0), solver=SolverSettings(dimension=3, mesh=mesh))


def test_bonded_end_face_reproduces_the_held_end_face_force_and_the_face_pulls():
    """A box tied to the whole end face (bilateral, no slip in all three directions) gives the §4 held-end-face
    force of grip.py's 3-D run (fixed dofs there) within 2 % (measured −0.17 %); the tie's normal pressure takes
    both signs (the held face pulls on part of the object), so no unilateral contact can reproduce it."""
    from gripper_twin.fe.grip import grip_force
    from gripper_twin.fe.grip_contact3d import contact_grip3d, end_face_box3d

    m = paper3d()
    held = grip_force(m, 0.1, 0.1, steps=2)
    c = ContactFinger3D(m, None, ContactSettings(faces=("tip",), bonded=True))
    r = contact_grip3d(m, end_face_box3d, H_grip=0.1, H_program=0.1, steps=2, grip_steps=2, finger=c)
    v = np.array(r.history[-1].force_vector_N)
    per_width = v / (1e6 * 5e-3 * r.width_mm * 1e-3)
    assert np.linalg.norm(per_width) == pytest.approx(held.magnitude, rel=0.02)
    assert per_width[1] == pytest.approx(held.fy, rel=0.02) and per_width[2] == 0.0
    p = c.contact_log[-1]["profile"][1]                          # the tie's normal pressure at its points
    assert p.max() > 0.0 and p.min() < -0.1 * p.max()          # tensile over part of the face
    d = json.loads(json.dumps(r.to_dict()))
    assert d["force_N"] == pytest.approx(r.force_N) and d["dimension"] == 3 and len(d["history"]) == 2


# ---------------------------------------------------------------- hard cases
def test_object_touched_only_late_in_the_ramp_then_released_by_a_reversal():
    """Contact starts in the middle of the ramp (zero force before), the held force is beam theory's
    P − 3EIδ/L³ (5 %, coarse mesh), and a field reversal opens the grip (force → 0); all finite."""
    K_E = 3.0 * E_Y * I / L ** 3
    P = 2.0 * K_E * 0.5
    delta = 0.5 * P / K_E
    c = ContactFinger3D(beam3d((6, 1, 1, 1)), Prism(flat(delta)), ContactSettings())
    c.run(Program((Segment("grip", 5, H=P / MR), Segment("open", 3, H=-P / MR)), LoadState(H=0.0)))
    f = [e["force_normal"][1] for e in c.contact_log]
    assert f[:2] == [0.0] * 2 and min(f[2:5]) > 0.0
    assert f[4] == pytest.approx(P - K_E * delta, rel=0.05)
    assert all(np.isfinite(f)) and f[-1] == 0.0 and c.contact_log[-1]["patch"] is None


def test_finger_slides_off_a_cylinder_or_refuses_clearly():
    """A frictionless cylinder overhanging the tip corner by 0.02 h: the rising tip pushes it, slides along it and
    past it. Each step converges (finite force) or the refusal names the contact; never NaN."""
    K_E = 3.0 * E_Y * I / L ** 3
    c = ContactFinger3D(beam3d((6, 1, 1, 1)), Prism(Circle(L + 0.48, 1.3, 0.5)), ContactSettings())
    try:
        c.run(Program((Segment("grip", 8, H=4.0 * K_E / MR),), LoadState(H=0.0)))
    except ConvergenceError as e:
        assert "contact with cylinder" in str(e) and "\n" not in str(e)
        return
    f = np.array([np.linalg.norm(e["force_normal"]) for e in c.contact_log])
    assert np.all(np.isfinite(f))
    assert f.max() > 0.0 and f[-1] == 0.0


def test_object_overlapping_the_clamped_face_is_refused_in_one_line():
    c = ContactFinger3D(beam3d((4, 1, 1, 1), 1.0, 4.0), Prism(Rectangle(0.0, 1.0, 0.5, 0.3)), ContactSettings())
    with pytest.raises(ParameterError, match="overlaps the clamped end of the finger"):
        c.initial_state()


def test_cli_grip_force_contact_in_3d_writes_the_whole_fingers_force(tmp_path, capsys):
    """`grip-force --contact --dimension 3` (gripper_twin/cli/fe.py) writes force_N (whole finger), tangential_N,
    patch_mm, history; a sphere in 2-D exits 2 with one line; an object the finger cannot reach is refused."""
    from gripper_twin.cli import main

    out = tmp_path / "cg3.json"
    rc = main(["grip-force", "--contact", "--object", "box", "--object-size-mm", "10", "--object-at-mm", "38,40",
               "--object-gap-mm", "0", "--model", "models/paper_finger_3d/model.toml", "--mesh", "coarse",
               "--steps", "2", "--json", str(out)])
    assert rc == 0
    d = json.loads(out.read_text())
    assert d["dimension"] == 3 and d["width_mm"] == 10.0
    assert d["force_N"] > 0.0 and d["tangential_N"] == 0.0 and d["patch_mm"] and len(d["history"]) == 2
    assert d["history"][-1]["max_penetration_mm"] <= d["contact"]["tol_h"] * 5.0
    capsys.readouterr()
    assert main(["grip-force", "--contact", "--object", "sphere", "--object-at-mm", "45,10"]) == 2
    assert "object = 'sphere'; allowed: cylinder, box" in capsys.readouterr().err
    from gripper_twin.fe.placement import place_at_gap

    c = ContactFinger3D(beam3d((4, 1, 1, 1), 1.0, 4.0))
    with pytest.raises(ParameterError, match="cannot place the cylinder D = 10 mm at .* it does not come over"):
        place_at_gap(c, obstacle3d_from_spec("cylinder", 10.0, (200.0, 10.0)), np.zeros(c.ndof), 0.0)
