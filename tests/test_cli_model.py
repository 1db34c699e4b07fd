"""``--model FILE``, ``--width-mm``, ``--dimension`` on the commands that build a model (issue 14 items 2-3).

The expected values come from outside the wiring: the shipped paper file IS the built-in finger (so both must
give the same stages), and dimensional analysis (eq. 8): a finger with every length x 2 and every stress x 2
(fields x sqrt 2) has the same dimensionless response, its millimetres x 2 and its forces x G h w = x 8 at
twice the width.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from gripper_twin.cli import build_parser, main
from gripper_twin.cli.common import model_file_from_args
from gripper_twin.model_file import finger_mismatch

REPO = Path(__file__).resolve().parents[1]
PAPER = str(REPO / "models" / "paper_finger" / "model.toml")
SPEC_SI = str(REPO / "envs" / "programs" / "paper_heat_si.toml")
TINY = ["--mesh", "4,1,1", "--steps", "1"]

# The paper's finger with h = 10 mm and G_MAE = 2 MPa: lengths x 2, moduli x 2 (NiTi too), c0 in 1/MPa / 2,
# M_r x sqrt(2) (fields scale with sqrt(G / mu0)); temperatures and dimensionless constants unchanged.
SCALED = """
name = "scaled_finger"
[geometry]
length_mm = 100.0
thickness_mm = 10.0
niti_thickness_mm = 1.0
width_mm = 20.0
[mae]
shear_modulus_kPa = 2000.0
lame_kPa = 200000.0
remanent_magnetization_kA_m = {Mr}
[niti]
E_A_MPa = 168000.0
E_M_MPa = 56000.0
c0_per_MPa = 0.1415e-3
""".format(Mr=245.3171 * math.sqrt(2.0))


def _run_json(capsys, argv):
    assert main([*argv, "--json", "-"]) == 0
    cap = capsys.readouterr()
    return json.loads(cap.out), cap.err


def _stages(d):
    return {s["name"]: s for s in d["stages"]}


@pytest.fixture
def scaled(tmp_path):
    p = tmp_path / "scaled.toml"
    p.write_text(SCALED)
    return str(p)


def test_the_built_in_defaults_are_the_paper_model_file():
    sub = build_parser()._subparsers._group_actions[0].choices
    builtin = model_file_from_args(sub["program"].parse_args([]))
    mf = model_file_from_args(sub["program"].parse_args(["--model", PAPER]))
    m = builtin.model
    assert finger_mismatch(mf.model, m.geometry.h_N, m.geometry.length, m.niti, m.mae) is None
    assert mf.model.solver == m.solver and (mf.steps, mf.field_steps) == (builtin.steps, builtin.field_steps)
    assert mf.scales == builtin.scales
    assert mf.width_m == pytest.approx(0.010) and builtin.width_m is None   # the file states 10 mm; built-in: plane strain


def test_program_with_the_paper_file_gives_the_default_stages(capsys):
    base, _ = _run_json(capsys, ["program", *TINY])
    withfile, err = _run_json(capsys, ["program", *TINY, "--model", PAPER])
    assert "paper_finger: length 50 mm, thickness 5 mm" in err        # the echo names the model file
    assert withfile["model_summary"].startswith("paper_finger:") and withfile["model_file"] == PAPER
    a, b = _stages(base), _stages(withfile)
    assert a.keys() == b.keys() == {"field_on", "cooled", "field_off"}
    for k in a:
        for q in ("tip_ux", "tip_uy", "tip_rotation", "tip_uy_mm"):
            # M_r in the file is 245.3171 kA/m = 0.2750000 x 892.062: equal to the built-in 0.275 to 1e-7
            assert b[k][q] == pytest.approx(a[k][q], rel=1e-5, abs=1e-9), (k, q)


def test_a_scaled_finger_has_the_same_dimensionless_response_and_twice_the_millimetres(capsys, scaled):
    paper, _ = _run_json(capsys, ["program", *TINY, "--model", PAPER])
    big, err = _run_json(capsys, ["program", *TINY, "--model", scaled])
    assert "scaled_finger" in err and "mm for h = 10 mm, G_MAE = 2 MPa" in err
    a, b = _stages(paper), _stages(big)
    assert b["cooled"]["tip_uy"] > 1.0                                 # a real bend, not a trivially equal zero
    for k in a:
        for q in ("tip_ux", "tip_uy", "tip_rotation"):
            assert b[k][q] == pytest.approx(a[k][q], rel=1e-7, abs=1e-10), (k, q)
        for q in ("tip_ux_mm", "tip_uy_mm"):
            assert b[k][q] == pytest.approx(2.0 * a[k][q], rel=1e-7, abs=1e-9), (k, q)


def test_an_si_program_file_uses_the_model_files_field_unit(capsys, scaled, tmp_path):
    # the SI program at the scaled finger's field unit (x sqrt 2) is the same dimensionless program
    spec = tmp_path / "scaled_heat_si.toml"
    spec.write_text(Path(SPEC_SI).read_text().replace("89.2062", repr(89.2062 * math.sqrt(2.0))))
    paper, _ = _run_json(capsys, ["program", *TINY, "--model", PAPER, "--spec", SPEC_SI])
    big, _ = _run_json(capsys, ["program", *TINY, "--model", scaled, "--spec", str(spec)])
    a, b = _stages(paper), _stages(big)
    assert "heated" in a and a["field_on"]["H"] == pytest.approx(0.1, rel=1e-5)
    for k in a:
        assert b[k]["H"] == pytest.approx(a[k]["H"], rel=1e-7, abs=1e-12)
        assert b[k]["tip_uy"] == pytest.approx(a[k]["tip_uy"], rel=1e-6, abs=1e-9)
        assert b[k]["tip_uy_mm"] == pytest.approx(2 * a[k]["tip_uy_mm"], rel=1e-6, abs=1e-9)


def test_grip_force_is_linear_in_the_width_and_scales_as_G_h_w(capsys, scaled):
    f10, _ = _run_json(capsys, ["grip-force", *TINY, "--model", PAPER])
    f25, _ = _run_json(capsys, ["grip-force", *TINY, "--model", PAPER, "--width-mm", "25"])
    assert f10["width_mm"] == pytest.approx(10.0) and f25["width_mm"] == pytest.approx(25.0)
    assert f10["force_N"] > 0.1
    assert f25["force_N"] == pytest.approx(2.5 * f10["force_N"], rel=1e-12)
    # the scaled finger at 2x width: same dimensionless force, N x (2 G)(2 h)(2 w) = x 8, at 2x the grip field
    big, _ = _run_json(capsys, ["grip-force", *TINY, "--model", scaled, "--H-kA-m", repr(90.0 * math.sqrt(2.0))])
    assert big["force_dimensionless"] == pytest.approx(f10["force_dimensionless"], rel=1e-6)
    assert big["force_N"] == pytest.approx(8.0 * f10["force_N"], rel=1e-6)


def test_explicit_knobs_override_the_file():
    sub = build_parser()._subparsers._group_actions[0].choices
    mf = model_file_from_args(sub["program"].parse_args(
        ["--model", PAPER, "--hN", "0.2", "--length", "8", "--width-mm", "12", "--accuracy", "draft", "--steps", "3"]))
    assert (mf.model.geometry.h_N, mf.model.geometry.length) == (0.2, 8.0)
    assert mf.width_m == pytest.approx(0.012) and (mf.steps, mf.field_steps) == (3, 3)
    from gripper_twin.fe.presets import accuracy_preset
    assert mf.model.solver.mesh == accuracy_preset("draft").mesh
    assert mf.scales.h_m == pytest.approx(0.005)      # the dimensionless knobs keep the file's scales


def test_the_field_in_kA_m_is_converted_with_the_model_files_scales(scaled):
    sub = build_parser()._subparsers._group_actions[0].choices
    from gripper_twin.cli.common import field_from_args
    args = sub["program"].parse_args(["--model", scaled, "--H-kA-m", repr(89.2062 * math.sqrt(2.0))])
    assert field_from_args(args, "--H", model_file_from_args(args).scales) == pytest.approx(0.1, rel=1e-5)


@pytest.mark.parametrize("argv, needles", [
    (["program", "--model", "{missing}"], ("missing.toml", "does not exist")),
    (["program", "--model", "{bad}"], ("geometry.lenght_mm",)),
    (["program", "--model", PAPER, "--width-mm", "0"], ("--width-mm", "(0, 10000")),
    (["program", "--model", PAPER, "--width-mm", "-3"], ("--width-mm",)),
    (["grip-force", "--model", PAPER, "--width-mm", "0"], ("--width-mm",)),
    (["program", "--model", PAPER, "--dimension", "4"], ("--dimension", "4")),
    (["program", "--dimension", "3"], ("--dimension 3 needs --width-mm",)),
    (["program", "--model", "{plane}", "--dimension", "3"], ("solver.dimension = 3 needs geometry.width_mm",)),
    (["grip-force", "--model", PAPER, "--h-mm", "4"], ("--h-mm", "--model")),
    (["grip-force", *TINY, "--model", "{plane}"], ("needs the finger's width", "--width-mm")),
])
def test_bad_model_input_is_one_line_and_exit_2(capsys, tmp_path, argv, needles):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(PAPER).read_text().replace("length_mm", "lenght_mm"))
    plane = tmp_path / "plane.toml"
    plane.write_text(Path(PAPER).read_text().replace("width_mm = 10.0", ""))
    argv = [a.format(missing=tmp_path / "missing.toml", bad=bad, plane=plane) for a in argv]
    try:
        rc = main(argv)
    except SystemExit as e:
        rc = e.code
    err = capsys.readouterr().err
    lines = err.strip("\n").splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert lines[0].startswith("gripper-twin") and "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])


def test_dimension_3_runs_the_3d_finger_or_is_refused_never_2d(capsys):
    import gripper_twin.fe as fe
    from gripper_twin.cli.common import finger_solver

    sub = build_parser()._subparsers._group_actions[0].choices
    mf = model_file_from_args(sub["program"].parse_args(["--model", PAPER, "--dimension", "3", "--mesh", "coarse"]))
    assert mf.model.solver.dimension == 3 and mf.width_m == pytest.approx(0.010)
    if hasattr(fe, "make_finger"):
        assert finger_solver(mf.model).dim == 3          # the 3-D finger, not the plane-strain Cantilever
    else:
        for cmd in ("program", "grip-force"):
            assert main([cmd, *TINY, "--model", PAPER, "--dimension", "3"]) == 2
            err = capsys.readouterr().err
            assert "dimension 3 needs the 3-D solver" in err and len(err.strip().splitlines()) == 1


def test_stages_on_the_2d_surrogate_refuse_a_3d_model_file(capsys, tmp_path):
    """A 3-D model file never runs on the plane-strain table: with the 2-D table named it is refused naming the key;
    without a table it gets the shipped 3-D one (tests/test_surrogate3d.py)."""
    from gripper_twin.surrogate import default_table_path

    p = tmp_path / "paper3d.toml"
    p.write_text(Path(PAPER).read_text().replace("dimension = 2 ", "dimension = 3 "))
    assert main(["surrogate", "query", "--model", str(p), "--table", str(default_table_path(2))]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "solver.dimension = 3 but the surrogate table is 2-D" in err[0], err
    assert main(["surrogate", "query", "--model", str(p)]) == 0
    assert "3-D table" in capsys.readouterr().out


# ------------------------------------------------------------------ stages built on a table or a design


def _neo(tmp_path):
    p = tmp_path / "neo.toml"
    p.write_text(Path(PAPER).read_text().replace('law = "svk"', 'law = "neohooke"'))
    return str(p)


def test_surrogate_query_for_a_scaled_finger_scales_mm_and_stiffness_by_dimensional_analysis(capsys, scaled):
    q = ["surrogate", "query", "--H", "0.05"]
    paper, _ = _run_json(capsys, [*q, "--model", PAPER])
    big, _ = _run_json(capsys, [*q, "--model", scaled])       # same dimensionless finger: the paper's table applies
    assert big["inputs"]["width_mm"] == pytest.approx(20.0) and big["inputs"]["h_mm"] == pytest.approx(10.0)
    assert big["tip"] == pytest.approx(paper["tip"], rel=1e-12)
    assert big["tip_mm"] == pytest.approx([2 * v for v in paper["tip_mm"]], rel=1e-9)
    # entry (i, j) x G w h^(a_i + a_j), a = (0, 0, 1): x 4 (force/displacement), x 8 (coupling), x 16 (moment/rotation)
    k, K = paper["stiffness_SI"], big["stiffness_SI"]
    for i, j, f in ((1, 1, 4.0), (0, 2, 8.0), (2, 2, 16.0)):
        assert K[i][j] == pytest.approx(f * k[i][j], rel=1e-9)


@pytest.mark.parametrize("argv", [
    ["surrogate", "query", "--model", "{neo}"],
    ["grasp", "--quiet", "--model", "{neo}"],
    ["scene", "run", "--no-rerun", "--model", "{neo}"],
])
def test_a_finger_the_table_was_not_built_for_is_refused_naming_the_key(capsys, tmp_path, argv):
    argv = [a.format(neo=_neo(tmp_path)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "mae.law" in err[0] and "'neohooke'" in err[0], err


def test_scene_run_refuses_another_thickness(capsys, scaled):
    assert main(["scene", "run", "--no-rerun", "--model", scaled]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "geometry.thickness_mm = 10" in err[0], err


def test_grasp_builds_the_model_files_finger(scaled):
    from gripper_twin.cli.sim import _design_from_args

    sub = build_parser()._subparsers._group_actions[0].choices
    f = _design_from_args(sub["grasp"].parse_args(["--model", scaled])).finger
    assert (f.length_m, f.thickness_m, f.width_m, f.G_MAE_Pa) == pytest.approx((0.100, 0.010, 0.020, 2.0e6))
    assert f.h_N == pytest.approx(0.1)
    f = _design_from_args(sub["grasp"].parse_args(["--model", scaled, "--width-mm", "7"])).finger
    assert f.width_m == pytest.approx(0.007)
    assert _design_from_args(sub["grasp"].parse_args([])).finger == type(f)()   # default: today's paper finger


def test_design_with_the_paper_file_is_the_default_problem_and_another_fingers_materials_reach_it(tmp_path, scaled):
    from gripper_twin.cli.design import _finger
    from gripper_twin.design import DesignProblem

    sub = build_parser()._subparsers._group_actions[0].choices
    base = ["--target", "residual", "--value", "10"]

    def problem(*extra):
        args = sub["design"].parse_args([*base, *extra])
        return DesignProblem(target="residual", value=10.0, **_finger(args))

    import dataclasses

    a, b = problem("--model", PAPER), problem()
    # the file IS the built-in finger: the same problem (surrogate path kept), its solver settings spelt out
    assert a.model_for(0.1) == b.model_for(0.1) and a.fe_steps == b.fe_steps
    assert dataclasses.replace(a, mesh=None, order=None, steps=None, field_steps=None) == b
    big = problem("--model", scaled)
    assert (big.length_mm, big.thickness_mm, big.width_mm, big.G_MAE_MPa) == pytest.approx((100.0, 10.0, 20.0, 2.0))
    assert problem("--model", _neo(tmp_path)).mae.law == "neohooke"
    assert problem("--model", PAPER, "--hN", "0.2").h_N == 0.2
    with pytest.raises(Exception, match="--thickness-mm with --model"):
        problem("--model", PAPER, "--thickness-mm", "6")


def test_surrogate_build_takes_the_model_files_finger(scaled, capsys):
    from gripper_twin.cli.surrogate import _spec_for_model
    from gripper_twin.model_file import load_model_file
    from gripper_twin.surrogate.spec import FingerDesign

    d = _spec_for_model(load_model_file(scaled)).design
    ref = FingerDesign()
    assert (d.h_N, d.length, d.order) == (ref.h_N, ref.length, 2)
    assert d.niti.E_A == pytest.approx(ref.niti.E_A) and d.mae.Mr == pytest.approx(ref.mae.Mr, rel=1e-6)
    assert main(["surrogate", "build", "--model", scaled, "--design", "x.json"]) == 2
    assert "give one or the other" in capsys.readouterr().err
