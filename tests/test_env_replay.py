"""Replay of an evaluated episode by seed: ``gripper-twin evaluate --seed N --rerun OUT.rrd``."""
import json

import gymnasium as gym
import numpy as np
import pytest

import gripper_twin.env  # noqa: F401  (registers the ids)
from gripper_twin.env.baselines import ScriptedController, run_episode
from gripper_twin.errors import ParameterError

SEED = 1_000_004      # a held-out randomised episode the scripted controller carries to the end


def _trajectory(seed, **kw):
    """The unrecorded episode: per step the applied field (kA/m) and finger A's normal force (N), and its return."""
    env = gym.make("GripperTwin/Grasp-v0", randomize=True, **kw)
    policy = ScriptedController()
    fields, forces = [], []
    step = env.step

    def spy(a):
        out = step(a)
        fields.append(out[4]["field_kA_m"])
        forces.append(float(out[4]["normal_N"][0]))
        return out

    env.step = spy
    ret, ok, *_ = run_episode(env, policy, seed=seed)
    names = env.unwrapped.rig.fingers
    env.close()
    return np.array(fields), np.array(forces), ret, ok, names


def test_rerun_by_seed_records_the_same_episode_as_the_unrecorded_run(tmp_path):
    """The .rrd written by evaluate --seed N --rerun holds, step by step, exactly the field and normal force of
    the same seed run without recording (recording only reads the state), and the episode's result is equal."""
    from gripper_twin.cli import main
    from gripper_twin.replay.read import scalar_series

    fields, forces, ret, ok, names = _trajectory(SEED)
    out, js = tmp_path / "ep.rrd", tmp_path / "s.json"
    assert main(["evaluate", "--policy", "scripted", "--seed", str(SEED), "--rerun", str(out),
                 "--label", "coulomb", "--json", str(js)]) == 0
    s = json.loads(js.read_text())
    assert s["episodes"] == 1 and s["mean_return"] == ret and s["per_episode"]["success"] == [ok]
    _, f_rec = scalar_series(out, "plots/gripper/field_kA_m", "frame")
    _, n_rec = scalar_series(out, f"plots/gripper/normal_N/{names[0]}", "frame")
    assert f_rec.size == fields.size + 1 and n_rec.size == forces.size + 1      # the reset frame, then each step
    assert f_rec[0] == 0.0 and np.array_equal(f_rec[1:], fields) and np.array_equal(n_rec[1:], forces)


def test_rerun_of_several_episodes_needs_a_seed_placeholder(tmp_path, capsys):
    from gripper_twin.cli import main

    assert main(["evaluate", "--episodes", "2", "--rerun", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "{seed}" in err[0]
