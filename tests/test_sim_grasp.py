"""Grasp: contact forces on the object, held against gravity, CLI, recording hook, optional rendering."""
from __future__ import annotations

import json

import pytest

from gripper_twin.sim import GripperDesign, ObjectSpec
from gripper_twin.sim.contact import ContactReader, grasp
from gripper_twin.sim.recording import TrajectoryRecorder, make_recorder
from gripper_twin.errors import ParameterError

from sim_support import offscreen_gl_or_skip, tiny_sur  # noqa: F401  (fixture: tiny FE surrogate, built once)


def test_box_is_gripped_and_held_against_gravity(tiny_sur):  # noqa: F811
    rec = TrajectoryRecorder()
    res = grasp(GripperDesign(), tiny_sur, log=None, recorder=rec)
    assert res.held and res.settled
    assert res.slip_m < 1e-4
    for F, fc in res.fingers.items():
        assert fc.n_contacts > 0
        assert 0.8 < fc.normal_N < 1.6                   # ≈ the paper's 1.25 N blocked estimate for 10 mm
    a, b = res.fingers["A"], res.fingers["B"]
    assert a.normal_N == pytest.approx(b.normal_N, rel=1e-6)      # mirror symmetry
    # the contacts carry the weight: vertical force = m g, squeeze forces cancel
    total = a.force_on_object_N + b.force_on_object_N
    assert total[2] == pytest.approx(res.weight_N, rel=1e-3)
    assert abs(total[0]) < 1e-6 * a.normal_N + 1e-9
    assert res.friction_capacity_N > res.weight_N
    # recorder hook: every control step logged, with the phases in order
    arr = rec.arrays()
    assert rec.result is res and arr["t"].size > 50
    phases = list(dict.fromkeys(arr["phase"].tolist()))
    assert phases == ["programmed", "closing", "release", "hold"]
    assert arr["H"][-1] == pytest.approx(res.H_grip)


@pytest.mark.parametrize("obj", [ObjectSpec(shape="sphere", size_m=(0.02,), mass_kg=0.02),
                                 ObjectSpec(shape="cylinder", size_m=(0.02, 0.02))])
def test_other_shapes_are_held(tiny_sur, obj):  # noqa: F811
    res = grasp(GripperDesign(object=obj), tiny_sur, log=None)
    assert res.held, res.to_dict()


def test_too_heavy_or_slippery_object_is_not_held(tiny_sur):  # noqa: F811
    res = grasp(GripperDesign(object=ObjectSpec(mass_kg=0.5, friction=0.2)), tiny_sur, log=None, hold_s=0.3)
    assert not res.held
    assert res.friction_capacity_N < res.weight_N


def test_no_field_no_grip(tiny_sur):  # noqa: F811
    res = grasp(GripperDesign(clearance_m=1e-3), tiny_sur, H_grip_kA_m=0.0, log=None, hold_s=0.2)
    assert not res.held
    assert all(fc.normal_N == 0.0 for fc in res.fingers.values())


def test_cli_grasp_json_and_scene_roundtrip(tiny_sur, tmp_path, capsys):  # noqa: F811
    from gripper_twin import cli

    table = str(tmp_path / "t")
    tiny_sur.table.save(tmp_path / "t" / "surrogate.npz")
    out = tmp_path / "g.json"
    scene = tmp_path / "scene.xml"
    assert cli.main(["grasp", "--table", table, "--field", "90", "--json", str(out), "--write-scene", str(scene),
                     "--quiet"]) == 0
    r = json.loads(out.read_text())
    assert r["held"] and r["grip_force_N"] > 0.5 and r["H_grip_kA_m"] == 90.0
    assert "grip force:" in capsys.readouterr().out
    assert cli.main(["grasp", "--scene", str(scene), "--table", table, "--json", str(out), "--quiet"]) == 0
    r2 = json.loads(out.read_text())
    assert r2["grip_force_N"] == pytest.approx(r["grip_force_N"], rel=1e-9)
    # user errors: one line, exit status 2
    assert cli.main(["grasp", "--table", table, "--field", "900", "--quiet"]) == 2
    assert "outside the surrogate's range" in capsys.readouterr().err
    assert cli.main(["grasp", "--scene", str(tmp_path / "nope.xml"), "--quiet"]) == 2


def test_rerun_hook_reports_missing_module():
    with pytest.raises(ParameterError, match="rerun recording is not available"):
        make_recorder("x.rrd", spec="gripper_twin.no_such_module:Recorder")


def test_contact_reader_ignores_other_contacts(tiny_sur):  # noqa: F811
    from gripper_twin.sim.simulator import GripperSim

    sim = GripperSim(GripperDesign(table=True), tiny_sur)
    sim.settle(max_time_s=0.05)
    fc = ContactReader(sim.model).read(sim.data)
    assert all(v.n_contacts == 0 for v in fc.values())


def test_render_png(tiny_sur, tmp_path):  # noqa: F811
    offscreen_gl_or_skip()
    from gripper_twin.sim.render import render, save_png
    from gripper_twin.sim.simulator import GripperSim

    sim = GripperSim(GripperDesign(), tiny_sur)
    img = render(sim.model, sim.data, "front", 160, 120)
    assert img.shape == (120, 160, 3) and img.std() > 5
    p = save_png(img, tmp_path / "g.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rerun_recording_of_a_grasp(tiny_sur, tmp_path):  # noqa: F811
    from gripper_twin.sim.recording import make_recorder

    path = tmp_path / "grasp.rrd"
    rec = make_recorder(path)
    res = grasp(GripperDesign(), tiny_sur, log=None, recorder=rec, hold_s=0.1)
    assert res.held and path.is_file() and path.stat().st_size > 1000
