"""MuJoCo's per-finger normal force on an object vs the FE contact solution of the same configuration (issue 18).

The reference is an independent method: the 2-D FE finger (the surrogate table's design and programming) against
a fixed rigid obstacle, augmented-Lagrangian contact, per unit width × the design's width. MuJoCo: the gripper
of gripper_twin.sim (two fingers driven by the 2-D surrogate, the object welded at the same finger-frame
position). Criterion of the issue per row: force within 10 %, contact location within one segment length.
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.sim import GripperDesign
from gripper_twin.sim.contact_validation import (FORCE_TARGET, ContactCase, FEContactReference, cases_from_text,
                                                 validate_contact)
from gripper_twin.surrogate import Surrogate, load
from gripper_twin.surrogate.table import default_table_path


@pytest.fixture(scope="module")
def sur():
    return Surrogate(load(default_table_path()))


@pytest.fixture(scope="module")
def fe(sur):
    return FEContactReference(sur.table, GripperDesign().H_program, steps_per_field=2)


@pytest.mark.slow
@pytest.mark.parametrize("case,fields", [(ContactCase("cylinder", 20.0, "mid"), (22.0, 90.0, 134.0)),
                                         (ContactCase("box", 20.0, "tip"), (22.0, 90.0, 134.0)),
                                         (ContactCase("cylinder", 10.0, "tip"), (22.0, 45.0))])
def test_mujoco_normal_force_within_10_percent_of_fe_contact(sur, fe, case, fields):
    """At mid-finger and 22 kA/m the chain must start from the FE's deflection at its first hinge
    (sim.chain.CentrelineFit.segment_angles): with chords between the FE's axis points MuJoCo's face lay 0.17 mm
    behind the FE's and the force was 22 % low. Over the tip at 22 kA/m the segments must be as long as the
    programmed FE axis chords (sim.chain.fitted_lengths) and the fingertip pad must not round the corner off by
    0.2 mm (sim.mjcf): with neither the box and the cylinder read 16 % and 12 % low."""
    rows = validate_contact(sur, GripperDesign(), [case], fields, fe=fe)
    seg = rows[0]["segment_mm"]
    assert seg == pytest.approx(50.0 / 8)
    for r in rows:
        assert r["fe_N"] > 0.25 and r["fe_penetration_mm"] <= 5e-3 + 1e-9, r  # in contact, tolerance 1e-3 h met
        assert abs(r["error"]) <= FORCE_TARGET, r
        assert abs(r["ds_mm"]) <= seg, r
        # the two mirror-image fingers push alike, so the weld holding the object carries (almost) nothing
        assert r["mujoco_B_N"] == pytest.approx(r["mujoco_N"], rel=1e-3), r
        assert r["object_shift_mm"] < 0.02, r
        assert np.isfinite([r["fe_N"], r["mujoco_N"]]).all()
    # where it is: the box over the tip touches the tip corner (s = L = 50 mm); the cylinder at mid-finger ≈ 25 mm
    want = 50.0 if case.place == "tip" else 25.0
    assert abs(rows[0]["fe_s_mm"] - want) < 2.0


@pytest.mark.slow
def test_fe_reference_does_not_depend_on_the_load_steps(sur, fe):
    """The 5 mm cylinder over the tip: 2 and 4 load steps per field give the same FE force at 22 / 45 / 90 kA/m
    (before the contact-jump control and the complementarity check, 2 steps tunnelled onto the end face in the
    first step, 13.0 N at 22 kA/m against 0.34 N, and 4 steps read 2.48 N at 90 kA/m against 1.62 N)."""
    from gripper_twin.sim.contact_validation import place_object
    from gripper_twin.units import Scales

    d = GripperDesign()
    sc = Scales(G_MAE_Pa=d.finger.G_MAE_Pa, h_m=d.finger.thickness_m)
    Hs = [sc.field_from_kA_m(f) for f in (22.0, 45.0, 90.0)]
    ob = place_object(fe.c, fe.programmed.u, ContactCase("cylinder", 5.0, "tip"), sc)
    forces = []
    for n in (2, 4):
        fe.steps_per_field = n
        try:
            rows = fe.run(ob, Hs)
            assert all(r.force is not None for r in rows), [r.failure for r in rows]   # a state at every field
            forces.append([float(np.linalg.norm(r.force)) for r in rows])
        finally:
            fe.steps_per_field = 2
    assert np.allclose(forces[0], forces[1], rtol=0.01), forces
    N_per = d.finger.G_MAE_Pa * d.finger.thickness_m * d.finger.width_m
    assert forces[0][0] * N_per < 1.0  # on the corner branch (≈ 0.34 N), not pushed by the end face (13 N)


def test_bad_cases_are_refused_naming_the_parameter():
    with pytest.raises(ParameterError, match="shape"):
        ContactCase("sphere", 10.0, "tip")
    with pytest.raises(ParameterError, match="place"):
        ContactCase("box", 10.0, "base")
    with pytest.raises(ParameterError, match="size_mm"):
        ContactCase("box", 0.0, "tip")
    with pytest.raises(ParameterError, match="--sizes-mm"):
        cases_from_text("box", "tip", "5,x", "90")


def test_cli_refuses_a_field_outside_the_surrogate_in_one_line(capsys):
    from gripper_twin.cli import main

    assert main(["sim", "validate-contact", "--sizes-mm", "10", "--fields-kA-m", "500"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "500" in err[0] and "kA/m" in err[0]


def test_cli_refuses_a_bad_field_on_a_3d_table_before_the_fe_work(capsys, monkeypatch):
    """The range check comes before programming the 3-D FE finger (minutes): refused in one line, FE never built."""
    import time

    from gripper_twin.cli import main
    from gripper_twin.sim import contact_validation3d

    def _no_fe(*a, **k):
        raise AssertionError("the 3-D FE finger was programmed before the field check")

    monkeypatch.setattr(contact_validation3d, "FEContactReference3D", _no_fe)
    t0 = time.perf_counter()
    assert main(["sim", "validate-contact", "--dimension", "3", "--sizes-mm", "10", "--fields-kA-m", "90,500"]) == 2
    assert time.perf_counter() - t0 < 10.0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "500" in err[0] and "kA/m" in err[0]


def test_3d_refusal_rows_carry_no_nan_and_print(monkeypatch):
    """FEContactReference3D.run when the FE refuses the second field: the first keeps its force (in-plane part),
    the refused one gets force None and the refusal (no NaN: the CLI writes the rows as JSON) and sets
    ``last_refusal``; the table prints '—' for it."""
    import json
    from types import SimpleNamespace

    from gripper_twin.errors import ConvergenceError
    from gripper_twin.fe.program import LoadState
    from gripper_twin.sim import contact_validation3d as cv3
    from gripper_twin.sim.contact_validation import format_rows

    class _Finger:          # logs the first field's state, then refuses (as ContactFinger3D.run would)
        contact_log = []

        def set_obstacle(self, ob):
            pass

        def with_history(self, state):
            return state

        def run(self, program, state=None):
            self.contact_log.append({"stage": "field0", "step": 2, "H": program.segments[0].H, "profile": None,
                                     "active_points": 0, "force_normal": [0.1, 0.2, 0.0], "patch": None,
                                     "penetration": 1e-4})
            raise ConvergenceError("Newton failed in segment 'field1': the tip slid off")

    monkeypatch.setattr(cv3, "Prism", lambda ob: ob)
    fe = object.__new__(cv3.FEContactReference3D)
    fe.finger, fe.c, fe.steps_per_field = _Finger(), None, 2
    fe.programmed = SimpleNamespace(load=LoadState(H=0.0))
    rows = fe.run(object(), [0.05, 0.1])
    assert rows[0].force.tolist() == [0.1, 0.2] and rows[1].force is None and rows[1].failure
    assert fe.last_refusal.startswith("Newton failed")
    json.dumps([[r.penetration, r.s_centroid] for r in rows], allow_nan=False)
    row = {"shape": "box", "size_mm": 5.0, "place": "tip", "H_kA_m": 90.0, "fe_N": None, "mujoco_N": 1.0,
           "error": None, "fe_s_mm": None, "mujoco_s_mm": None, "ds_mm": None, "direction_error_deg": None,
           "mujoco_gap0_mm": 0.0, "pass": False, "note": "FE refused"}
    assert "—" in format_rows([row]).splitlines()[1]
