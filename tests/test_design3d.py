"""``design`` with the 3-D finger (``DesignProblem(dimension=3)``, ``gripper-twin design --model 3-D FILE``):
every FE run is ``Finger3D`` at the finger's width, the fast path uses the shipped 3-D table (10 mm).

Measured (README "Design tools"): a 3-D FE run of the paper's program costs 1.2–1.4× a 2-D one at the default
accuracy, so designs run in 3-D throughout (no 2-D search + 3-D check)."""
from __future__ import annotations

import json

import pytest

from gripper_twin.cli import main
from gripper_twin.design import design
from gripper_twin.io import data_path
from gripper_twin.surrogate import Surrogate, default_table_path, load

COARSE = dict(mesh="coarse", steps=4, field_steps=1)
MODEL_3D = str(data_path("models", "paper_finger_3d", "model.toml"))
# the README's width effect on the paper finger's residual deflection (field_off: 3-D 24 % more than 2-D); the
# test asks for the smallest stage effect, 10 %
WIDTH_EFFECT = 0.10


def _fe3d_residual_mm(H_program):
    """Independent 3-D FE run (no design machinery, no cache): residual tip deflection in mm for h = 5 mm."""
    from gripper_twin.fe import Geometry, Model, SolverSettings, paper_program
    from gripper_twin.fe.finger3d import Finger3D

    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(mesh="coarse", dimension=3))
    return Finger3D(m).run(paper_program(H=H_program, steps=4, field_steps=1)).stages["field_off"].tip_uy * 5.0


def test_3d_residual_design_on_the_3d_table_is_verified_by_the_3d_fe():
    r = design("residual", 15.0, unknown="field", dimension=3, width_mm=10.0, **COARSE)
    assert r.path == "surrogate+FE" and r.met and abs(r.error_rel) <= 0.005
    assert _fe3d_residual_mm(r.H_program) == pytest.approx(r.value_fe, rel=1e-9)
    # the finite-width finger bends more than plane strain: at the 3-D design's field the 2-D finger stays short
    s2 = Surrogate(load(default_table_path(2)))
    res2_mm = float(s2.query(r.H_program, 1.0, 0.0, outputs=("tip",)).tip[..., 1]) * 5.0
    assert res2_mm < r.value_fe / (1.0 + WIDTH_EFFECT), (res2_mm, r.value_fe)
    assert r.to_dict()["design"]["dimension"] == 3


def test_cli_design_with_a_3d_model_file(tmp_path, capsys):
    out = tmp_path / "d.json"
    assert main(["design", "--model", MODEL_3D, "--target", "stroke", "--value", "4", "--accuracy", "draft",
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["design"]["dimension"] == 3 and d["design"]["width_mm"] == 10.0 and d["met"]
    assert "3-D finger, 10 mm wide" in capsys.readouterr().out


def test_cli_design_dimension_3_needs_a_width(capsys):
    assert main(["design", "--dimension", "3", "--target", "residual", "--value", "15"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--width-mm" in err[0], err
