"""FE replay: recordings read back with rerun's RrdReader and checked against the solver's own numbers."""
from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest
import rerun as rr

from gripper_twin.errors import ParameterError
from gripper_twin.fe import Cantilever, Model, SolverSettings, paper_program
from gripper_twin.replay import blueprint as bp
from gripper_twin.replay.fe import FIELDS, ColourScale, field_values, frames_from_result, record_program
from gripper_twin.replay.read import component_at, scalar_series, summarize
from gripper_twin.replay.recording import AtomicRecording


@pytest.fixture(scope="module")
def run():
    cant = Cantilever(Model(solver=SolverSettings(mesh=(12, 2, 3))))
    res = cant.run(paper_program(steps=2, field_steps=1, heat=True), keep_states=True)
    return cant, res


@pytest.fixture(scope="module")
def recording(run, tmp_path_factory):
    cant, res = run
    return record_program(res, tmp_path_factory.mktemp("fe") / "program.rrd", color_by="u_y", cantilever=cant)


def _static(path, entity, component):
    from rerun.chunk import RrdReader

    for ch in RrdReader(path).stream():
        if str(ch.entity_path) == entity and ch.is_static:
            b = ch.to_record_batch()
            if component in b.schema.names:
                return b.column(component)[0].as_py()
    raise KeyError(entity)


def test_entities_timeline_and_blueprint(run, recording):
    _, res = run
    n = len(res.history)
    assert n == 6
    s = summarize(recording)
    assert s.application_id == "gripper_twin_fe"
    assert s.timeline_length("step") == n
    assert list(s.timelines["step"]) == [r.step for r in res.history]
    temporal = [bp.FE_MESH, bp.FE_OUTLINE, bp.FE_TIP_PATH, bp.FE_TIP, bp.FE_INFO_STEP, bp.PLOT_FIELD, bp.PLOT_THETA,
                bp.PLOT_TIP_UX, bp.PLOT_TIP_UY, bp.PLOT_TIP_ROT, bp.PLOT_STRESS, bp.PLOT_PHASE]
    for e in temporal:
        assert s.timeline_length("step", e) == n, e
    for e in (bp.FE_UNDEFORMED, bp.FE_COLORBAR, bp.FE_INFO_COLORS, bp.FE_MESH):
        assert s.entities["/" + e].static, e
    assert "Mesh3D:vertex_colors" in s.entities["/" + bp.FE_MESH].components
    assert s.blueprints == 1 and s.blueprint_views >= 6


def test_scalars_equal_the_solver_numbers(run, recording):
    _, res = run
    t, uy = scalar_series(recording, bp.PLOT_TIP_UY)
    assert list(t) == [r.step for r in res.history]
    assert uy[-1] == res.history[-1].tip_uy          # float64 scalars: exact
    assert np.array_equal(uy, [r.tip_uy for r in res.history])
    assert np.array_equal(scalar_series(recording, bp.PLOT_THETA)[1], [r.Theta for r in res.history])
    assert np.array_equal(scalar_series(recording, bp.PLOT_FIELD)[1], [r.H for r in res.history])
    rot = scalar_series(recording, bp.PLOT_TIP_ROT)[1]
    assert np.allclose(rot, [math.degrees(r.tip_rotation) for r in res.history], rtol=0, atol=1e-12)


def test_mesh_and_tip_at_a_step_equal_the_state(run, recording):
    cant, res = run
    k = 2  # end of cooling in the field: the largest deflection
    rec = res.history[k]
    nf = cant.nodal_fields(res.states[k])
    pos = np.array(component_at(recording, bp.FE_MESH, "Mesh3D:vertex_positions", "step", rec.step))
    assert pos.shape == (len(nf.points), 3)
    assert np.allclose(pos[:, :2], nf.points + nf.displacement, atol=1e-6)   # float32 in the file
    assert np.all(pos[:, 2] == 0.0)
    L = cant.model.geometry.length
    tip = np.array(component_at(recording, bp.FE_TIP, "Points3D:positions", "step", rec.step))[0]
    assert np.allclose(tip[:2], [L + rec.tip_ux, 0.5 + rec.tip_uy], atol=1e-5)
    path = component_at(recording, bp.FE_TIP_PATH, "LineStrips3D:strips", "step", rec.step)
    assert len(path[0]) == k + 2        # undeformed tip + one point per step so far
    assert np.allclose(path[0][-1][:2], tip[:2])


def test_colour_scale_is_stated_and_applied(run, recording):
    cant, res = run
    frames = frames_from_result(res, cant)
    allv = np.concatenate([field_values(nf, "u_y") for _, nf in frames])
    text = _static(recording, "/" + bp.FE_INFO_COLORS, "TextDocument:text")[0]
    lo = 0.0 if abs(allv.min()) < 1e-6 * np.ptp(allv) else allv.min()
    assert "viridis" in text and f"**{lo:.4g} h**" in text and f"**{allv.max():.4g} h**" in text
    labels = _static(recording, f"/{bp.FE_COLORBAR}/ticks", "Points3D:labels")
    assert labels[0].startswith("u_y = ") and labels[-1].endswith(" h")
    # the vertex with the overall maximum has the bright end of the colormap
    k = int(np.argmax([field_values(nf, "u_y").max() for _, nf in frames]))
    colours = component_at(recording, bp.FE_MESH, "Mesh3D:vertex_colors", "step", res.history[k].step)
    scale = ColourScale("u_y", float(allv.min()), float(allv.max()))
    i = int(np.argmax(field_values(frames[k][1], "u_y")))
    r, g, b = scale.rgb(np.array([allv.max()]))[0]
    assert colours[i] == (int(r) << 24) | (int(g) << 16) | (int(b) << 8) | 0xFF


@pytest.mark.parametrize("color_by", ["stress_intensity", "phase_strain_xx", "sigma_i"])
def test_other_fields_and_frame_list_input(run, tmp_path, color_by):
    cant, res = run
    frames = frames_from_result(res, cant)
    p = record_program(frames, tmp_path / "f.rrd", color_by=color_by, color_range=(0.0, 1.0))
    s = summarize(p)
    assert s.timeline_length("step", bp.FE_MESH) == len(frames)
    text = _static(p, "/" + bp.FE_INFO_COLORS, "TextDocument:text")[0]
    assert "**0" in text and "**1" in text  # the given range is stated
    assert FIELDS[{"sigma_i": "stress_intensity"}.get(color_by, color_by)][0] in text


def test_bad_input(run, tmp_path):
    _, res = run
    with pytest.raises(ParameterError, match="color_by"):
        record_program(res, tmp_path / "x.rrd", color_by="temperature")
    with pytest.raises(ParameterError, match=".rrd"):
        record_program(res, tmp_path / "x.txt")
    assert not list(tmp_path.iterdir())


def test_result_without_states_records_history_and_final_mesh(run, tmp_path, capsys):
    import dataclasses

    import gripper_twin.cli.replay as rc

    _, res = run
    bare = dataclasses.replace(res, states=[])
    ap = argparse.ArgumentParser()
    rc.add_rerun_option(ap)
    p = rc.maybe_record(ap.parse_args(["--rerun", str(tmp_path / "bare.rrd")]), bare)
    assert "warning" in capsys.readouterr().err
    s = summarize(p)
    assert s.timeline_length("step", bp.PLOT_TIP_UY) == len(res.history)
    assert s.timeline_length("step", bp.FE_MESH) == 1
    pos = np.array(component_at(p, bp.FE_MESH, "Mesh3D:vertex_positions", "step", res.history[-1].step))
    assert np.allclose(pos[:, :2], res.fields.points + res.fields.displacement, atol=1e-6)


def test_atomic_write_keeps_old_file_on_failure(tmp_path):
    target = tmp_path / "a.rrd"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with AtomicRecording(target, "t") as rec:
            import rerun as rr

            rec.log("x", rr.Scalars(1.0))
            raise RuntimeError("boom")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.rrd"]


def test_cli_rerun_option_summary_and_bench(run, tmp_path, capsys):
    import gripper_twin.cli.replay as rc
    from gripper_twin.cli import main

    _, res = run
    ap = argparse.ArgumentParser()
    rc.add_rerun_option(ap)
    assert rc.maybe_record(ap.parse_args([]), res) is None
    with pytest.raises(SystemExit):
        ap.parse_args(["--rerun", "out.txt"])   # refused before the run, not after it
    args = ap.parse_args(["--rerun", str(tmp_path / "p.rrd"), "--rerun-color-by", "stress_intensity"])
    assert rc.wants_recording(args)
    out = rc.maybe_record(args, res)
    assert out.is_file()
    assert main(["replay", str(out), "--summary", "--series", bp.PLOT_TIP_UY, "--json", str(tmp_path / "s.json")]) == 0
    text = capsys.readouterr().out
    assert "/fe/mesh" in text and f"'step' (sequence): {len(res.history)} distinct times" in text
    d = json.loads((tmp_path / "s.json").read_text())
    assert d["timelines"]["step"]["length"] == len(res.history)
    assert d["series"]["values"][-1] == res.history[-1].tip_uy
    assert main(["replay", str(tmp_path / "missing.rrd")]) == 2
    assert main(["replay", "bench", "--mesh", "12,2,3", "--steps", "1", "--repeat", "1",
                 "--json", str(tmp_path / "b.json")]) == 0
    b = json.loads((tmp_path / "b.json").read_text())
    assert b["ratio"] > 0 and b["record_s"] > 0 and b["same_answer"] and b["load_steps"] == 3


def test_record_program_into_a_callers_stream(run, tmp_path):
    """record_program also takes a configured rr.RecordingStream (flushed, left open, returns None)."""
    cant, res = run
    stream = rr.RecordingStream("callers_fe")
    p = tmp_path / "callers.rrd"
    stream.save(p)
    assert record_program(res, stream, color_by="u_y", cantilever=cant) is None
    stream.disconnect()
    t, uy = scalar_series(p, bp.PLOT_TIP_UY, "step")
    assert list(t) == [r.step for r in res.history] and np.array_equal(uy, [r.tip_uy for r in res.history])
