"""Simulation replay helpers: SimRecorder, the MuJoCo adapters and the RecordEpisode gymnasium wrapper."""
from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest
import rerun as rr

from gripper_twin.errors import ParameterError
from gripper_twin.replay import blueprint as bp
from gripper_twin.replay.read import component_at, scalar_series, summarize
from gripper_twin.replay.sim import Geom, SimRecorder, mujoco_frame, mujoco_geoms

NS = 1_000_000_000


def test_importing_the_replay_package_does_not_import_rerun():
    code = ("import sys, gripper_twin.fe, gripper_twin.replay, gripper_twin.replay.sim, gripper_twin.replay.fe, "
            "gripper_twin.replay.blueprint; r = gripper_twin.replay.sim.SimRecorder(None); r.log_geometry([]); "
            "assert not r.due() and r.log_frame(0.0) is False and r.close() is None; "
            "bad = [m for m in ('rerun', 'mujoco') if m in sys.modules]; assert not bad, bad")  # gymnasium: imported by `import gripper_twin` to register the env ids
    subprocess.run([sys.executable, "-c", code], check=True)


def _quat_z(angle):  # (w, x, y, z)
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])


def test_sim_recorder_every_k(tmp_path):
    geoms = [Geom("floor", "plane", (1.0, 1.0, 0.1), (0.8, 0.8, 0.8, 1.0)),
             {"name": "box", "type": "box", "size": (0.1, 0.2, 0.3), "rgba": (1, 0, 0, 1), "body": "obj"},
             Geom("pin", "cylinder", (0.01, 0.05), body="finger", pos=(0, 0, 0.1)),
             Geom("tipball", "sphere", (0.02,), body="finger"),
             Geom("pad", "capsule", (0.01, 0.04), body="finger")]
    n, k, dt = 10, 3, 0.002
    with SimRecorder(tmp_path / "ep.rrd", every=k, force_scale=0.5) as rec:
        rec.log_geometry(geoms)
        for i in range(n):
            due = rec.due()
            logged = rec.log_frame(i * dt, {"obj": ([0.0, 0.0, 0.1 * i], _quat_z(0.1 * i)),
                                            "finger": ([1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0])},
                                   contacts=np.full((i % 4, 3), 0.5), forces=np.tile([0.0, 0.0, 2.0], (i % 4, 1)),
                                   scalars={"gripper/force_N": 2.0 * i, "object/z": 0.1 * i})
            assert logged == due == (i % k == 0)
    assert rec.frames == 4 and rec.calls == n
    p = tmp_path / "ep.rrd"
    s = summarize(p)
    assert s.timeline_length(bp.SIM_FRAME_TIMELINE) == 4 and s.timeline_length(bp.SIM_TIMELINE) == 4
    assert list(s.timelines[bp.SIM_FRAME_TIMELINE]) == [0, 3, 6, 9]
    for e in ("/world/static/floor", "/world/bodies/obj/box", "/world/bodies/finger/pin", "/world/bodies/finger/tipball",
              "/world/bodies/finger/pad"):
        assert s.entities[e].static and not s.entities[e].temporal, e
    assert "Capsules3D:lengths" in s.entities["/world/bodies/finger/pad"].components
    for e in ("/world/bodies/obj", "/world/contacts/points", "/world/contacts/forces", "/plots/gripper/force_N"):
        assert s.timeline_length(bp.SIM_FRAME_TIMELINE, e) == 4, e
    assert s.blueprints == 1 and s.blueprint_views == 3        # world + one plot per scalar group
    t, f = scalar_series(p, "plots/gripper/force_N", bp.SIM_TIMELINE)
    assert np.array_equal(f, [0.0, 6.0, 12.0, 18.0]) and np.allclose(t, np.array([0, 3, 6, 9]) * dt * NS)
    tr = component_at(p, "world/bodies/obj", "Transform3D:translation", bp.SIM_FRAME_TIMELINE, 6)
    assert np.allclose(tr, [[0.0, 0.0, 0.6]])
    q = np.array(component_at(p, "world/bodies/obj", "Transform3D:quaternion", bp.SIM_FRAME_TIMELINE, 6))[0]
    assert np.allclose(q, [0.0, 0.0, np.sin(0.3), np.cos(0.3)], atol=1e-6)   # stored x, y, z, w
    assert component_at(p, "world/contacts/forces", "Arrows3D:vectors", bp.SIM_FRAME_TIMELINE, 0) == []
    assert len(component_at(p, "world/contacts/points", "Points3D:positions", bp.SIM_FRAME_TIMELINE, 3)) == 3
    assert np.allclose(component_at(p, "world/contacts/forces", "Arrows3D:vectors", bp.SIM_FRAME_TIMELINE, 9),
                       [[0.0, 0.0, 1.0]])   # 2 N × 0.5 m/N
    # the capsule is centred as in MuJoCo: rerun places one end at its translation
    start = _static_value(p, "/world/bodies/finger/pad", "Capsules3D:translations")
    assert np.allclose(start, [[0.0, 0.0, -0.04]])


def _static_value(path, entity, component):
    from rerun.chunk import RrdReader

    for ch in RrdReader(path).stream():
        if str(ch.entity_path) == entity and ch.is_static:
            b = ch.to_record_batch()
            if component in b.schema.names:
                return b.column(component)[0].as_py()
    raise KeyError(entity)


def test_geom_and_argument_checks(tmp_path):
    with pytest.raises(ParameterError, match="kind"):
        Geom("x", "torus", (1.0,))
    with pytest.raises(ParameterError, match="needs 3"):
        Geom("x", "box", (1.0,))
    with pytest.raises(ParameterError, match="every"):
        SimRecorder(tmp_path / "a.rrd", every=0)
    with pytest.raises(ParameterError, match="force vectors"):
        with SimRecorder(tmp_path / "b.rrd") as rec:
            rec.log_frame(0.0, contacts=np.zeros((2, 3)), forces=np.zeros((1, 3)))
    assert not list(tmp_path.iterdir())   # nothing written (aborted recordings leave no file)


XML = """<mujoco><option timestep="0.002"/><worldbody>
<geom name="floor" type="plane" size="1 1 0.1" rgba=".8 .8 .8 1"/>
<body name="box" pos="0 0 0.06"><freejoint/><geom name="boxg" type="box" size="0.05 0.05 0.05" mass="1"/>
<geom name="cap" type="capsule" size="0.01 0.05" pos="0 0 0.08" mass="0"/></body>
<body name="ball" pos="0.3 0 0.05"><freejoint/><geom name="ballg" type="sphere" size="0.04" mass="0.5"/></body>
</worldbody></mujoco>"""


def test_mujoco_adapters(tmp_path):
    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    g = {x.name: x for x in mujoco_geoms(m)}
    assert {n: (x.kind, x.body) for n, x in g.items()} == {"floor": ("plane", None), "boxg": ("box", "box"),
                                                         "cap": ("capsule", "box"), "ballg": ("sphere", "ball")}
    for _ in range(500):
        mujoco.mj_step(m, d)
    f = mujoco_frame(m, d, scalars={"n": d.ncon}, geoms=True)
    assert set(f["bodies"]) == {"box", "ball"} and len(f["geoms"]) == 4
    # at rest the contact forces carry the weights, pointing up (force of geom 1 = floor on geom 2)
    assert f["forces"][:, 2].sum() == pytest.approx(1.5 * 9.81, rel=0.02)
    with SimRecorder(tmp_path / "mj.rrd") as rec:
        rec.log_geometry(f["geoms"])
        rec.log_frame(f["time"], f["bodies"], f["contacts"], f["forces"], f["scalars"])
    tr = component_at(tmp_path / "mj.rrd", "world/bodies/ball", "Transform3D:translation", "frame", 0)
    assert np.allclose(tr[0], d.xpos[m.body("ball").id], atol=1e-6)


def _env(length=7):
    """A gymnasium env with sim_frame(): a point falling for ``length`` steps, then truncated."""
    import gymnasium

    class FallingPoint(gymnasium.Env):
        observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (1,))
        action_space = gymnasium.spaces.Box(-1.0, 1.0, (1,))

        def __init__(self):
            self.t = 0

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.t = 0
            return np.zeros(1, np.float32), {}

        def step(self, action):
            self.t += 1
            return np.zeros(1, np.float32), float(self.t), False, self.t >= length, {}

        def sim_frame(self):
            return {"time": 0.01 * self.t, "bodies": {"point": ([0.0, 0.0, -0.1 * self.t], [1.0, 0.0, 0.0, 0.0])},
                    "scalars": {"point/z": -0.1 * self.t},
                    "geoms": [Geom("p", "sphere", (0.01,), body="point")]}

    return FallingPoint()


def test_record_episode_wrapper(tmp_path):
    import gymnasium

    from gripper_twin.replay.sim import RecordEpisode

    # through another wrapper: sim_frame is found with get_wrapper_attr
    w = RecordEpisode(gymnasium.wrappers.ClipAction(_env(length=7)), str(tmp_path / "ep{episode:02d}.rrd"), every_n=2, every_k=2)
    assert isinstance(w, gymnasium.Wrapper)
    for _ in range(5):
        w.reset()
        done = False
        while not done:
            _, _, term, trunc, _ = w.step(w.action_space.sample())
            done = term or trunc
    w.close()
    assert [p.name for p in w.paths] == ["ep00.rrd", "ep02.rrd", "ep04.rrd"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ep00.rrd", "ep02.rrd", "ep04.rrd"]
    s = summarize(w.paths[0])
    # the reset frame (call 0) and steps 2, 4, 6 (calls 2, 4, 6 of 0..7)
    assert list(s.timelines["frame"]) == [0, 2, 4, 6]
    assert "/world/bodies/point/p" in s.entities
    t, r = scalar_series(w.paths[0], "plots/reward", "frame")
    assert list(t) == [2, 4, 6] and np.array_equal(r, [2.0, 4.0, 6.0])
    with pytest.raises(ParameterError):
        RecordEpisode(_env(), "x{run}.rrd")


def _all_rows(path, entity, component, timeline="frame"):
    """{time: value} of every temporal row of ``component`` of ``entity``."""
    from rerun.chunk import RrdReader

    out = {}
    for ch in RrdReader(path).stream():
        if str(ch.entity_path) != "/" + entity or ch.is_static:
            continue
        b = ch.to_record_batch()
        if component in b.schema.names:
            for t, v in zip(b.column(timeline).to_pylist(), b.column(component).to_pylist()):
                out[t] = v
    return out


def _falling(m, d, n, rec, every_contacts=1):
    """Step the XML scene n times, logging every step; returns what the simulation had at each recorded call."""
    truth = {}
    for i in range(n):
        mujoco.mj_step(m, d)
        due = rec.due()
        f = mujoco_frame(m, d, scalars={"ball/z_m": float(d.xpos[m.body("ball").id, 2])})
        rec.log_frame(f["time"], f["bodies"], f["contacts"], f["forces"], f["scalars"])
        if due:
            truth[i] = (d.xpos[m.body("ball").id].copy(), f["time"], len(f["contacts"]), f["forces"].copy())
    return truth


@pytest.mark.parametrize("flush_frames", [1000, 7])      # one batch at close, and several partial batches
def test_batched_recording_matches_the_simulation_frame_by_frame(tmp_path, flush_frames):
    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    p = tmp_path / "fall.rrd"
    with SimRecorder(p, every=3, force_scale=0.5, flush_frames=flush_frames) as rec:
        rec.log_geometry(mujoco_geoms(m))
        truth = _falling(m, d, 120, rec)
    assert rec.frames == len(truth) == 40
    tr = _all_rows(p, "world/bodies/ball", "Transform3D:translation")
    t, z = scalar_series(p, "plots/ball/z_m", bp.SIM_FRAME_TIMELINE)
    assert sorted(tr) == list(t) == sorted(truth)
    ts, _ = scalar_series(p, "plots/ball/z_m", bp.SIM_TIMELINE)
    for k, (xyz, time_s, ncon, forces) in truth.items():
        assert np.allclose(tr[k][0], xyz, rtol=0, atol=1e-6)          # float32 in the recording
        assert z[list(t).index(k)] == xyz[2]                          # scalars are float64
    assert np.array_equal(ts, [round(truth[k][1] * 1e9) for k in sorted(truth)])   # whole ns, rounded
    arrows = _all_rows(p, "world/contacts/forces", "Arrows3D:vectors")
    for k, (_, _, ncon, forces) in truth.items():
        assert len(arrows[k]) == ncon
        assert np.allclose(np.array(arrows[k]).reshape(-1, 3), 0.5 * forces, rtol=1e-5, atol=1e-6)
    assert any(v[2] > 0 for v in truth.values())                  # the bodies did come to rest on the floor


def test_recording_calls_do_not_grow_with_the_frames(tmp_path):
    """Frames are sent as columns: the number of rerun calls depends on the entities, not on the frames."""
    calls = []
    for n in (30, 300):
        m = mujoco.MjModel.from_xml_string(XML)
        d = mujoco.MjData(m)
        rec = SimRecorder(tmp_path / f"n{n}.rrd")
        counted = {"log": 0, "send_columns": 0}
        for name in counted:
            orig = getattr(rec._rec, name)

            def wrapped(*a, _orig=orig, _name=name, **kw):
                counted[_name] += 1
                return _orig(*a, **kw)
            setattr(rec._rec, name, wrapped)
        _falling(m, d, n, rec)
        rec.close()
        calls.append(counted)
    assert calls[0] == calls[1] and calls[1]["send_columns"] <= 10, calls


def test_recording_into_a_callers_stream(tmp_path):
    """A configured rr.RecordingStream (as rr.script_setup makes for --connect / --spawn / --serve-web) is
    written to and flushed but left open; the caller finishes it."""
    stream = rr.RecordingStream("callers_app")
    stream.set_log_tick_enabled(False)
    p = tmp_path / "callers.rrd"
    stream.save(p)
    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    rec = SimRecorder(stream, every=2)
    truth = _falling(m, d, 20, rec)
    assert rec.close() is None and rec.path is None
    stream.log("after", rr.Scalars(1.0), static=True)            # still open
    stream.disconnect()
    s = summarize(p)
    assert s.application_id == "callers_app" and "/after" in s.entities
    tr = _all_rows(p, "world/bodies/ball", "Transform3D:translation")
    assert sorted(tr) == sorted(truth) and all(np.allclose(tr[k][0], truth[k][0], atol=1e-6) for k in truth)
    with pytest.raises(ParameterError, match="rr.RecordingStream"):
        SimRecorder(42)


def test_a_file_and_a_live_stream_get_the_same_frames(tmp_path):
    # (path, stream): the .rrd file (written atomically at close) and a live stream (fed while frames come)
    stream = rr.RecordingStream("gripper_twin_test_tee")
    stream.set_log_time_enabled(False)
    stream.set_log_tick_enabled(False)
    sink = stream.memory_recording()
    rec = SimRecorder((tmp_path / "both.rrd", stream), flush_s=1e9)
    assert rec.live and rec.path == tmp_path / "both.rrd"
    rec.log_geometry([Geom("floor", "plane", (1.0, 1.0, 0.1))])
    for i in range(4):
        rec.log_frame(0.01 * i, {"obj": ([0.0, 0.0, 0.1 * i], _quat_z(0.0))}, scalars={"g/x": float(i)})
        if i == 1:
            rec.flush()            # what a live recorder does at a phase's end
    assert rec.close() == tmp_path / "both.rrd"
    (tmp_path / "live.rrd").write_bytes(sink.drain_as_bytes())
    for p in (tmp_path / "both.rrd", tmp_path / "live.rrd"):
        t, x = scalar_series(p, "plots/g/x", bp.SIM_FRAME_TIMELINE)
        assert np.array_equal(t, [0, 1, 2, 3]) and np.array_equal(x, [0.0, 1.0, 2.0, 3.0]), p
        assert summarize(p).entities["/world/static/floor"].static
    with pytest.raises(ParameterError, match="flush_s"):
        SimRecorder(None, flush_s=0.0)
