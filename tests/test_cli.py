"""The command layer's contract: every subcommand's --help, --version, ``python -m gripper_twin``, ``--json -``,
exit statuses (2 bad input, 1 runtime failure, 130 interrupt), a broken pipe, the SI options."""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from gripper_twin.cli import COMMANDS, build_parser, main
from gripper_twin.cli import common
from gripper_twin.errors import ConvergenceError, ParameterError

REPO = Path(__file__).resolve().parents[1]
TINY = ["--mesh", "4,1,1", "--steps", "1"]        # a program run of a few hundred ms


def subcommand_paths(parser=None, prefix=()):
    """Every (sub)command path of the parser, e.g. ('surrogate', 'query')."""
    parser = parser or build_parser()
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, sp in a.choices.items():
                yield prefix + (name,)
                yield from subcommand_paths(sp, prefix + (name,))


def run_sub(args, **kw):
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=120, cwd=REPO, env=env, **kw)


# ------------------------------------------------------------------------------------------ --help, table


def test_table_lists_each_command_once_and_parser_has_exactly_them():
    names = [c.name for c in COMMANDS]
    assert len(names) == len(set(names))
    top = [p[0] for p in subcommand_paths() if len(p) == 1]
    assert top == names


PATHS = list(subcommand_paths())


@pytest.mark.parametrize("path", PATHS, ids=[" ".join(p) for p in PATHS])
def test_every_help_exits_0_with_usage(path, capsys):
    with pytest.raises(SystemExit) as ei:
        main([*path, "--help"])
    out = capsys.readouterr().out
    assert ei.value.code == 0
    assert out.startswith(f"usage: gripper-twin {' '.join(path)}") and len(out.splitlines()) > 2


def test_help_texts_state_the_presets():
    # program --help once said "8 cooling steps"; the default preset is 10 + 2 (fe/presets.py)
    from gripper_twin.fe.presets import accuracy_preset

    p = accuracy_preset("default")
    helptext = " ".join(build_parser()._subparsers._group_actions[0].choices["program"].format_help().split())
    assert f"{p.steps} for cooling/heating, {p.field_steps} per field ramp" in helptext


def test_python_m_gripper_twin_and_version():
    p = run_sub(["-m", "gripper_twin", "--help"])
    assert p.returncode == 0 and p.stdout.startswith("usage: gripper-twin") and "program" in p.stdout
    version = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    p = run_sub(["-m", "gripper_twin", "--version"])
    assert p.returncode == 0 and p.stdout.strip() == f"gripper-twin {version}"
    p = run_sub(["-m", "gripper_twin.cli", "scene", "--help"])
    assert p.returncode == 0 and p.stdout.startswith("usage: gripper-twin scene")


# ------------------------------------------------------------------------------------------ --json -


def test_json_dash_writes_only_json_to_stdout(tmp_path, capsys):
    assert main(["program", *TINY, "--json", "-"]) == 0
    cap = capsys.readouterr()
    d = json.loads(cap.out)                                  # stdout is one JSON document, nothing else
    assert "gripper-twin program:" in cap.err and "field_off" in cap.err     # the table went to stderr
    f = tmp_path / "r.json"
    assert main(["program", *TINY, "--json", str(f)]) == 0
    e = json.loads(f.read_text())
    assert d["stages"] == e["stages"]
    assert f"wrote {f}" in capsys.readouterr().out


# ------------------------------------------------------------------------------------------ exit status


def _raises(exc):
    def cmd(args):
        raise exc
    return cmd


@pytest.mark.parametrize("exc,status", [
    (ParameterError("h_N = 2 is outside the allowed range [0, 1)"), 2),
    (FileNotFoundError(2, "No such file or directory", "missing.toml"), 2),
    (ConvergenceError("Newton failed in segment 'cooled' at step 3"), 1),
    (PermissionError(13, "Permission denied", "out/x.json"), 1),
    (KeyboardInterrupt(), 130),
], ids=["ParameterError", "missing file", "ConvergenceError", "write refused", "Ctrl-C"])
def test_exit_status_and_one_line(exc, status, capsys):
    assert common.run_command(_raises(exc), argparse.Namespace(command="x")) == status
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_runtime_errors_of_the_package_exit_1(capsys):
    from gripper_twin.fe.linsolve import LinearSolveError
    from gripper_twin.sim.simulator import SimulationError

    for e in (SimulationError("object left the workspace"), LinearSolveError("singular tangent")):
        assert common.run_command(_raises(e), argparse.Namespace(command="x")) == 1
        assert capsys.readouterr().err.startswith("gripper-twin x: error: ")


def test_a_bug_is_one_line_unless_debugging(monkeypatch, capsys):
    bug = _raises(ZeroDivisionError("float division by zero"))
    monkeypatch.delenv("GRIPPER_TWIN_DEBUG", raising=False)
    assert common.run_command(bug, argparse.Namespace(command="x")) == 1
    err = capsys.readouterr().err
    assert err.startswith("gripper-twin x: internal error: ZeroDivisionError: float division by zero")
    assert len(err.splitlines()) == 1 and "GRIPPER_TWIN_DEBUG=1" in err
    monkeypatch.setenv("GRIPPER_TWIN_DEBUG", "1")
    with pytest.raises(ZeroDivisionError):
        common.run_command(bug, argparse.Namespace(command="x"))


def test_usage_error_exits_2(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["program", "--H", "0.1", "--H-kA-m", "89"])
    assert ei.value.code == 2
    assert "not allowed with" in capsys.readouterr().err


def test_broken_pipe_is_not_an_error():
    # the reader has gone before the command writes: `gripper-twin bench hardcases --list | head -0`
    r, w = os.pipe()
    os.close(r)
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    for argv in (["bench", "hardcases", "--quick", "--list"], ["--help"]):
        p = subprocess.run([sys.executable, "-m", "gripper_twin", *argv], stdout=w, stderr=subprocess.PIPE,
                           text=True, timeout=120, cwd=REPO, env=env)
        assert p.returncode == 0, p.stderr
        assert "Traceback" not in p.stderr and "Exception ignored" not in p.stderr, p.stderr
    os.close(w)


# ------------------------------------------------------------------------------------------ SI options


def test_field_in_kA_m_is_the_dimensionless_field_times_sqrt_G_over_mu0():
    mu0 = 4e-7 * math.pi                                  # SI (exact before 2019; 1e-10 relative since)
    unit_kA_m = math.sqrt(1e6 / mu0) / 1e3                # G_MAE = 1 MPa: one field unit = 892.06 kA/m
    ap = common.Parser()
    common.add_field_args(ap, "--H", 0.1, "dimensionless")
    assert common.field_from_args(ap.parse_args([]), "--H") == 0.1
    assert common.field_from_args(ap.parse_args(["--H-kA-m", "89.2"]), "--H") == pytest.approx(89.2 / unit_kA_m,
                                                                                               rel=1e-9)
    with pytest.raises(ParameterError, match="--H-kA-m"):
        common.field_from_args(ap.parse_args(["--H-kA-m", "nan"]), "--H")


def test_program_with_the_field_in_kA_m_runs_the_same_program(capsys):
    from gripper_twin.units import PAPER_SCALES

    kA_m = PAPER_SCALES.field_to_kA_m(0.1)
    assert main(["program", *TINY, "--H-kA-m", repr(kA_m), "--json", "-"]) == 0
    si = json.loads(capsys.readouterr().out)
    assert main(["program", *TINY, "--H", "0.1", "--json", "-"]) == 0
    dl = json.loads(capsys.readouterr().out)
    assert si["stages"][1]["H"] == pytest.approx(0.1, rel=1e-12)
    for a, b in zip(si["stages"], dl["stages"]):
        assert a["name"] == b["name"] and a["tip_uy"] == pytest.approx(b["tip_uy"], rel=1e-9)


def test_stiffness_in_SI_scales_with_width_and_the_powers_of_h():
    # translational entries: G·w (N/m), couplings: G·w·h (N/rad, N), rotational: G·w·h² (N·m/rad)
    from gripper_twin.cli.surrogate import stiffness_si
    from gripper_twin.units import Scales

    K = np.arange(1.0, 10.0).reshape(3, 3)
    S = Scales(G_MAE_Pa=2e6, h_m=4e-3)
    Ksi = stiffness_si(K, S, 0.01)
    G, w, h = 2e6, 0.01, 4e-3
    expect = K * G * w * np.array([[1, 1, h], [1, 1, h], [h, h, h * h]])
    assert np.allclose(Ksi, expect, rtol=1e-14)
    assert np.allclose(stiffness_si(K, S, 0.02), 2 * Ksi, rtol=1e-14)


def test_convergence_failure_of_a_real_command_exits_1(monkeypatch, capsys):
    # through the whole CLI path of `program` (the FE run replaced by one that refuses, as Newton does)
    from gripper_twin.fe import Cantilever

    def refuse(self, program, **kw):
        raise ConvergenceError("Newton failed in segment 'cooled' at step 2 (max iterations)\nresidual history: ...",
                               stage="cooled", step=2)

    monkeypatch.setattr(Cantilever, "run", refuse)
    assert main(["program", *TINY]) == 1
    err = capsys.readouterr().err
    assert err == "gripper-twin program: error: Newton failed in segment 'cooled' at step 2 (max iterations)\n"


# ------------------------------------------------------------------------------------------ rerun sinks


def test_live_rerun_options_are_exclusive_and_imply_a_recording(capsys):
    from gripper_twin.cli.replay import wants_recording

    sub = build_parser()._subparsers._group_actions[0].choices
    args = sub["program"].parse_args(["--connect", "--url", "rerun+http://127.0.0.1:9/proxy"])
    assert common.rerun_sink(args) == "connect" and wants_recording(args)
    target = Path(common.recording_target(sub["program"].parse_args(["--spawn"]), None, "program"))
    assert target.suffix == ".rrd" and target.parent.is_dir()
    target.parent.rmdir()
    assert common.rerun_sink(sub["program"].parse_args([])) == "file"
    assert not wants_recording(sub["program"].parse_args([]))
    assert common.rerun_sink(sub["grasp"].parse_args(["--serve-web"])) == "serve"
    with pytest.raises(SystemExit) as ei:
        sub["grasp"].parse_args(["--connect", "--spawn"])
    assert ei.value.code == 2 and "not allowed with" in capsys.readouterr().err
    assert main(["scene", "run", "--no-rerun", "--spawn"]) == 2
    assert "--no-rerun with --spawn" in capsys.readouterr().err


def test_grasp_programming_field_in_kA_m_uses_the_design_scales(tmp_path):
    # a design JSON with G_MAE = 4 MPa: one field unit is sqrt(4e6 / mu0) = 1784 kA/m
    from gripper_twin.cli.sim import _design_from_args
    from gripper_twin.sim.design import FingerSpec, GripperDesign

    d = GripperDesign()
    d = d.replace(finger=FingerSpec(**{**d.finger.__dict__, "G_MAE_Pa": 4e6}))
    f = tmp_path / "d.json"
    f.write_text(json.dumps(d.to_dict()))
    sub = build_parser()._subparsers._group_actions[0].choices
    unit = math.sqrt(4e6 / (4e-7 * math.pi)) / 1e3
    got = _design_from_args(sub["grasp"].parse_args(["--scene", str(f), "--H-program-kA-m", "178.4"]))
    assert got.H_program == pytest.approx(178.4 / unit, rel=1e-9)
    assert _design_from_args(sub["grasp"].parse_args(["--H-program", "0.05"])).H_program == 0.05


@contextlib.contextmanager
def _headless_viewer(tmp_path):
    """A headless rerun server that saves what it receives (stands in for the viewer). Yields (url, saved .rrd);
    the file is complete once the block exits (the server flushes it when interrupted)."""
    import shutil
    import signal
    import socket
    import time

    exe = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if exe is None:
        pytest.skip("the rerun viewer binary (rerun-sdk) is not on PATH")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    got = tmp_path / "received.rrd"
    srv = subprocess.Popen([exe, "--save", str(got), "--port", str(port)], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    try:
        for _ in range(600):                                   # wait until it listens (up to 60 s on a loaded machine)
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        else:
            pytest.fail("the headless rerun server did not start listening within 60 s")
        yield f"rerun+http://127.0.0.1:{port}/proxy", got
        time.sleep(0.5)
    finally:
        srv.send_signal(signal.SIGINT)
        srv.wait(timeout=120)                                  # it flushes the .rrd before it exits


@pytest.mark.parametrize("command", [["scene", "run"], ["grasp"], ["program", *TINY]])
def test_connect_without_a_viewer_is_one_line_before_the_run(command, capsys):
    import socket

    with socket.socket() as s:           # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    assert main([*command, "--connect", "--url", url]) == 1
    out, err = capsys.readouterr()
    assert err.strip().splitlines() == [f"gripper-twin {command[0]}: error: no rerun viewer is listening at {url} "
                                        "(start one with `rerun`, or use --spawn / --serve)"]
    assert "phase" not in out and "grip force" not in out       # refused before anything ran


@pytest.mark.slow
def test_connect_streams_the_replay_to_a_running_viewer(tmp_path, capsys):
    from gripper_twin.replay import blueprint as bp
    from gripper_twin.replay.read import summarize

    with _headless_viewer(tmp_path) as (url, got):
        assert main(["program", *TINY, "--connect", "--url", url]) == 0
        assert "to the rerun viewer (connect)" in capsys.readouterr().out
    s = summarize(got)
    assert s.timeline_length("step", bp.FE_MESH) == 3        # one mesh per load step: field on, cooled, field off


@pytest.mark.slow
def test_scene_run_connect_streams_while_it_runs(tmp_path, capsys, monkeypatch):
    # the scene's frames go to the viewer during the run (no .rrd file is made); the viewer gets every
    # recorded frame of every body, the plots and the layout
    from gripper_twin.replay import blueprint as bp
    from gripper_twin.replay.read import summarize
    from gripper_twin.scenes import load_scene

    spec = load_scene(REPO / "envs" / "paper_gripper.toml")
    monkeypatch.chdir(tmp_path)
    with _headless_viewer(tmp_path) as (url, got):
        assert main(["scene", "run", str(REPO / "envs" / "paper_gripper.toml"), "--connect", "--url", url]) == 0
        assert "streamed the replay to the rerun viewer (connect)" in capsys.readouterr().out
    assert [p.name for p in tmp_path.rglob("*.rrd")] == ["received.rrd"]   # nothing written but the server's file
    n = sum(max(1, round(p.duration_s / spec.control_dt_s)) for p in spec.phases)
    s = summarize(got)
    assert s.application_id == "gripper_twin_scene"
    for e in ("/world/bodies/object", "/world/bodies/A_seg8", "/plots/grip/normal_A_N", "/plots/field/kA_m"):
        assert sorted(s.entities[e].times[bp.SIM_FRAME_TIMELINE]) == list(range(0, n, spec.replay.every)), e
    assert s.entities["/world/static/floor"].static and s.blueprints >= 1
