"""``sim validate`` on the 3-D surrogate table (``models/paper_finger_3d``): the MuJoCo fingers driven by the
3-D table held to the 3-D FE finger (``Finger3D`` through ``make_finger``), forces in N without a width factor.

Measured (``gripper-twin sim validate --dimension 3``, README "MuJoCo gripper"): free tip ≤ 0.26 % of L, C_yy and
C_θθ within 0.01 %, blocked force −3.0 … +1.5 %, all targets met (2-D table: 0.32 %, 0.01 %, +1.5 … +5.3 %).
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.fe.grip import grip_force
from gripper_twin.sim import GripperDesign
from gripper_twin.sim.validate import (BLOCKED_TARGET, FREE_TIP_TARGET, STIFFNESS_TARGET, blocked_force,
                                       fe_blocked_forces, free_tip, tip_stiffness)
from gripper_twin.surrogate import Surrogate, default_table_path, load


@pytest.fixture(scope="module")
def sur3():
    return Surrogate(load(default_table_path(3)))


def test_free_tip_and_whole_finger_compliance_of_the_3d_table(sur3):
    """The chain's compliance is measured with loads in newtons (xfrc_applied); read in the 3-D table's basis
    (the whole finger, force unit G·h², no width) it equals the table's: a per-width reading (unit G·h·w) would be
    off by the factor w/h = 2. Free tip within the issue's 2 % of L."""
    d = GripperDesign(surrogate=str(default_table_path(3)))
    for r in free_tip(sur3, d, (0.0, 0.2)):
        assert r["error"] < FREE_TIP_TARGET, r
    rows = tip_stiffness(sur3, d, (0.0, 0.2))
    for r in rows:
        assert abs(r["err_Cyy"]) < 1e-3 and abs(r["err_Ctt"]) < 1e-3, r       # well inside the 5 % target
        assert abs(r["err_Cyy"]) < STIFFNESS_TARGET
    # SI: C [m/N] = C̄ / (G h) for the whole finger (G = 1 MPa, h = 5 mm)
    r0 = rows[0]
    assert r0["C_yy_fe_SI_m_per_N"] == pytest.approx(r0["C_fe"][1][1] / (1e6 * 0.005), rel=1e-12)


@pytest.mark.slow
def test_blocked_force_of_the_3d_table_against_the_3d_fe():
    """The FE reference of a 3-D table is the 3-D finger: its chained held segments (one run) give the same end-face
    reaction as an independent ``grip_force`` run of ``Finger3D`` (path independence at constant temperature), and
    MuJoCo's weld reaction in N is within the 10 % target of it."""
    sur3 = Surrogate(load(default_table_path(3)))
    design = sur3.table.spec.design
    fe = fe_blocked_forces(sur3.table, 0.1, 1.0, (0.1,))
    assert fe["dimension"] == 3
    g = grip_force(design.model(), H_program=0.1, H_grip=0.1, steps=design.steps)
    assert np.hypot(*fe[0.1]) == pytest.approx(g.magnitude, rel=1e-5)
    rows, _ = blocked_force(sur3, GripperDesign(surrogate=str(default_table_path(3))), (0.1,), fe=fe)
    (r,) = rows
    assert abs(r["error"]) < BLOCKED_TARGET, r
    # N: per width (G h) × the 10 mm width, which for a 3-D table is the finger's own, not an assumption
    assert r["fe_N"] == pytest.approx(r["fe_N_per_m"] * 0.01, rel=1e-12)
