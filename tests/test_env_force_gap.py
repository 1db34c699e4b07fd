"""Why the gymnasium episode grips with less force on the 3-D table than on the 2-D one (README "2-D × width vs
3-D"): not a stiffness scale or width conversion, but the programmed shape against a fixed clearance.

The env resolves the gap so that each programmed fingertip clears the object by c = 2 mm, so at a field H the grip
force is, to first order, F ≈ F_b − k·c with F_b = k·Δu_y(H) the blocked force: Δu_y the field's free closing of
the tip (finger frame y = the closing axis) and k = 1 / C_yy(H) the tip stiffness along it with the tip free to
slide and rotate (C the inverse of the table's 3 × 3 tip stiffness at H). Both come from the surrogate table, i.e.
from the FE, independently of MuJoCo's hinge chain and contact; the MuJoCo side is measured as the line F(c)
through c = 1 and 2 mm with a nearly frictionless object. The finite-width finger is programmed more curled
(tip rotation 49.7° vs 38.6°): the field closes its tip less along the closing axis and the curled finger is
stiffer along it, so its blocked force is the 2-D one's within a few per cent (as the §4 grip force is), but
the clearance takes a larger part of it.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import gripper_twin  # noqa: F401  (registers the envs)
from gripper_twin.env.grasp import default_design
from gripper_twin.io import data_path
from gripper_twin.surrogate import Surrogate, default_table_path, load

MODEL = {3: str(data_path("models", "paper_finger_3d", "model.toml")),
         2: str(data_path("models", "paper_finger", "model.toml"))}
G, H_M, W_M = 1.0e6, 0.005, 0.010    # the paper finger's G_MAE (Pa), thickness and stated width (m)
ACTION, MAX_FIELD_KA_M = 0.35, 150.0  # the env's default action scale: 52.5 kA/m


def _field():
    return ACTION * MAX_FIELD_KA_M * 1e3 / np.sqrt(G / (4e-7 * np.pi))   # H̄ = H / sqrt(G / mu0)


def _estimate(dim: int, clearance_m: float):
    """(blocked force, force at the clearance, closing stiffness) in N, N, N/m from the table's tip and stiffness."""
    sl = Surrogate(load(default_table_path(dim))).slice(0.1, 1.0)
    t0, _ = sl.evaluate(0.0)
    t1, K = sl.evaluate(_field())
    scale = G * H_M if dim == 3 else G * W_M      # SI k_yy: the whole finger (3-D), per width × w (2-D)
    k = scale / np.linalg.inv(K)[1, 1]
    d = (t1[1] - t0[1]) * H_M
    return k * d, k * (d - clearance_m), k


def _wait_force(dim: int, tmp_path, clearance_m: float) -> float:
    """Mean normal force of the two fingers at the end of the wait phase: constant action, object centred, and a
    nearly frictionless object (0.05; with the default 0.8 the force depends on the sliding history of the
    contact: 0.37–0.55 N in 2-D over x offsets of ±0.5 mm)."""
    p = tmp_path / f"design_{clearance_m:g}.json"
    p.write_text(default_design().replace(clearance_m=clearance_m).to_json())
    env = gym.make("GripperTwin/Grasp-v0", model=MODEL[dim], scene=str(p))
    u = env.unwrapped
    env.reset(seed=3, options={"x_offset_m": 0.0, "friction": 0.05})
    for _ in range(19):                             # the wait phase is 20 steps (0.4 s)
        env.step(np.array([ACTION], dtype=np.float32))
    f = float(np.mean(u._nf))
    env.close()
    return f


def _mujoco_line(dim, tmp_path):
    """(closing stiffness N/m, force extrapolated to zero clearance N) of the MuJoCo gripper, from c = 1 and 2 mm."""
    f1, f2 = _wait_force(dim, tmp_path, 1e-3), _wait_force(dim, tmp_path, 2e-3)
    k = (f1 - f2) / 1e-3
    return k, f1 + k * 1e-3, f2


@pytest.fixture(scope="module")
def mujoco_lines(tmp_path_factory):
    d = tmp_path_factory.mktemp("designs")
    return {dim: _mujoco_line(dim, d) for dim in (2, 3)}


@pytest.mark.parametrize("dim", [2, 3])
def test_the_mujoco_closing_stiffness_is_the_tables(dim, mujoco_lines):
    # measured: 2-D 218 vs 226 N/m, 3-D 306 vs 298 N/m (the table's: tip free to slide and rotate)
    k_mj, _, _ = mujoco_lines[dim]
    _, _, k_table = _estimate(dim, 0.0)
    assert k_mj == pytest.approx(k_table, rel=0.10)


def test_the_3d_finger_loses_more_to_the_clearance_not_in_its_blocked_force(mujoco_lines):
    fb2, f2, k2 = _estimate(2, 2e-3)
    fb3, f3, k3 = _estimate(3, 2e-3)
    assert fb3 / fb2 == pytest.approx(1.0, abs=0.05)    # table, blocked: 0.911 vs 0.877 N (the §4 force: +1.6 %)
    assert k3 / k2 > 1.2                                # the more curled finger is stiffer along the closing axis
    assert f3 / f2 < 0.8                                # so 2 mm of clearance leaves it 0.32 vs 0.43 N
    (k2m, fb2m, f2m), (k3m, fb3m, f3m) = mujoco_lines[2], mujoco_lines[3]
    assert fb3m / fb2m == pytest.approx(1.0, abs=0.06)  # MuJoCo, extrapolated to c = 0: 0.835 vs 0.800 N
    assert f3m / f2m < 0.8                              # at the env's 2 mm: 0.223 vs 0.364 N
