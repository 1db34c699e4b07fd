"""Scenes: schema validation, the shipped scene files, and 'an effect a scene leaves out costs nothing'."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.scenes import load_scene, parse_scene, run_scene

ENVS = Path(__file__).resolve().parents[1] / "envs"
SCENES = ("paper_bench", "pick_place_box", "fragile_object", "heat_reset", "free_finger", "paper_gripper")

MINIMAL = {"scene": {"name": "t", "description": "d"},
           "effects": {"magnetic": True, "thermal": False, "contact": False, "gravity": True, "large_deflection": True},
           "phase": [{"name": "p", "duration_s": 0.1}]}


def _doc(**changes):
    import copy

    d = copy.deepcopy(MINIMAL)
    for path, v in changes.items():
        sec, _, key = path.partition("__")
        if key:
            tgt = d.setdefault(sec, {}) if sec != "phase" else d["phase"][0]
            if v is None:
                tgt.pop(key)
            else:
                tgt[key] = v
        else:
            d[sec] = v
    return d


# ---------------------------------------------------------------------------------------------- schema
def test_minimal_scene_parses():
    s = parse_scene(MINIMAL)
    assert s.effects.on() == ["magnetic", "gravity", "large_deflection"] and s.object is None


@pytest.mark.parametrize("doc, words", [
    (_doc(effects__magentic=True), ["unknown key", "effects.magentic", "allowed", "magnetic"]),
    (_doc(phase__speed=1.0), ["unknown key", "phase[0].speed", "duration_s"]),
    (_doc(bogus={"a": 1}), ["unknown section", "[bogus]"]),
    (_doc(effects__thermal=None), ["missing required key", "effects.thermal"]),
    (_doc(scene__name=None), ["missing required key", "scene.name"]),
    (_doc(phase__duration_s=None), ["missing required key", "phase[0].duration_s"]),
    (_doc(gripper__retention=1.5), ["gripper.retention", "1.5", "outside the allowed range", "[0.0, 1.0]"]),
    (_doc(thermal__tau_s=-1.0), ["thermal.tau_s", "outside the allowed range", "s"]),
    (_doc(phase__field_kA_m=500.0), ["phase[0].field_kA_m", "outside the allowed range", "[-200.0, 200.0]", "kA/m"]),
    (_doc(gripper__segments=2.5), ["gripper.segments", "integer", "[2, 200]"]),
    (_doc(effects__gravity="yes"), ["effects.gravity", "true or false"]),
    (_doc(effects__thermal=True), ["thermal.tau_s", "range"]),
    (_doc(phase__release=True), ["no [object]"]),
])
def test_schema_errors_name_key_and_range(doc, words):
    with pytest.raises(ParameterError) as e:
        parse_scene(doc)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_scene_file_errors(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load_scene(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[scene\nname=")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_scene(bad)


@pytest.mark.parametrize("name", SCENES)
def test_shipped_scenes_are_valid(name):
    from gripper_twin.scenes import scene_design

    s = load_scene(ENVS / f"{name}.toml")
    assert s.name == name and s.description
    d = scene_design(s)
    assert d.gravity == s.effects.gravity and (d.object is None) == (s.object is None)


# ---------------------------------------------------------------------------------------------- runs
def _variant(tmp_path, name, *subs, add=""):
    text = (ENVS / f"{name}.toml").read_text()
    for a, b in subs:
        assert a in text, a
        text = text.replace(a, b, 1)
    p = tmp_path / f"{name}_{abs(hash(subs)) % 10**8}.toml"
    p.write_text(text + add)
    return p


def test_thermal_off_costs_nothing_and_keeps_the_grasp(tmp_path):
    off = run_scene(ENVS / "paper_gripper.toml", rerun=False)
    on = run_scene(_variant(tmp_path, "paper_gripper", ("thermal = false", "thermal = true"),
                            add="\n[thermal]\ntau_s = 0.1\nT0_K = 293.0\n"), rerun=False)
    assert off.counters["thermal"] == {"steps": 0, "reprograms": 0, "surrogate_evaluations": 0}
    assert on.counters["thermal"]["steps"] > 0 and on.counters["thermal"]["reprograms"] == 0
    assert "thermal" not in off.effects_ran and "thermal" in on.effects_ran
    # constant temperature below As: the grasp is the same to the last bit
    assert off.grip_force_N == on.grip_force_N and off.held and on.held
    assert off.counters["magnetic"] == on.counters["magnetic"]
    assert off.counters["contact"] == on.counters["contact"]
    assert 0.8 < off.grip_force_N < 1.6


def test_contact_off_generates_no_contacts(tmp_path):
    on = run_scene(ENVS / "paper_gripper.toml", rerun=False)
    off = run_scene(ENVS / "paper_gripper.toml", rerun=False, effects={"contact": False})
    assert on.counters["contact"]["contacts_generated"] > 0
    assert off.counters["contact"] == {"contacts_generated": 0, "max_contacts": 0}
    assert off.grip_force_N is None
    # the field path is unchanged
    assert off.counters["magnetic"] == on.counters["magnetic"]


def test_magnetic_off_no_surrogate_evaluations_after_programming():
    on = run_scene(ENVS / "free_finger.toml", rerun=False)
    off = run_scene(ENVS / "free_finger.toml", rerun=False, effects={"magnetic": False})
    assert on.counters["magnetic"]["surrogate_evaluations"] > 0 and on.counters["magnetic"]["field_updates"] > 0
    assert off.counters["magnetic"] == {"field_updates": 0, "surrogate_evaluations": 0}
    assert off.counters["thermal"]["surrogate_evaluations"] == 0
    assert off.counters["programming"] == on.counters["programming"]
    # without field the fingers stay on the programmed shape, which the field run returns to at H = 0
    assert off.phases[-1]["tip_y_mm"]["A"] == pytest.approx(on.phases[-1]["tip_y_mm"]["A"], abs=1e-3)


def test_large_deflection_off_is_linear_and_evaluates_nothing_per_step():
    lin = run_scene(ENVS / "free_finger.toml", rerun=False, effects={"large_deflection": False})
    full = run_scene(ENVS / "free_finger.toml", rerun=False)
    assert lin.counters["magnetic"]["surrogate_evaluations"] == 0
    assert lin.counters["large_deflection"]["linear_updates"] == lin.counters["magnetic"]["field_updates"] > 0
    y = {p["name"]: p["tip_y_mm"]["A"] for p in lin.phases}
    up, down = y["H+90"] - y["H0"], y["H0"] - y["H-90"]
    # linear in H up to the inextensible chain's fit of the (slightly stretching) linearised centreline
    assert up == pytest.approx(down, rel=0.2)
    yf = {p["name"]: p["tip_y_mm"]["A"] for p in full.phases}
    assert abs((yf["H+90"] - yf["H0"]) - (yf["H0"] - yf["H-90"])) > abs(up - down)   # the full one is not


def _series(path, name):
    from rerun.chunk import RrdReader

    t, v = [], []
    for ch in RrdReader(str(path)).stream():
        if str(ch.entity_path).endswith(name) and not ch.is_static:
            b = ch.to_record_batch().to_pydict()
            if "sim_time" not in b:
                continue
            for ti, vi in zip(b["sim_time"], b["Scalars:scalars"]):
                t.append(ti.total_seconds() if hasattr(ti, "total_seconds") else float(ti) * 1e-9)
                v.append(vi[0])
    o = np.argsort(t)
    return np.asarray(t)[o], np.asarray(v)[o]


def test_heat_reset_ends_straight_with_visible_time_constant(tmp_path):
    out = tmp_path / "hr.rrd"
    r = run_scene(ENVS / "heat_reset.toml", rerun=out)
    assert r.straightness < 1e-3                       # within 1e-3 of the finger length
    assert r.phases[0]["straightness"] > 0.1           # it was bent (programmed) before
    assert r.phases[-1]["retention"] == 0.0
    assert r.counters["thermal"]["steps"] > 0 and r.counters["thermal"]["reprograms"] > 0
    assert r.counters["magnetic"]["surrogate_evaluations"] == 0 and r.counters["contact"]["contacts_generated"] == 0
    t, T = _series(out, "T_K")
    assert t.size > 50
    t_on = 0.05                                          # heating starts after the 0.05 s 'programmed' phase
    T_at_tau = np.interp(t_on + 0.1, t, T)
    assert T_at_tau == pytest.approx(360.0 - 67.0 * math.exp(-1.0), abs=1.0)


def test_schema_keys_are_the_dataclass_fields_and_defaults_come_from_them():
    from dataclasses import fields

    from gripper_twin.scenes import schema

    for sec, cls in schema._CLASSES.items():
        names = {f.name for f in fields(cls)}
        if cls is schema.SceneSpec:   # its sub-sections and the file path are not keys of [scene]
            names -= {"effects", "phases", "gripper", "programming", "object", "thermal", "replay", "path"}
        assert set(schema._SCHEMA[sec]) == names, sec
    minimal = {"scene": {"name": "n", "description": "d"}, "effects": {e: False for e in schema.EFFECTS},
               "phase": [{"name": "p", "duration_s": 0.1}]}
    spec = parse_scene(minimal)
    assert spec.gripper == schema.GripperSection() and spec.replay == schema.ReplaySection()
    assert spec.control_dt_s == schema.SceneSpec.__dataclass_fields__["control_dt_s"].default
    assert spec.phases[0] == schema.Phase("p", 0.1)


def test_fragile_object_force_limit_holds_at_every_physics_step():
    r = run_scene(ENVS / "fragile_object.toml", rerun=False)
    assert r.phases[0]["force_limited"] and r.phases[0]["H_kA_m"] < 120.0   # the guard stopped the ramp
    assert r.held
    assert r.peak_step_N <= 0.3                        # the limit, at every physics step (not sampled)
    assert r.peak_normal_N <= r.peak_step_N            # the control-step samples are a subset
    assert 0.5 * 0.3 < max(r.phases[-1]["normal_N"].values()) <= 0.3    # still a grip, not an open hand


# Ramps slow enough that the fingers' impact on first contact stays below the limit (measured, e.g.: a 0.1 s
# ramp to 120 kA/m hits the sphere with 0.35 N, whatever the guard does afterwards).
@pytest.mark.parametrize("ramp_s, limit_N, release_s", [(0.6, 0.2, 0.05), (0.3, 0.5, 0.02), (0.15, 0.8, 0.05)])
def test_force_limit_holds_for_other_ramps_and_limits(ramp_s, limit_N, release_s):
    from dataclasses import replace

    spec = load_scene(ENVS / "fragile_object.toml")
    close, rel, hold = spec.phases
    spec = replace(spec, phases=(replace(close, ramp_s=ramp_s, force_limit_N=limit_N),
                                 replace(rel, release_s=release_s), replace(hold, duration_s=0.1)))
    r = run_scene(spec, rerun=False)
    assert r.phases[0]["force_limited"] and r.held
    assert r.peak_step_N <= limit_N


def test_cli_scene_list_and_run(tmp_path, capsys):
    import json

    from gripper_twin import cli

    assert cli.main(["scene", "list"]) == 0
    listed = capsys.readouterr().out
    for n in SCENES:
        assert n in listed
    js = tmp_path / "r.json"
    assert cli.main(["scene", "run", str(ENVS / "free_finger.toml"), "--json", str(js)]) == 0
    assert json.loads(js.read_text())["name"] == "free_finger"
    assert cli.main(["scene", "run", str(tmp_path / "missing.toml")]) == 2


def test_gravity_off_zero_gravity_same_field_path():
    on = run_scene(ENVS / "free_finger.toml", rerun=False)
    off = run_scene(ENVS / "free_finger.toml", rerun=False, effects={"gravity": False})
    assert "gravity" not in off.effects_ran
    assert off.counters["magnetic"] == on.counters["magnetic"]
    # no sag: the programmed finger hangs a little differently without its weight
    assert off.phases[-1]["tip_y_mm"]["A"] != on.phases[-1]["tip_y_mm"]["A"]


def test_a_live_stream_gets_every_phase_while_the_scene_runs(tmp_path):
    # a live stream (here rerun's in-memory sink) must receive each phase's frames before the next phase runs,
    # not the whole recording at the end; read what arrived after each phase from the sink's bytes
    import rerun as rr
    from rerun.chunk import RrdReader

    spec = load_scene(ENVS / "paper_gripper.toml")
    stream = rr.RecordingStream("gripper_twin_test_live")
    stream.set_log_time_enabled(False)
    stream.set_log_tick_enabled(False)
    sink = stream.memory_recording()
    received = []            # per phase end: the object's frame indices that had arrived since the last one

    def on_phase(msg):
        part = tmp_path / f"part{len(received)}.rrd"
        part.write_bytes(sink.drain_as_bytes())
        got = []
        for ch in RrdReader(part).stream():
            if str(ch.entity_path) == "/world/bodies/object" and not ch.is_static:
                got += ch.to_record_batch().column("frame").to_pylist()
        received.append(sorted(got))

    r = run_scene(spec, rerun=stream, log=on_phase)
    assert r.rerun is None                                   # a caller's stream: nothing written
    every = spec.replay.every
    steps = np.cumsum([max(1, round(p.duration_s / spec.control_dt_s)) for p in spec.phases])
    assert len(received) == len(spec.phases)
    first = 0
    for got, n in zip(received, steps):
        want = list(range(first, int(n), every))                # control steps of this phase that are recorded
        assert got == want, (got[:3], got[-3:], want[:3], want[-3:])
        first = want[-1] + every
