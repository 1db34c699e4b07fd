"""MuJoCo gripper model: design validation, MJCF generation, chain geometry, surrogate coupling."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.sim import FingerSpec, GripperDesign, ObjectSpec
from gripper_twin.sim.chain import (ChainLayout, CentrelineFit, compliance, fitted_lengths, kinematics,
                                   stiffness_calibrated, stiffness_tip_rotation, tip_jacobian, tip_jacobian_batch)
from gripper_twin.sim.mjcf import FINGER_AXES, MAGNETIZATION_SIGN, build_scene, load_scene
from sim_support import tiny_sur  # noqa: F401  (fixture: tiny FE surrogate, built once)


def test_design_validation_names_parameter_and_range():
    with pytest.raises(ParameterError, match="segments"):
        GripperDesign(segments=1)
    with pytest.raises(ParameterError, match="object shape"):
        ObjectSpec(shape="cone")
    with pytest.raises(ParameterError, match="needs 1 value"):
        ObjectSpec(shape="sphere", size_m=(0.01, 0.02))
    with pytest.raises(ParameterError, match="stiffness"):
        GripperDesign(stiffness="magic")
    with pytest.raises(ParameterError, match="density_mae"):
        FingerSpec(density_mae=0.0)
    d = GripperDesign(object=ObjectSpec(shape="cylinder", size_m=(0.02, 0.015)))
    assert GripperDesign.from_dict(d.to_dict()) == d
    with pytest.raises(ParameterError, match="unknown gripper design keys"):
        GripperDesign.from_dict({"fingres": 2})


def test_design_must_match_surrogate_finger(tiny_sur):
    with pytest.raises(ParameterError, match="l/h"):
        build_scene(GripperDesign(finger=FingerSpec(length_m=0.04)), tiny_sur)
    with pytest.raises(ParameterError, match="h_N"):
        build_scene(GripperDesign(finger=FingerSpec(h_N=0.2)), tiny_sur)


def test_mjcf_compiles_with_mirrored_fingers_and_right_masses(tiny_sur, tmp_path):
    d = GripperDesign(segments=6)
    scene = build_scene(d, tiny_sur)
    m = mujoco.MjModel.from_xml_string(scene.xml)
    data = mujoco.MjData(m)
    for F in "AB":
        for j in range(1, 7):
            jid = m.joint(f"{F}_j{j}").id
            assert m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_HINGE
    # finger mass = volume × layer densities (SI)
    fs = d.finger
    root = m.body("A_root").id
    assert m.body_subtreemass[root] == pytest.approx(fs.mass_kg, rel=1e-9)
    assert fs.mass_kg == pytest.approx(0.05 * 0.01 * 0.005 * (0.1 * 6450 + 0.9 * 3000))
    # mirror images in x = 0 (straight chain at qpos0)
    mujoco.mj_forward(m, data)
    for j in range(1, 7):
        pa, pb = data.xpos[m.body(f"A_seg{j}").id], data.xpos[m.body(f"B_seg{j}").id]
        np.testing.assert_allclose(pb, pa * np.array([-1, 1, 1]), atol=1e-12)
    # hinge axis = width direction; B's frame is A's turned by 180° about z
    np.testing.assert_allclose(FINGER_AXES["B"], np.diag([-1, -1, 1]) @ FINGER_AXES["A"])
    for F in "AB":
        nid = m.numeric(f"gripper_twin/{F}/magnetization_sign").id
        assert m.numeric_data[m.numeric_adr[nid]] == MAGNETIZATION_SIGN[F]
    assert MAGNETIZATION_SIGN["A"] == -MAGNETIZATION_SIGN["B"]
    # written files are self-describing
    path = scene.write(tmp_path / "g.xml")
    back = load_scene(path)
    assert back.design == d and back.gap_m == pytest.approx(scene.gap_m)
    np.testing.assert_allclose(back.object_pos, scene.object_pos)


def test_auto_gap_leaves_the_requested_clearance(tiny_sur):
    from gripper_twin.sim.simulator import GripperSim

    d = GripperDesign(clearance_m=1e-3, gravity=False)
    sim = GripperSim(d, tiny_sur)
    ob = d.object
    for F, s in (("A", 1), ("B", -1)):
        corner = sim.data.site_xpos[sim.site_corner[F]]
        # inner corner of the fingertip, programmed, no field: clearance from the object's side face
        assert s * (-ob.half_width_x * s - corner[0]) == pytest.approx(1e-3, abs=2e-5)


def test_chain_fits_a_circular_arc_and_has_exact_rotational_compliance():
    L, N, ya = 10.0, 8, 0.05
    lay = ChainLayout(N, L, ya)
    xc = np.linspace(0, L, 41)
    kappa = 0.08          # axis bent into a circle of radius 1/κ (inextensible axis line)
    s = xc
    ax = np.stack([np.sin(kappa * s) / kappa, ya + (1 - np.cos(kappa * s)) / kappa], 1)
    th = kappa * s
    mid = ax + np.stack([-np.sin(th), np.cos(th)], 1) * (0.5 - ya)
    cl = mid - np.stack([xc, np.full_like(xc, 0.5)], 1)
    tip = np.array([cl[-1, 0], cl[-1, 1], th[-1]])
    q = CentrelineFit(lay, xc).rest_angles(cl, tip)
    _, tip_chain, rot = kinematics(lay, q)
    # the last chord's angle lags the end face by κl/4, which the ½ − y_a offset of the end-face midpoint turns
    # into the dominant tip error; the chords' shortening (κl)²/24 per segment is second order
    e_offset = (0.5 - ya) * kappa * (L / N) / 4
    assert np.hypot(*(tip_chain - mid[-1])) < 1.3 * e_offset
    assert abs(rot - th[-1]) == pytest.approx(kappa * L / N / 4, rel=0.02)
    # and it converges with N
    lay2 = ChainLayout(4 * N, L, ya)
    _, tip2, _ = kinematics(lay2, CentrelineFit(lay2, xc).rest_angles(cl, tip))
    assert np.hypot(*(tip2 - mid[-1])) < 0.3 * np.hypot(*(tip_chain - mid[-1]))
    K_fe = np.linalg.inv(np.diag([1.0, 50.0, 3.0]))
    k = stiffness_tip_rotation(N, K_fe)
    C = compliance(lay, np.zeros(N), k)
    assert C[2, 2] == pytest.approx(3.0, rel=1e-12)          # Σ 1/k = C_θθ exactly
    # straight chain, midpoint hinges: C_yy = L³/(3EI)(1 − 1/(4N²)) with EI = L/C_θθ
    EI = L / 3.0
    assert C[1, 1] == pytest.approx(L ** 3 / (3 * EI) * (1 - 1 / (4 * N * N)), rel=1e-12)


def test_fitted_lengths_put_every_hinge_but_the_first_on_the_fe_axis():
    """chain.fitted_lengths: with segments as long as the FE's axis chords (aimed from the chain's own hinges), the
    chain's hinges 2..N and its end reach the FE's axis points exactly (axis_points, independent of the lengths);
    a straight finger keeps the nominal lengths; a stretched axis (uniform strain ε) gives lengths (1 + ε)·l."""
    L, N, ya = 10.0, 8, 0.05
    lay = ChainLayout(N, L, ya)
    xc = np.linspace(0, L, 41)
    kappa, eps = 0.08, 0.002
    s = xc * (1 + eps)                                   # the axis line stretched by ε, bent into a circle
    ax = np.stack([np.sin(kappa * s) / kappa, ya + (1 - np.cos(kappa * s)) / kappa], 1)
    th = kappa * s
    mid = ax + np.stack([-np.sin(th), np.cos(th)], 1) * (0.5 - ya)
    cl = mid - np.stack([xc, np.full_like(xc, 0.5)], 1)
    tip = np.array([cl[-1, 0], cl[-1, 1], th[-1]])
    fl = fitted_lengths(lay, xc, cl, tip)
    fit = CentrelineFit(fl, xc)
    p = fit.axis_points(cl, tip)
    hinges, _, phi = kinematics(fl, fit.rest_angles(cl, tip))
    end = hinges[-1] + fl.seg_len[-1] * np.array([np.cos(phi), np.sin(phi)])
    assert np.allclose(np.vstack([hinges[1:], end]), p[1:], atol=1e-12)
    # chords of a circle: 2 sin(κ l'/2)/κ for the stretched arc l' (the first from the stub's end, which is off it)
    lp = lay.nominal_len[1:] * (1 + eps)
    assert np.allclose(fl.seg_len[1:], 2 * np.sin(kappa * lp / 2) / kappa, rtol=2e-3)
    straight = fitted_lengths(lay, xc, np.zeros((xc.size, 2)), np.zeros(3))
    assert np.allclose(straight.seg_len, lay.nominal_len, rtol=1e-12)
    with pytest.raises(ValueError, match="lengths"):
        ChainLayout(N, L, ya, (1.0,) * (N - 1))


def test_calibrated_stiffness_recovers_an_end_load_profile():
    """stiffness_calibrated: given the compliances of a chain whose springs are cpa·(α·d0 + β)/s, it returns
    that chain (α, β, k); an unreachable C_yy/C_θθ is refused (ok False, k NaN)."""
    lay = ChainLayout(8, 10.0, 0.05)
    rng = np.random.default_rng(3)
    q0 = np.full(8, 0.08)
    qH = q0 + rng.uniform(0.01, 0.03, (2, 8))
    J = tip_jacobian_batch(lay, np.vstack([q0, qH]))
    for i, qq in enumerate((q0, *qH)):
        assert np.allclose(J[i], tip_jacobian(lay, qq), atol=1e-14)
    d0 = J[0, 1]
    slope = (qH - q0) / 0.1
    cpa, alpha, beta = 0.25, np.array([0.9, 1.1]), np.array([0.3, 0.6])
    k_true = cpa * (alpha[:, None] * d0 + beta[:, None]) / slope
    C = np.array([compliance(lay, qH[i], k_true[i]) for i in range(2)])
    f = J[1:, 1] ** 2
    k, ok, a, b = stiffness_calibrated(d0, slope, cpa, f, C[:, 1, 1], C[:, 2, 2], k_ref=k_true.mean())
    assert ok.all()
    assert np.allclose(a, alpha, rtol=1e-9) and np.allclose(b, beta, rtol=1e-8) and np.allclose(k, k_true, rtol=1e-9)
    C_yy_bad = C[:, 2, 2] * f.max() * 2.0                 # C_yy/C_θθ beyond any weighted mean of the d_j²
    k, ok, a, b = stiffness_calibrated(d0, slope, cpa, f, C_yy_bad, C[:, 2, 2], k_ref=k_true.mean())
    assert not ok.any() and np.isnan(k).all()


def test_coupling_costs_nothing_without_field_changes(tiny_sur):
    from gripper_twin.sim.simulator import GripperSim

    sim = GripperSim(GripperDesign(), tiny_sur)
    c = sim.coupling
    n_up, n_ev = c.n_updates, c.n_evaluations
    for _ in range(200):
        sim.set_field(0.0)
        sim.step(5)
    assert (c.n_updates, c.n_evaluations) == (n_up, n_ev)
    assert sim.set_field(0.05) is True and c.n_updates == n_up + 1
    assert c.n_evaluations == n_ev        # table mode: the slice was evaluated once, when programmed
    with pytest.raises(ParameterError, match="outside the surrogate's range"):
        sim.set_field(0.5)


def test_coupling_table_matches_direct_evaluation_and_both_fingers_see_plus_H(tiny_sur):
    from gripper_twin.sim.coupling import SurrogateCoupling

    scene = build_scene(GripperDesign(), tiny_sur)
    m1 = mujoco.MjModel.from_xml_string(scene.xml)
    m2 = mujoco.MjModel.from_xml_string(scene.xml)
    ct = SurrogateCoupling(m1, scene, tiny_sur, evaluation="table")
    cd = SurrogateCoupling(m2, scene, tiny_sur, evaluation="direct")
    assert ct.h_sign == {"A": 1.0, "B": 1.0}
    for H in (-0.2, -0.0731, 0.0, 0.0412, 0.1, 0.1999):
        qa, ka = ct.chain_parameters(H)
        qb, kb = cd.chain_parameters(H)
        np.testing.assert_allclose(qa, qb, atol=2e-6)
        np.testing.assert_allclose(ka, kb, rtol=2e-3)
    ct.set_field(0.1)
    np.testing.assert_array_equal(m1.qpos_spring[ct.qadr["A"]], m1.qpos_spring[ct.qadr["B"]])
    assert np.all(m1.jnt_stiffness[ct.jid["A"]] > 0) and np.all(m1.dof_damping[ct.dadr["A"]] > 0)
    # damping ratio of the first mode: β = 2ζ/ω₁ with ζ = 1
    beta = m1.dof_damping[ct.dadr["A"]] / m1.jnt_stiffness[ct.jid["A"]]
    assert np.allclose(beta, beta[0]) and beta[0] * ct.omega1 == pytest.approx(2.0, rel=1e-9)
    # set_field's row interpolation writes what chain_parameters gives (rest angles, SI stiffness), and the
    # direct path (no table) writes the same to rounding
    for H in (-0.1337, 0.0, 0.0731, 0.2):
        ct.set_field(H)
        cd.set_field(H)
        q, k = ct.chain_parameters(H)
        np.testing.assert_allclose(m1.qpos_spring[ct.qadr["A"]], q, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(m1.jnt_stiffness[ct.jid["A"]], k * ct.k_scale, rtol=1e-12)
        np.testing.assert_allclose(m1.qpos_spring[ct.qadr["A"]], m2.qpos_spring[cd.qadr["A"]], atol=2e-6)


def test_field_closes_both_fingers_and_reversed_magnetization_opens_B(tiny_sur):
    from gripper_twin.sim.simulator import GripperSim

    sim = GripperSim(GripperDesign(object=None, gravity=False), tiny_sur)
    sim.settle(tol=1e-7)
    x0 = {F: sim.data.site_xpos[sim.site_tip[F], 0] for F in "AB"}
    sim.set_field(0.1)
    sim.settle(tol=1e-7)
    assert sim.data.site_xpos[sim.site_tip["A"], 0] > x0["A"] + 1e-3      # A moves toward +x
    assert sim.data.site_xpos[sim.site_tip["B"], 0] < x0["B"] - 1e-3      # B toward −x: the grip closes
    # a B magnetised like A (parallel, not mirrored) would see −H and open
    scene = build_scene(GripperDesign(object=None, gravity=False), tiny_sur)
    xml = scene.xml.replace('name="gripper_twin/B/magnetization_sign" data="-1"', 'name="gripper_twin/B/magnetization_sign" data="1"')
    from gripper_twin.sim.coupling import SurrogateCoupling

    c = SurrogateCoupling(mujoco.MjModel.from_xml_string(xml), scene, tiny_sur)
    assert c.h_sign["B"] == -1.0


def test_unstable_simulation_is_reported_not_reset(tiny_sur):
    """A blow-up of valid input is a run-time failure (SimulationError, a RuntimeError), not bad input."""
    from gripper_twin.errors import ParameterError, SimulationError
    from gripper_twin.sim.simulator import GripperSim

    sim = GripperSim(GripperDesign(object=None, integrator="Euler", damping_ratio=0.0, timestep=5e-3), tiny_sur)
    sim.set_field(0.2)
    with pytest.raises(SimulationError, match="unstable") as caught:
        sim.settle(max_time_s=2.0)
    assert isinstance(caught.value, RuntimeError) and not isinstance(caught.value, ParameterError)
    assert math.isfinite(sim.data.time)
