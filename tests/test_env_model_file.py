"""The gymnasium env built from an SI model file (``gym.make(..., model=FILE)``): a 3-D file selects the shipped
3-D surrogate table, as ``gripper-twin grasp --model`` does, so the fingers' joint stiffness (and the grip forces)
come from the finite-width finger: k_SI = k̄·G·h³ with no width factor (the 2-D table: k̄·G·h²·w)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import gripper_twin  # noqa: F401  (registers the envs)
from gripper_twin.errors import ParameterError
from gripper_twin.io import data_path
from gripper_twin.surrogate import default_table_path

MODEL_3D = str(data_path("models", "paper_finger_3d", "model.toml"))
MODEL_2D = str(data_path("models", "paper_finger", "model.toml"))
G, H, W = 1.0e6, 0.005, 0.010      # the paper finger's G_MAE (Pa), thickness and stated width (m)


def _episode(env, action=0.35):
    env.reset(seed=3)
    u = env.unwrapped
    n, done, peak = 0, False, 0.0
    while not done:
        obs, r, term, trunc, info = env.step(np.array([action], dtype=np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        peak = max(peak, float(np.max(u._nf)))
        n += 1
        done = term or trunc
    return n, peak


def test_a_3d_model_file_drives_the_env_with_the_3d_table():
    env3 = gym.make("GripperTwin/Grasp-v0", model=MODEL_3D)
    env2 = gym.make("GripperTwin/Grasp-v0", model=MODEL_2D)
    c3, c2 = env3.unwrapped.sim.coupling, env2.unwrapped.sim.coupling
    assert c3.sur.dimension == 3 and env3.unwrapped.rig.design.surrogate == str(default_table_path(3))
    assert c2.sur.dimension == 2
    # SI scale of the dimensionless joint stiffness: the whole finger (G h³) vs per unit width (G h² w)
    assert c3.k_scale == pytest.approx(G * H ** 3, rel=1e-12)
    assert c2.k_scale == pytest.approx(G * H ** 2 * W, rel=1e-12)
    n3, peak3 = _episode(env3)
    n2, peak2 = _episode(env2)
    assert n3 == n2 == env3.unwrapped.n_steps          # a whole episode (same schedule) on either table
    assert peak3 > 0.0 and peak2 > 0.0 and peak3 != peak2
    env3.close()
    env2.close()


def test_a_model_file_that_is_not_the_tables_finger_is_refused(tmp_path):
    text = open(MODEL_3D).read().replace("width_mm = 10.0", "width_mm = 12.0")
    assert "width_mm = 12.0" in text
    f = tmp_path / "wide.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=r"geometry.width \(w/h\)"):
        gym.make("GripperTwin/Grasp-v0", model=str(f))
