"""Design tools (gripper_twin.design): FE-verified targets, unreachable targets, bracket and optimum logic.

FE runs use the coarse mesh with few steps (about 1 s each); the search logic is tested on analytic functions.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gripper_twin.design import DesignProblem, FEEvaluator, UnreachableTargetError, design
from gripper_twin.design.search import (Eval, NoSolution, Objective, Objective2D, brackets_for, find_root,
                                        least_x_reaching, maximize, maximize_2d, segments)
from gripper_twin.errors import ParameterError

COARSE = dict(mesh="coarse", steps=4, field_steps=1)


def _fe_residual_mm(H_program, h_N=0.1, length=10.0):
    """Independent FE run (no design machinery, no cache): residual tip deflection in mm for h = 5 mm."""
    from gripper_twin.fe import Cantilever, Geometry, Model, SolverSettings, paper_program

    m = Model(geometry=Geometry(length=length, h_N=h_N), solver=SolverSettings(mesh="coarse"))
    return Cantilever(m).run(paper_program(H=H_program, steps=4, field_steps=1)).stages["field_off"].tip_uy * 5.0


# ------------------------------------------------------------------------------------------ FE-verified designs

def test_residual_target_surrogate_path_met_by_fe_verification():
    r = design("residual", 15.0, unknown="field", **COARSE)
    assert r.path == "surrogate+FE"
    assert r.verification["ok"] and r.met
    assert abs(r.error_rel) <= 0.005
    # the verification is a real FE run: an independent run at the chosen field gives the same number
    assert _fe_residual_mm(r.H_program) == pytest.approx(r.value_fe, rel=1e-9)
    assert 0.0 < r.H_program_kA_m < 150.0
    assert r.timing["fe_runs"] >= 1 and r.timing["surrogate_queries"] > 0


def test_residual_target_fe_only_path_met():
    r = design("residual", 10.0, unknown="field", use_surrogate=False, n_scan=3, **COARSE)
    assert r.path.startswith("FE")
    assert abs(r.error_rel) <= 0.005
    assert r.timing["surrogate_queries"] == 0
    assert _fe_residual_mm(r.H_program) == pytest.approx(r.value_fe, rel=1e-9)


def test_stroke_target_surrogate_path():
    r = design("stroke", 5.0, unknown="field", **COARSE)
    assert r.path == "surrogate+FE" and abs(r.error_rel) <= 0.005
    v = r.verification
    # H_op defaults to the programming field: the stroke is the in-field minus the residual deflection
    assert v["stroke_mm"] == pytest.approx(v["tip_uy_mm"]["operate"] - v["tip_uy_mm"]["field_off"])
    assert v["tip_uy_mm"]["operate"] == pytest.approx(v["tip_uy_mm"]["cooled"], rel=2e-3)


def test_unreachable_target_states_best_reachable_value():
    with pytest.raises(UnreachableTargetError) as ei:
        design("residual", 25.0, unknown="field", max_field_kA_m=60.0, **COARSE)
    e = ei.value
    msg = str(e)
    assert "\n" not in msg  # the CLI prints the first line only
    assert "unreachable" in msg and "best reachable" in msg and "maximum field (60 kA/m)" in msg
    assert e.fe_confirmed and e.limited_by == "upper bound"
    assert e.best_design["H_program_kA_m"] == pytest.approx(60.0)
    from gripper_twin.units import PAPER_SCALES

    assert e.best_value == pytest.approx(_fe_residual_mm(PAPER_SCALES.field_from_kA_m(60.0)), rel=1e-9)
    assert f"{e.best_value:.4g} mm" in msg


def test_grip_program_matches_fe_grip_force():
    from gripper_twin.fe.grip import grip_force

    prob = DesignProblem(target="force", value=1.0, unknown="hN", H_program_kA_m=89.2, max_field_kA_m=100.0,
                         mesh="coarse", steps=2, field_steps=2)
    ev = FEEvaluator(prob)
    pt = ev.run(prob.H_program_fixed, 0.1)
    g = grip_force(prob.model_for(0.1), H_program=prob.H_program_fixed, H_grip=prob.H_op(prob.H_program_fixed),
                   patch="tip", steps=2)
    assert pt.force == pytest.approx(g.magnitude, rel=1e-9)
    assert ev.eval(prob.H_program_fixed, 0.1).value == pytest.approx(g.newtons(0.01), rel=1e-9)


def test_cli_design_writes_plot_and_json(tmp_path, capsys):
    from gripper_twin.cli import main

    png, js = tmp_path / "d.png", tmp_path / "d.json"
    rc = main(["design", "--target", "residual", "--value", "15", "--unit", "mm", "--unknown", "field",
               "--mesh", "coarse", "--steps", "4", "--field-steps", "1", "--plot", str(png), "--json", str(js)])
    assert rc == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    d = json.loads(js.read_text())
    assert d["met"] and abs(d["error_rel"]) <= 0.005 and d["unit"] == "mm"
    assert d["design"]["h_N"] == 0.1 and 0 < d["design"]["H_program_kA_m"] < 150
    rc = main(["design", "--target", "residual", "--value", "25", "--max-field-kA-m", "60", "--mesh", "coarse",
               "--steps", "4", "--field-steps", "1"])
    err = capsys.readouterr().err
    assert rc == 2 and "best reachable" in err and err.count("\n") == 1
    assert main(["design", "--target", "force", "--value", "3", "--unit", "mm"]) == 2  # unit does not fit


def test_problem_validation():
    with pytest.raises(ParameterError, match="target"):
        DesignProblem(target="bend-more")
    with pytest.raises(ParameterError, match="unit"):
        DesignProblem(target="force", value=1.0, unit="mm")
    with pytest.raises(ParameterError, match="value"):
        DesignProblem(target="residual", value=-3.0)
    with pytest.raises(ParameterError, match="unknown"):
        DesignProblem(unknown="field", H_program_kA_m=50.0)
    with pytest.raises(ParameterError, match="H_op"):
        DesignProblem(target="stroke", value=1.0, H_op_kA_m=500.0, max_field_kA_m=150.0)
    p = DesignProblem(target="residual", value="max", length_mm=60, thickness_mm=6)
    assert p.maximise and p.length == pytest.approx(10.0) and p.to_si(1.0) == pytest.approx(6.0)


# ------------------------------------------------------------------------------------------ bracket logic

def test_monotone_brackets_from_a_scan():
    obj = Objective(lambda x: Eval(math.sin(x)))
    r = find_root(obj, np.linspace(0, 3, 5), 0.5, xtol=1e-12, ftol=1e-14)
    assert r.point.x == pytest.approx(math.asin(0.5), abs=1e-10)
    assert r.brackets == [(0.0, 0.75), (2.25, 3.0)]  # both crossings bracketed by consecutive scan points
    hi = find_root(Objective(lambda x: Eval(math.sin(x))), np.linspace(0, 3, 5), 0.5, xtol=1e-12, ftol=1e-14,
                   prefer="high")
    assert hi.point.x == pytest.approx(math.pi - math.asin(0.5), abs=1e-10)
    # each bracket is monotone: its ends lie on both sides of the target
    for a, b in brackets_for(segments(obj, 0, 3), 0.5):
        assert (a.value - 0.5) * (b.value - 0.5) < 0


def test_early_stop_within_ftol_saves_evaluations():
    calls = []

    def f(x):
        calls.append(x)
        return Eval(x ** 3)
    r = find_root(Objective(f), [0.0, 1.0, 2.0], 2.0, xtol=1e-12, ftol=1e-3)
    assert abs(r.point.value - 2.0) <= 1e-3
    assert len(calls) < 12


def test_no_bracket_reports_best_reachable():
    obj = Objective(lambda x: Eval(math.sin(x)))
    with pytest.raises(NoSolution) as ei:
        find_root(obj, np.linspace(0, 3, 5), 1.2, xtol=1e-8, ftol=1e-12)
    e = ei.value
    assert e.best.x == pytest.approx(math.pi / 2, abs=1e-3) and e.best.value == pytest.approx(1.0, abs=1e-6)
    assert e.limited_by == "interior maximum" and e.direction == "above"
    with pytest.raises(NoSolution) as ei:  # monotone: limited by the upper end
        find_root(Objective(lambda x: Eval(x)), [0, 0.5, 1], 2.0, xtol=1e-8, ftol=1e-12)
    assert ei.value.best.x == 1.0 and ei.value.limited_by == "upper bound"


def test_constraint_boundary_limits_the_bracket():
    # f = x², constraint x <= 1 (margin 1 − x): a target of 2 lies beyond the constraint
    obj = Objective(lambda x: Eval(x * x, {"limit": 1.0 - x}))
    with pytest.raises(NoSolution) as ei:
        find_root(obj, np.linspace(0, 2, 5), 2.0, xtol=1e-9, ftol=1e-9)
    assert ei.value.best.x == pytest.approx(1.0, abs=1e-6) and ei.value.limited_by == "limit"
    # a target inside the feasible part is found; the crossing beyond the boundary is not used
    obj = Objective(lambda x: Eval(math.sin(3 * x), {"limit": 1.0 - x}))
    r = find_root(obj, np.linspace(0, 2, 9), 0.5, xtol=1e-12, ftol=1e-14, prefer="high")
    assert r.point.x <= 1.0 + 1e-9 and math.sin(3 * r.point.x) == pytest.approx(0.5)
    # a failed evaluation is never part of a bracket
    obj = Objective(lambda x: Eval(x, error="diverged") if 0.4 < x < 0.6 else Eval(x))
    segs = segments(obj, 0, 1) if [obj(x) for x in (0, 0.25, 0.5, 0.75, 1)] else None
    assert all(not (a.x < 0.5 < b.x) for a, b in brackets_for(segs, 0.5))


# ------------------------------------------------------------------------------------------ optimum finder

def test_maximize_interior_bound_and_constraint():
    r = maximize(Objective(lambda x: Eval(1 - (x - 0.3) ** 2)), np.linspace(0, 1, 6), xatol=1e-5)
    assert r.point.x == pytest.approx(0.3, abs=1e-4) and r.limited_by == "interior"
    assert r.bracket[0] <= 0.3 <= r.bracket[1]
    r = maximize(Objective(lambda x: Eval(x)), np.linspace(0, 1, 4), xatol=1e-5)
    assert r.point.x == 1.0 and r.limited_by == "upper bound"
    r = maximize(Objective(lambda x: Eval(x, {"c": (0.7 - x) / 0.7})), np.linspace(0, 1, 6), xatol=1e-7)
    assert r.point.x == pytest.approx(0.7, abs=1e-6) and r.limited_by == "c"
    # a local scan inside wider bounds walks on to bracket the maximum
    r = maximize(Objective(lambda x: Eval(-(x - 0.8) ** 2)), [0.1, 0.2, 0.3], xatol=1e-6, lo=0.0, hi=1.0)
    assert r.point.x == pytest.approx(0.8, abs=1e-5)


def test_maximize_2d_and_least_field_reaching_a_value():
    def f(H, h):  # monotone in H, maximum over h at h = 0.1 (like Fig. 7 at each field)
        return Eval(H * (1 - math.log(h / 0.1) ** 2))
    xs, ys = [0.25, 0.5, 0.75, 1.0], np.geomspace(0.02, 0.4, 7)
    r = maximize_2d(Objective2D(f), xs, ys, xatol=1e-4, yatol=1e-4)
    assert r.x == 1.0 and r.y == pytest.approx(0.1, rel=2e-3) and r.point.value == pytest.approx(1.0, abs=1e-5)
    assert r.limited_by == "x: upper bound; y: interior"
    r = least_x_reaching(Objective2D(f), xs, ys, 0.6, xtol=1e-8, yatol=1e-4, ftol=1e-6, lo=0.0)
    assert r.x == pytest.approx(0.6, abs=1e-4) and r.y == pytest.approx(0.1, rel=5e-3)
    with pytest.raises(NoSolution) as ei:
        least_x_reaching(Objective2D(f), xs, ys, 1.5, xtol=1e-8, yatol=1e-4, ftol=1e-6, lo=0.0)
    assert ei.value.best.value == pytest.approx(1.0, abs=1e-4) and ei.value.limited_by == "upper bound"
