"""Bad input gets a clear error: a table of invalid inputs at the Python API, in program files and at the CLI.

API and files: each input must raise ParameterError whose message names the parameter and what is allowed
(the range, or the choices). CLI: exit status 2, exactly one line on stderr, no traceback, and the line names
the parameter. Every input here fails validation before any FE work, so the file runs in about a second.
"""
from __future__ import annotations

import math
import textwrap

import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.fe import Geometry, LoadState, MAEParams, NiTiParams, Program, Segment, SolverSettings, paper_program
from gripper_twin.fe.program import load_program

NAN = math.nan

# (id, thunk, substrings the message must contain: the parameter's name, then what is allowed)
API_CASES = [
    ("h_N negative", lambda: Geometry(h_N=-0.1), ("h_N", "[0.0, 1.0)")),
    ("h_N = 1", lambda: Geometry(h_N=1.0), ("h_N", "[0.0, 1.0)")),
    ("h_N > 1", lambda: Geometry(h_N=1.5), ("h_N", "[0.0, 1.0)")),
    ("h_N NaN", lambda: Geometry(h_N=NAN), ("h_N", "[0.0, 1.0)")),
    ("h_N infinite", lambda: Geometry(h_N=math.inf), ("h_N", "[0.0, 1.0)")),
    ("h_N non-numeric", lambda: Geometry(h_N="thin"), ("h_N", "[0.0, 1.0)")),
    ("h_N None", lambda: Geometry(h_N=None), ("h_N", "[0.0, 1.0)")),
    ("length too short", lambda: Geometry(length=0.1), ("length", "[0.5, 1000]")),
    ("Mf above Ms", lambda: NiTiParams(Mf=320.0), ("Mf", "Ms", "Mf < Ms")),
    ("Mf equal to Ms", lambda: NiTiParams(Mf=313.0), ("Mf", "Mf < Ms")),
    ("As above Af", lambda: NiTiParams(As=350.0), ("As", "Af", "As < Af")),
    ("Af below Ms (inverted hysteresis)", lambda: NiTiParams(As=300.0, Af=310.0), ("Af", "Ms", "Ms <= Af")),
    ("As below Mf", lambda: NiTiParams(As=280.0), ("As", "Mf", "Mf <= As")),
    ("Ms negative", lambda: NiTiParams(Ms=-5.0, Mf=-10.0), ("Ms", "(0, inf)")),
    ("Af NaN", lambda: NiTiParams(Af=NAN), ("Af", "(0, inf)")),
    ("nu = 0.5", lambda: NiTiParams(nu=0.5), ("nu", "(-1, 0.5)")),
    ("nu = -1", lambda: NiTiParams(nu=-1.0), ("nu", "(-1, 0.5)")),
    ("nu = 0.7", lambda: NiTiParams(nu=0.7), ("nu", "(-1, 0.5)")),
    ("E_A zero", lambda: NiTiParams(E_A=0.0), ("E_A", "(0, inf)")),
    ("E_M negative", lambda: NiTiParams(E_M=-1.0), ("E_M", "(0, inf)")),
    ("kappa negative", lambda: NiTiParams(kappa=-0.1), ("kappa", "[0, inf)")),
    ("kappa non-numeric", lambda: NiTiParams(kappa="large"), ("kappa", "[0, inf)")),
    ("a0 zero", lambda: NiTiParams(a0=0.0), ("a0", "(0, 10]")),
    ("beta too large", lambda: NiTiParams(beta=0.5), ("beta", "[-0.1, 0.1]")),
    ("c0 NaN", lambda: NiTiParams(c0=NAN), ("c0", "[0, 1.0]")),
    ("MAE lambda below -2G/3", lambda: MAEParams(lam=-1.0), ("lam_MAE", "(-0.666")),
    ("MAE lambda too large", lambda: MAEParams(lam=1e8), ("lam_MAE", "10000000.0]")),
    ("MAE Mr too large", lambda: MAEParams(Mr=20.0), ("Mr", "[-10, 10]")),
    ("unknown MAE law", lambda: MAEParams(law="mooney-rivlin"), ("law", "'svk', 'neohooke'")),
    ("unknown magnetization", lambda: MAEParams(magnetization="rotating"), ("magnetization", "'linear', 'zhao', 'polar'")),
    ("order 3", lambda: SolverSettings(order=3), ("order", "1, 2")),
    ("order 0", lambda: SolverSettings(order=0), ("order", "1, 2")),
    ("unknown mesh level", lambda: SolverSettings(mesh="ultra"), ("mesh", "coarse", "xxfine", "(nx, nN, nM)")),
    ("mesh nx = 0", lambda: SolverSettings(mesh=(0, 2, 3)), ("nx", "[1, 2000]")),
    ("mesh of two numbers", lambda: SolverSettings(mesh=(12, 2)), ("mesh", "(nx, nN, nM)")),
    ("unknown triangle pattern", lambda: SolverSettings(pattern="y"), ("pattern", "'diag', 'x'")),
    ("unknown integrator", lambda: SolverSettings(integrator="rk4"), ("integrator", "'exp-trapezoid', 'exp-euler'")),
    ("unknown linear solver", lambda: SolverSettings(linear_solver="mumps"), ("linear_solver", "'superlu'")),
    ("max_newton = 1", lambda: SolverSettings(max_newton=1), ("max_newton", "[2, 1000]")),
    ("max_newton non-integer", lambda: SolverSettings(max_newton=3.5), ("max_newton", "[2, 1000]")),
    ("max_cuts negative", lambda: SolverSettings(max_cuts=-1), ("max_cuts", "[0, 40]")),
    ("max_growth = 0 (would loop forever)", lambda: SolverSettings(max_growth=0), ("max_growth", "[1, 64]")),
    ("threads = 0", lambda: SolverSettings(threads=0), ("threads", "[1, 1024]")),
    ("threads = 1.5", lambda: SolverSettings(threads=1.5), ("threads", "integer")),
    ("rtol = 0", lambda: SolverSettings(rtol=0.0), ("rtol", "(0, 0.01]")),
    ("steps = 0", lambda: Segment("a", steps=0), ("steps", "[1, 100000]")),
    ("steps non-integer", lambda: Segment("a", steps=2.5), ("steps", "[1, 100000]")),
    ("steps non-numeric", lambda: Segment("a", steps="ten"), ("steps", "[1, 100000]")),
    ("steps None", lambda: Segment("a", steps=None), ("steps", "[1, 100000]")),
    ("steps infinite", lambda: Segment("a", steps=math.inf), ("steps", "[1, 100000]")),
    ("paper_program steps = 0", lambda: paper_program(steps=0), ("steps", "[1, 100000]")),
    ("paper_program NaN field", lambda: paper_program(H=NAN), ("H", "[-10.0, 10.0]")),
    ("field too strong", lambda: Segment("a", H=50.0), ("H", "[-10.0, 10.0]")),
    ("Theta = 0 K", lambda: Segment("a", Theta=0.0), ("Theta", "[1.0, 2000.0] K")),
    ("field_angle 400 deg", lambda: Segment("a", field_angle=400.0), ("field_angle", "[-360, 360] deg")),
    ("tip_force not a pair", lambda: Segment("a", tip_force=(1.0,)), ("tip_force", "pair (x, y)")),
    ("tip_force a number", lambda: Segment("a", tip_force=1.0), ("tip_force", "pair (x, y)")),
    ("tip_force non-numeric", lambda: Segment("a", tip_force=(1.0, "x")), ("tip_force_y", "[-1000000.0, 1000000.0]")),
    ("unknown held patch", lambda: Segment("a", hold=("side",)), ("hold", "contact, tip")),
    ("held patch not a name", lambda: Segment("a", hold=3), ("hold", "'contact', 'tip'")),
    ("contact_length zero", lambda: Segment("a", contact_length=0.0), ("contact_length", "(0.0, 1000.0]")),
    ("empty segment name", lambda: Segment(""), ("segment name", "non-empty string")),
    ("program without segments", lambda: Program(()), ("segment", "at least one")),
    ("duplicate segment names", lambda: Program((Segment("a"), Segment("a"))), ("segment names", "unique")),
    ("initial Theta negative", lambda: Program((Segment("a"),), LoadState(Theta=-3.0)), ("initial Theta", "[1.0, 2000.0] K")),
    ("initial H NaN", lambda: Program((Segment("a"),), LoadState(H=NAN)), ("initial H", "[-10.0, 10.0]")),
    ("unknown accuracy preset", lambda: __import__("gripper_twin.fe.presets", fromlist=["x"]).accuracy_preset("ultra"),
     ("accuracy", "draft", "fine")),
    ("unknown grip patch", lambda: __import__("gripper_twin.fe.grip", fromlist=["x"]).grip_force(patch="side"),
     ("patch", "'tip'", "'contact'")),
]


@pytest.mark.parametrize("thunk,needles", [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_api_rejects_bad_input(thunk, needles):
    with pytest.raises(ParameterError) as ei:
        thunk()
    msg = str(ei.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"


# program files: (id, file name, content, substrings)
FILE_CASES = [
    ("unknown top-level key", "p.toml", 'foo = 1\n[[segments]]\nname = "a"\n', ("foo", "allowed", "'initial', 'segments'")),
    ("unknown segment key", "p.toml", '[[segments]]\nname = "a"\nHfield = 0.1\n', ("Hfield", "allowed", "'H'")),
    ("unknown initial key", "p.toml", '[initial]\ntemperature = 300\n[[segments]]\nname = "a"\n', ("temperature", "allowed", "'Theta'")),
    ("non-numeric field", "p.toml", '[[segments]]\nname = "a"\nH = "strong"\n', ("H", "[-10.0, 10.0]", "'strong'")),
    ("non-numeric steps", "p.toml", '[[segments]]\nname = "a"\nsteps = "ten"\n', ("steps", "[1, 100000]")),
    ("steps = 0", "p.toml", '[[segments]]\nname = "a"\nsteps = 0\n', ("steps", "[1, 100000]")),
    ("Theta out of range", "p.toml", '[[segments]]\nname = "a"\nTheta = 5000\n', ("Theta", "[1.0, 2000.0] K")),
    ("initial Theta non-numeric", "p.toml", '[initial]\nTheta = "hot"\n[[segments]]\nname = "a"\n', ("initial Theta", "[1.0, 2000.0] K")),
    ("segment without name", "p.toml", '[[segments]]\nH = 0.1\n', ("segment 0", "'name'")),
    ("segments not a list", "p.toml", 'segments = 3\n', ("'segments'", "list of tables")),
    ("initial not a table", "p.toml", 'initial = 5\n[[segments]]\nname = "a"\n', ("'initial'", "table")),
    ("no segments", "p.toml", '[initial]\nH = 0.0\n', ("segment", "at least one")),
    ("TOML syntax error", "p.toml", '[[segments]\nname = "a"\n', ("cannot parse program file", "line")),
    ("JSON unknown key", "p.json", '{"segments": [{"name": "a", "field": 0.1}]}', ("field", "allowed")),
    ("JSON syntax error", "p.json", '{"segments": [', ("cannot parse program file", "line")),
    ("missing file", None, None, ("program file", "does not exist")),
]


@pytest.mark.parametrize("fname,content,needles", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_program_file_rejects_bad_input(tmp_path, fname, content, needles):
    path = tmp_path / (fname or "missing.toml")
    if content is not None:
        path.write_text(content)
    with pytest.raises(ParameterError) as ei:
        load_program(path)
    msg = str(ei.value)
    for n in needles:
        assert n in msg, f"{n!r} not in {msg!r}"


# CLI: (id, argv, program file content or None, substrings of the stderr line)
FAST = ["--mesh", "4,1,1", "--steps", "1"]  # should validation ever let one through, the run stays tiny
BAD_SPEC = textwrap.dedent("""\
    [[segments]]
    name = "field_on"
    H = 0.1
    colour = "red"
    """)
CLI_CASES = [
    ("h_N negative", ["program", "--hN", "-0.1", *FAST], None, ("h_N", "[0.0, 1.0)")),
    ("h_N = 1", ["program", "--hN", "1", *FAST], None, ("h_N", "[0.0, 1.0)")),
    ("h_N non-numeric", ["program", "--hN", "thin", *FAST], None, ("--hN", "invalid float value")),
    ("h_N NaN", ["program", "--hN", "nan", *FAST], None, ("h_N", "[0.0, 1.0)")),
    ("length zero", ["program", "--length", "0", *FAST], None, ("length", "[0.5, 1000]")),
    ("order 3", ["program", "--order", "3", *FAST], None, ("--order", "1, 2")),
    ("unknown mesh level", ["program", "--mesh", "ultra", "--steps", "1"], None, ("mesh", "coarse")),
    ("mesh not integers", ["program", "--mesh", "12,x,3", "--steps", "1"], None, ("--mesh", "nx,nN,nM")),
    ("mesh nx = 0", ["program", "--mesh", "0,2,3", "--steps", "1"], None, ("nx", "[1, 2000]")),
    ("mesh of two numbers", ["program", "--mesh", "12,2", "--steps", "1"], None, ("mesh", "(nx, nN, nM)")),
    ("steps = 0", ["program", "--steps", "0", "--mesh", "4,1,1"], None, ("steps", "[1, 100000]")),
    ("steps non-numeric", ["program", "--steps", "ten", "--mesh", "4,1,1"], None, ("--steps", "invalid int value")),
    ("NaN field", ["program", "--H", "nan", *FAST], None, ("H", "[-10.0, 10.0]")),
    ("field too strong", ["program", "--H", "20", *FAST], None, ("H", "[-10.0, 10.0]")),
    ("unknown MAE law", ["program", "--mae-law", "mooney", *FAST], None, ("--mae-law", "'svk', 'neohooke'")),
    ("unknown magnetization", ["program", "--magnetization", "rot", *FAST], None, ("--magnetization", "'linear'")),
    ("MAE lambda negative", ["program", "--lam-mae", "-5", *FAST], None, ("lam_MAE", "(-0.666")),
    ("kappa negative", ["program", "--kappa", "-1", *FAST], None, ("kappa", "[0, inf)")),
    ("unknown accuracy preset", ["program", "--accuracy", "ultra", *FAST], None, ("--accuracy", "'draft'")),
    ("unknown linear solver", ["program", "--linear-solver", "mumps", *FAST], None, ("--linear-solver", "'superlu'")),
    ("unknown option", ["program", "--colour", "red", *FAST], None, ("unrecognized arguments", "--colour")),
    ("unknown command", ["simulate"], None, ("invalid choice", "'program'")),
    ("missing program file", ["program", "--spec", "{missing}", *FAST], None, ("program file", "does not exist")),
    ("unknown key in program file", ["program", "--spec", "{spec}", *FAST], BAD_SPEC, ("colour", "allowed")),
    ("non-numeric value in program file", ["program", "--spec", "{spec}", *FAST],
     '[[segments]]\nname = "a"\nH = "strong"\n', ("H", "[-10.0, 10.0]")),
    ("grip width zero", ["grip-force", "--width-mm", "0", *FAST], None, ("--width-mm", "(0, 10000")),
    ("grip h_N = 2", ["grip-force", "--hN", "2", *FAST], None, ("h_N", "[0.0, 1.0)")),
    ("unknown hard case", ["bench", "hardcases", "--quick", "--only", "no_such_case"], None, ("no_such_case", "allowed")),
    ("field in kA/m NaN", ["program", "--H-kA-m", "nan", *FAST], None, ("--H-kA-m", "finite", "kA/m")),
    ("field given twice", ["program", "--H", "0.1", "--H-kA-m", "89", *FAST], None, ("--H-kA-m", "not allowed with")),
    ("query width zero", ["surrogate", "query", "--width-mm", "0"], None, ("--width-mm", "(0, 10000")),
    ("query thickness negative", ["surrogate", "query", "--h-mm", "-5"], None, ("--h-mm", "(0, 10000")),
    ("query field twice", ["surrogate", "query", "--H", "0", "--H-kA-m", "0"], None, ("--H-kA-m", "not allowed with")),
]


@pytest.mark.parametrize("argv,spec,needles", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_cli_rejects_bad_input(tmp_path, capsys, argv, spec, needles):
    from gripper_twin.cli import main

    spec_path = tmp_path / "spec.toml"
    if spec is not None:
        spec_path.write_text(spec)
    argv = [a.format(spec=spec_path, missing=tmp_path / "missing.toml") for a in argv]
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse exits with status 2 itself
        rc = e.code
    cap = capsys.readouterr()
    assert rc == 2
    lines = cap.err.strip("\n").splitlines()
    assert len(lines) == 1, cap.err
    assert "Traceback" not in cap.err and "Traceback" not in cap.out
    assert lines[0].startswith("gripper-twin")
    for n in needles:
        assert n in lines[0], f"{n!r} not in {lines[0]!r}"


def test_cli_error_in_a_subprocess_has_no_traceback(tmp_path):
    # the installed console entry point, as a user runs it
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "gripper_twin.cli", "program", "--hN", "-0.1", *FAST],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "h_N" in p.stderr and "[0.0, 1.0)" in p.stderr


def test_number_of_bad_inputs():
    # the issue asks for the count of inputs tried
    n = len(API_CASES) + len(FILE_CASES) + len(CLI_CASES) + 1
    assert n >= 100, n
