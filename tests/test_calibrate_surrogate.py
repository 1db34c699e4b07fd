"""The surrogate table as the calibration's forward model (gripper_twin/calibrate/surrogate_forward.py), checked
against the FE forward model, and its refusal (the FE runs) outside the table's coverage."""
from __future__ import annotations

import numpy as np

from gripper_twin.calibrate import calibrate
from gripper_twin.calibrate.data import Dataset
from gripper_twin.calibrate.experiment import experiment_for
from gripper_twin.calibrate.forward import ForwardModel
from gripper_twin.calibrate.surrogate_forward import SurrogateForward
from gripper_twin.io import data_path
from gripper_twin.model_file import load_model_file

PAPER = str(data_path("models", "paper_finger", "model.toml"))
AT_TABLE = {"solver.mesh": "default"}        # the shipped table's discretisation (P2, mesh default)
MR = "mae.remanent_magnetization_kA_m"
FIELDS = np.array([10.0, 40.0, 80.0, 120.0])   # kA/m


def _sweep(mf, y=None, sigma=None, response="tip_deflection_mm"):
    d = Dataset("d.csv", "field", response, FIELDS, np.ones(len(FIELDS)) if y is None else y, sigma, "0")
    return experiment_for(d)


def test_table_predicts_the_fe_sweep_at_another_Mr():
    """M_r scales out of the table (the magnetic dead load is bilinear in M_r and H): at M_r = 200 and 300 kA/m
    (the table's finger has 245) the table's sweep equals the FE's within the table's held-out accuracy (0.5 %)."""
    mf = load_model_file(PAPER, AT_TABLE)
    for response, mrs in (("tip_deflection_mm", (200.0, 300.0)), ("tip_rotation_deg", (300.0,))):
        fe = ForwardModel(mf, [_sweep(mf, response=response)])
        sf = SurrogateForward(fe)
        for mr in mrs:
            assert sf.covers({MR: mr}) is None
            table = sf.predict({MR: mr})[0]
            assert fe.runs == 0 and sf.table_evaluations > 0
            ref = ForwardModel(mf, [_sweep(mf, response=response)]).predict({MR: mr})[0]
            assert np.allclose(table, ref, rtol=5e-3, atol=0), (response, mr, table, ref)


def test_surrogate_calibration_without_fe_runs():
    """M_r fitted to FE data (2 % noise, truth 220 kA/m) through the table: no FE run, the truth inside the 95 %
    interval, and the FE at the fitted value gives the table's predictions (so it is the FE fit, to 0.5 %)."""
    mf = load_model_file(PAPER, AT_TABLE)
    y0 = ForwardModel(mf, [_sweep(mf)]).predict({MR: 220.0})[0]
    s = 0.02 * np.abs(y0)
    y = y0 + s * np.random.default_rng(2).standard_normal(4)
    d = Dataset("d.csv", "field", "tip_deflection_mm", FIELDS, y, s, "0")
    cal = calibrate(mf, [d], [MR], forward="surrogate")
    assert cal.fit.runs == 0 and not cal.forward.refusals
    lo, hi = cal.report.intervals[MR]
    assert lo <= 220.0 <= hi
    fe = ForwardModel(mf, [experiment_for(d)]).predict(cal.values)[0]
    assert np.allclose(cal.fit.predictions[0], fe, rtol=5e-3, atol=0)


def test_refusal_outside_the_table_runs_the_fe(tmp_path):
    """Not covered, so the FE runs and the reason is named: another mesh than the table's, a different G (it
    changes the NiTi/MAE stiffness ratio), a field that M_r scales beyond the table's range, a program."""
    tiny = load_model_file(PAPER, {"solver.mesh": "10,1,2"})
    fe = ForwardModel(tiny, [_sweep(tiny)])
    sf = SurrogateForward(fe)
    y = sf.predict({MR: 230.0})[0]
    assert fe.runs == 1 and "solver.mesh" in sf.refusals[-1]
    assert np.allclose(y, ForwardModel(tiny, [_sweep(tiny)]).predict({MR: 230.0})[0], rtol=1e-9, atol=0)
    mf = load_model_file(PAPER, AT_TABLE)
    sf = SurrogateForward(ForwardModel(mf, [_sweep(mf)]))
    assert "niti.E_A" in sf.covers({"mae.shear_modulus_kPa": 1100.0, MR: 245.0})
    assert "outside the table's H range" in sf.covers({MR: 400.0})      # 120 kA/m × 400/245 > 0.2 √(G/μ0)
    path = tmp_path / "p.toml"
    path.write_text('[initial]\nfield_angle_deg = 90.0\ntemperature_K = 313.0\n'
                    + "".join(f'[[segments]]\nname = "f{i}"\nsteps = 1\nfield_kA_m = {h:g}\n'
                              for i, h in enumerate(FIELDS)))
    prog = experiment_for(_sweep(mf).data, str(path))
    assert "default field sweep" in SurrogateForward(ForwardModel(mf, [prog])).covers({MR: 245.0})


def test_cli_forward_surrogate(tmp_path, capsys):
    """``calibrate --forward surrogate``: a model file at the table's mesh is fitted without FE runs (the written
    file's M_r interval contains the truth); the shipped model file (mesh medium) is refused with the reason on
    one line and fitted by the FE."""
    from gripper_twin.calibrate.data import write_csv
    from gripper_twin.cli import main
    from gripper_twin.model_file import write_model_file

    mf = load_model_file(PAPER, AT_TABLE)
    write_model_file(tmp_path / "m.toml", mf.model, mf.scales, steps=mf.steps, field_steps=mf.field_steps, name="t")
    y0 = ForwardModel(mf, [_sweep(mf)]).predict({MR: 230.0})[0]
    s = 0.02 * np.abs(y0)
    csv = tmp_path / "d.csv"
    write_csv(csv, "field_kA_m", FIELDS, "tip_deflection_mm", y0 + s * np.random.default_rng(4).standard_normal(4), s)
    out = tmp_path / "cal.toml"
    capsys.readouterr()
    assert main(["calibrate", "--model", str(tmp_path / "m.toml"), "--data", str(csv), "--fit", MR,
                 "--forward", "surrogate", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "0 FE runs" in text and "did not cover" not in text, text
    lo, hi = load_model_file(out).provenance["ci95"]["mae__remanent_magnetization_kA_m"]
    assert lo <= 230.0 <= hi
    tiny = tmp_path / "tiny.toml"
    t = load_model_file(PAPER, {"solver.mesh": "10,1,2"})
    write_model_file(tiny, t.model, t.scales, steps=t.steps, field_steps=t.field_steps, name="t")
    assert main(["calibrate", "--model", str(tiny), "--data", str(csv), "--fit", MR, "--forward", "surrogate"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "did not cover" in ln]
    assert len(lines) == 1 and "solver.mesh" in lines[0]
