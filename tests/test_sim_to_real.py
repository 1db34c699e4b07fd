"""The env's sim-to-real options: off = absent, each changes what it should and nothing else, bad values refused."""
import gymnasium as gym
import mujoco
import numpy as np
import pytest

import gripper_twin.env  # noqa: F401  (registers the ids)
from gripper_twin.env.baselines import ScriptedController
from gripper_twin.env.grasp import OBS_NOISE_STD, SIM_TO_REAL, Randomization
from gripper_twin.errors import ParameterError

ID = "GripperTwin/Grasp-v0"
OFF = dict(obs_noise=0.0, force_latency_steps=0, action_delay_steps=0, field_slew_kA_m_s=None,
           finger_stiffness_error=0.0, object_shape="box")


@pytest.fixture(scope="module")
def env():
    e = gym.make(ID, randomize=True)
    yield e.unwrapped
    e.close()


def _scripted_actions(env, seed, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    pol = ScriptedController()
    pol.reset(env)
    acts = []
    for _ in range(env.n_steps):
        acts.append(pol(obs))
        obs, r, te, tr, _ = env.step(acts[-1])
        if te or tr:
            break
    return acts


def _run(env, seed, actions, options=None):
    """(observations, true states, rewards) of an open-loop action sequence."""
    obs, _ = env.reset(seed=seed, options=options)
    O, S, R = [obs], [env._state.copy()], []
    for a in actions:
        obs, r, te, tr, _ = env.step(a)
        O.append(obs)
        S.append(env._state.copy())
        R.append(r)
        if te or tr:
            break
    return np.array(O), np.array(S), np.array(R)


@pytest.fixture(scope="module")
def reference(env):
    acts = _scripted_actions(env, 1_000_001)
    return acts, _run(env, 1_000_001, acts)


def test_options_off_equal_options_absent(env, reference):
    acts, (O, S, R) = reference
    O2, S2, R2 = _run(env, 1_000_001, acts, options=OFF)
    assert np.array_equal(O, O2) and np.array_equal(S, S2) and np.array_equal(R, R2)
    assert len(R) == env.n_steps    # the reference is a full episode


def test_observation_noise_changes_only_what_the_controller_sees(env, reference):
    acts, (O, S, R) = reference
    On, Sn, Rn = _run(env, 1_000_001, acts, options={"obs_noise": 1.0})
    assert np.array_equal(Sn, S) and np.array_equal(Rn, R)        # physics, rewards untouched
    d = On.astype(float) - O.astype(float)
    exact = OBS_NOISE_STD == 0
    assert np.all(d[:, exact] == 0)
    # per channel, the sample std of the noise is its documented std (≈ 90 samples: ±25 %); forces clip at 0
    for i in (0, 1, 2, 3, 6, 7, 8, 9, 10, 11):
        assert np.std(d[:, i]) == pytest.approx(OBS_NOISE_STD[i], rel=0.25)
    # a per-channel vector: only that channel is noisy
    std = np.zeros(16)
    std[13] = 1e-3
    On, _, _ = _run(env, 1_000_001, acts, options={"obs_noise": tuple(std)})
    d = On.astype(float) - O.astype(float)
    assert np.all(np.delete(d, 13, axis=1) == 0) and np.std(d[:, 13]) == pytest.approx(1e-3, rel=0.25)


def test_force_latency_delays_the_force_channels_only(env, reference):
    acts, (O, S, R) = reference
    L = 3
    Ol, Sl, Rl = _run(env, 1_000_001, acts, options={"force_latency_steps": L})
    assert np.array_equal(Sl, S) and np.array_equal(Rl, R)
    assert np.array_equal(Ol[L:, 4:6], O[:-L, 4:6]) and np.all(Ol[:L, 4:6] == 0)
    assert np.array_equal(np.delete(Ol, [4, 5], axis=1), np.delete(O, [4, 5], axis=1))


def test_action_delay_equals_shifted_actions(env, reference):
    acts, _ = reference
    D = 2
    Od, Sd, Rd = _run(env, 1_000_001, acts[:-D], options={"action_delay_steps": D})
    shifted = [np.zeros(1, np.float32)] * D + list(acts[:-D])
    Os, Ss, Rs = _run(env, 1_000_001, shifted[:len(acts) - D])
    assert np.array_equal(Od, Os) and np.array_equal(Rd, Rs)


def test_field_slew_limit_in_kA_m_per_s(env):
    env.reset(seed=0, options={"field_slew_kA_m_s": 1500.0})
    per_step = 1500.0 * env.dt / env.max_field_kA_m          # 30 kA/m per 20 ms step of 150 kA/m: 0.2
    for k in range(1, 4):
        obs, *_ = env.step(np.array([1.0], np.float32))
        assert obs[12] == pytest.approx(min(1.0, k * per_step), abs=1e-6)


def test_finger_stiffness_error_scales_the_calibrated_stiffness(env):
    c = env.sim.coupling
    joints = np.concatenate([np.arange(env.model.njnt)[c.jid[F]] for F in c.fingers])
    seen = {}
    for e in (0.0, 0.2, 0.0):           # back to 0: the calibrated values return (no compounding)
        env.reset(seed=0, options={"finger_stiffness_error": e, "randomize": False})
        k0 = env.model.jnt_stiffness[joints].copy()
        env.step(np.array([0.5], np.float32))
        seen.setdefault(e, []).append((k0, env.model.jnt_stiffness[joints].copy()))
    (a0, a1), (c0, c1) = seen[0.0]
    (b0, b1), = seen[0.2]
    assert np.array_equal(a0, c0) and np.array_equal(a1, c1)
    assert np.allclose(b0, 1.2 * a0, rtol=1e-12) and np.allclose(b1, 1.2 * a1, rtol=1e-12)


@pytest.mark.parametrize("shape, gtype", [("cylinder", mujoco.mjtGeom.mjGEOM_CYLINDER),
                                          ("sphere", mujoco.mjtGeom.mjGEOM_SPHERE)])
def test_object_shapes_rest_on_the_table_with_their_inertia(env, shape, gtype):
    env.reset(seed=0, options={"object_shape": shape, "randomize": False})
    m, g, b = env.model, env.rig.obj_geom, env.rig.obj_body
    assert m.geom_type[g] == gtype
    d = env.params.object_size_m[0]
    mass = env.params.mass_kg
    if shape == "sphere":
        assert m.body_inertia[b] == pytest.approx(np.full(3, 0.4 * mass * (d / 2) ** 2))
    for _ in range(10):                  # field off: the object stays where it stands (the table is under it)
        obs, *_ = env.step(np.array([0.0], np.float32))
    assert abs(obs[8]) < 1e-3 and np.linalg.norm(obs[9:12]) < 0.01
    env.reset(seed=0, options={"randomize": False})
    assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX


@pytest.mark.parametrize("name, bad", [("obs_noise", -0.1), ("obs_noise", 11.0), ("obs_noise", (0.1, 0.2)),
                                       ("force_latency_steps", -1), ("force_latency_steps", 1.5),
                                       ("force_latency_steps", 26), ("action_delay_steps", -2),
                                       ("action_delay_steps", "2"), ("field_slew_kA_m_s", 0.0),
                                       ("field_slew_kA_m_s", -5.0), ("finger_stiffness_error", 0.6),
                                       ("object_shape", "cone")])
def test_bad_values_are_refused_in_one_line(env, name, bad):
    for make in (lambda: env.reset(seed=0, options={name: bad}), lambda: gym.make(ID, **{name: bad})):
        with pytest.raises(ParameterError, match=name) as e:
            make()
        assert "\n" not in str(e.value)


def test_randomisation_ranges_draw_inside_and_refuse_bad_ranges():
    e = gym.make(ID, randomize=True, randomization=SIM_TO_REAL).unwrapped
    shapes = set()
    for s in range(12):
        p = e.reset(seed=s)[1]["params"]
        for k in ("obs_noise", "field_slew_kA_m_s", "finger_stiffness_error", "force_latency_steps",
                  "action_delay_steps"):
            assert SIM_TO_REAL[k][0] <= p[k] <= SIM_TO_REAL[k][1]
        shapes.add(p["object_shape"])
    assert shapes == {"box", "cylinder", "sphere"}
    e.close()
    for bad in (dict(obs_noise=(1.0, 0.5)), dict(force_latency_steps=(0, 30)), dict(object_shapes=("cone",)),
                dict(field_slew_kA_m_s=(0.0, 10.0))):
        with pytest.raises(ParameterError) as err:
            Randomization(**bad)
        assert "\n" not in str(err.value)
