"""MuJoCo gripper vs FE (issue targets): free tip 2 % of L, tip stiffness 5 %, blocked force 10 %.

Run on the shipped surrogate of the paper's finger (models/paper_finger) with the default N = 8, dt = 1 ms and
the default stiffness rule "calibrated". Measured (gripper-twin sim validate): free tip ≤ 0.32 % of L; C_yy and
C_θθ within 0.01 % (the chain's analytic values equal the FE's; the rest is the settling tolerance); blocked
force +1.5 … +5.3 %, direction within 3.5°. The previous default "field-response" gave C_yy −5.8 % at H = 0.2.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from gripper_twin.sim import GripperDesign
from gripper_twin.sim import coupling as coupling_mod
from gripper_twin.sim.chain import compliance, tip_jacobian
from gripper_twin.sim.simulator import GripperSim
from gripper_twin.sim.validate import blocked_force, fe_blocked_forces, free_tip, tip_stiffness
from gripper_twin.surrogate import Surrogate, load
from gripper_twin.surrogate.table import default_table_path
from gripper_twin.units import PAPER_SCALES

FIELDS = (-0.2, 0.0, 0.05, 0.1, 0.15, 0.2)      # ≥ 5 values, zero and the maximum


@pytest.fixture(scope="module")
def sur():
    return Surrogate(load(default_table_path()))   # shipped with the package: missing is a failure, not a skip


def test_free_fingers_settle_on_the_fe_tip(sur):
    rows = free_tip(sur, GripperDesign(), FIELDS)
    assert [r["H"] for r in rows] == list(FIELDS)
    for r in rows:
        assert r["error"] < 0.02, r          # 2 % of the finger length, both fingers
        assert r["error_A"] == pytest.approx(r["error_B"], abs=1e-9)    # mirror symmetry


def test_tip_stiffness_against_fe_compliance(sur):
    rows = tip_stiffness(sur, GripperDesign(), FIELDS)
    assert rows[-1]["H"] == 0.2
    for r in rows:
        assert abs(r["err_Cyy"]) < 0.05 and abs(r["err_Ctt"]) < 0.05, r     # the target, incl. H = 0.2
        assert abs(r["err_Cyy"]) < 1e-3 and abs(r["err_Ctt"]) < 1e-3, r     # MuJoCo reproduces the exact chain
        assert abs(r["err_Cxx"]) < 0.03, r                                   # not calibrated: measured ≤ 2.3 %


def _fe_compliance(cp, H):
    return np.linalg.inv(cp.slice.stiffness(np.array([H]))[0])


@pytest.mark.parametrize("N", [6, 8, 12])
def test_calibrated_chain_has_the_fe_tip_compliance(sur, N):
    """The physical fact behind the default rule: the chain's analytic C_yy and C_θθ (at the field's rest shape)
    equal the FE's, for any N, at the table's fields and in between (linear interpolation of the table)."""
    d = GripperDesign(segments=N, object=None, gravity=False, table=False)
    assert d.stiffness == "calibrated"
    cp = GripperSim(d, sur).coupling
    assert cp.n_calibration_failed == 0 and cp.n_clipped == 0
    for H in (-0.2, -0.1, 0.0, 0.05, 0.1, 0.15, 0.2):             # table nodes
        q, k = cp.chain_parameters(H)
        C, Cf = compliance(cp.layout, q, k), _fe_compliance(cp, H)
        assert C[1, 1] == pytest.approx(Cf[1, 1], rel=1e-9) and C[2, 2] == pytest.approx(Cf[2, 2], rel=1e-9)
    for H in (-0.1234, 0.0123, 0.1777):                           # between the table's points
        q, k = cp.chain_parameters(H)
        C, Cf = compliance(cp.layout, q, k), _fe_compliance(cp, H)
        assert C[1, 1] == pytest.approx(Cf[1, 1], rel=1e-4) and C[2, 2] == pytest.approx(Cf[2, 2], rel=1e-4)


def test_calibrated_springs_carry_the_field_as_an_end_load(sur):
    """With the tip held at the programmed pose q(0), the springs' load k(H)·(q(H) − q(0)) is J0ᵀ·W for an end
    wrench W (no internal deformation): the magnetic couple's load path, whose end force is α·M̄r(1 − h_N)·H along y."""
    cp = GripperSim(GripperDesign(object=None, gravity=False, table=False), sur).coupling
    q0, _ = cp.chain_parameters(0.0)
    J0 = tip_jacobian(cp.layout, q0)
    for H in (0.025, 0.1, 0.2):
        q, k = cp.chain_parameters(H)
        tau = k * (q - q0)
        W, *_ = np.linalg.lstsq(J0.T, tau, rcond=None)
        assert np.linalg.norm(J0.T @ W - tau) < 1e-6 * np.linalg.norm(tau)
        assert abs(W[0]) < 1e-6 * abs(W[1])                            # a pure y force (plus a moment)
        assert 0.85 < W[1] / (cp.couple_per_area * H) < 1.0           # α: measured 0.90 … 0.95 on H ∈ (0, 0.2]


def test_calibration_failure_falls_back_with_a_counted_warning(sur, monkeypatch):
    real = coupling_mod.stiffness_calibrated

    def fail_half(d0, slope, cpa, f, C_yy, C_tt, k_ref, **kw):
        k, ok, a, b = real(d0, slope, cpa, f, C_yy, C_tt, k_ref, **kw)
        bad = C_yy > np.median(C_yy)                             # half of the rows "fail"
        return np.where(bad[:, None], np.nan, k), ok & ~bad, a, b

    monkeypatch.setattr(coupling_mod, "stiffness_calibrated", fail_half)
    d = GripperDesign(object=None, gravity=False, table=False)
    with pytest.warns(RuntimeWarning, match="field-response profile is used"):
        sim = GripperSim(d, sur)
    cp = sim.coupling
    n_rows = len(cp._table[1])
    assert 0 < cp.n_calibration_failed < n_rows and cp.stats()["calibration_failed_fields"] == cp.n_calibration_failed
    ref = GripperSim(d.replace(stiffness="field-response"), sur).coupling
    ok = cp.calibration["ok"]
    Kt, Kr = cp._table[3], ref._table[3]
    assert np.array_equal(Kt[~ok], Kr[~ok])                      # the fallback is the field-response profile
    assert np.all(np.isfinite(Kt))
    monkeypatch.undo()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert GripperSim(d, sur).coupling.n_calibration_failed == 0     # the real solve: no warning


def test_uniform_rule_has_exact_rotational_compliance(sur):
    rows = tip_stiffness(sur, GripperDesign(stiffness="tip-rotation"), (0.0, 0.1))
    for r in rows:
        assert abs(r["err_Ctt"]) < 1e-4      # Σ 1/k = C_θθ, the chain identity


def test_blocked_force_against_fe_grip_force_paper_case(sur):
    H90 = PAPER_SCALES.field_from_kA_m(90.0)
    fields = (0.0, 0.05, H90, 0.15, 0.2)
    fe = fe_blocked_forces(sur.table, 0.1, 1.0, fields)
    # the paper's case l_c = h, H0 = 90 kA/m: FE ≈ 0.0228 per unit width → 114 N/m
    f90 = np.hypot(*fe[H90])
    assert f90 == pytest.approx(0.0228, rel=0.01)
    assert PAPER_SCALES.force_per_width_to_N_per_m(f90) == pytest.approx(114.0, rel=0.01)
    rows, _ = blocked_force(sur, GripperDesign(), fields, fe=fe)
    assert len(rows) == 5
    for r in rows:
        assert r["pass"], r
        if r["error"] is not None:
            assert abs(r["error"]) < 0.10
            assert abs(r["direction_error_deg"]) < 5.0      # measured ≤ 3.5° (field-response: up to 29°)
    r90 = min(rows, key=lambda r: abs(r["H"] - H90))
    assert r90["mujoco_N"] == pytest.approx(1.14, rel=0.10)     # 10 mm wide finger
