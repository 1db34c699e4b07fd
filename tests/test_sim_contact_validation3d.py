"""MuJoCo's per-finger normal force held to FE contact of the 3-D finger (issue 18, 3-D part).

The reference is an independent method: the 3-D FE finger of the 3-D surrogate table's design (hex20r, half
model, programmed with the paper's protocol) against a fixed rigid obstacle spanning its width, augmented-Lagrangian
contact, the whole finger's force. MuJoCo: the gripper driven by the 3-D table (models/paper_finger_3d). The
issue's criterion per row: force within 10 %, contact location within one segment length.
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.sim import GripperDesign
from gripper_twin.sim.contact_validation import FORCE_TARGET, ContactCase, validate_contact
from gripper_twin.sim.contact_validation3d import FEContactReference3D
from gripper_twin.surrogate import Surrogate, default_table_path, load


@pytest.fixture(scope="module")
def sur3():
    return Surrogate(load(default_table_path(3)))


@pytest.fixture(scope="module")
def fe3(sur3):
    return FEContactReference3D(sur3.table, GripperDesign().H_program, steps_per_field=2)


@pytest.mark.slow
@pytest.mark.parametrize("case", [ContactCase("cylinder", 20.0, "tip"), ContactCase("cylinder", 20.0, "mid")])
def test_mujoco_normal_force_within_10_percent_of_3d_fe_contact(sur3, fe3, case):
    d = GripperDesign(surrogate=str(default_table_path(3)))
    rows = validate_contact(sur3, d, [case], (45.0, 90.0), fe=fe3)
    for r in rows:
        assert r["fe_N"] > 0.5 and r["fe_penetration_mm"] <= 5e-3 + 1e-9, r     # in contact, tolerance 1e-3 h met
        assert abs(r["error"]) <= FORCE_TARGET, r
        assert abs(r["ds_mm"]) <= r["segment_mm"], r
        assert np.isfinite([r["fe_N"], r["mujoco_N"]]).all()
    want = 50.0 if case.place == "tip" else 25.0
    assert abs(rows[0]["fe_s_mm"] - want) < 2.0
