"""The gymnasium grasp envs: API conformance, seeding, termination, clipping, errors, vector envs, training."""
import warnings

import gymnasium as gym
import numpy as np
import pytest

import gripper_twin.env  # noqa: F401  (registers the ids)
from gripper_twin.env.baselines import RandomController, ScriptedController, evaluate, run_episode
from gripper_twin.errors import ParameterError

from sim_support import offscreen_gl_or_skip

ID, SWITCH_ID = "GripperTwin/Grasp-v0", "GripperTwin/GraspSwitch-v0"


@pytest.fixture(scope="module")
def env():
    e = gym.make(ID)
    yield e
    e.close()


@pytest.mark.parametrize("env_id", [ID, SWITCH_ID])
def test_check_env_passes_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        e = gym.make(env_id)
        check_env(e.unwrapped, skip_render_check=True)
        e.close()
    assert [str(w.message) for w in caught] == []


def test_check_env_with_render_check_and_rgb_array_frames():
    """gymnasium's check_env including its render check; frames are (h, w, 3) uint8, not blank, and show motion."""
    from gymnasium.utils.env_checker import check_env

    offscreen_gl_or_skip()
    e = gym.make(ID, render_mode="rgb_array", width=64, height=48)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(e.unwrapped)
    assert [str(w.message) for w in caught] == []
    e.reset(seed=0)
    first = e.render()
    assert first.shape == (48, 64, 3) and first.dtype == np.uint8 and first.std() > 5.0
    for _ in range(25):                      # close the fingers and lift: the picture must change
        e.step(np.array([1.0], np.float32))
    assert np.abs(e.render().astype(int) - first).max() > 50
    e.close()


def test_registered_horizon_fits_time_aware_wrappers():
    """The ids carry max_episode_steps = the default episode length, so TimeLimit / TimeAwareObservation work;
    the TimeLimit and the env's own truncation coincide. No reward_threshold (see gripper_twin.env)."""
    from gymnasium.wrappers import TimeAwareObservation

    for env_id in (ID, SWITCH_ID):
        assert gym.spec(env_id).max_episode_steps == gripper_twin.env.MAX_EPISODE_STEPS == 90
        assert gym.spec(env_id).reward_threshold is None
    e = TimeAwareObservation(gym.make(ID))
    assert e.unwrapped.n_steps == e.spec.max_episode_steps == 90
    obs, _ = e.reset(seed=0)
    assert obs.shape == (17,) and obs[-1] == 0
    pol = ScriptedController()
    pol.reset(e)
    for k in range(1, 200):
        obs, r, term, trunc, info = e.step(pol(obs[:16]))
        assert obs[-1] == k
        if term or trunc:
            break
    assert trunc and not term and k == 90 and info["is_success"]
    e.close()


def test_metadata_render_fps_matches_dt(env):
    u = env.unwrapped
    assert u.metadata["render_fps"] == round(1 / u.dt) == 50
    assert env.observation_space.shape == (16,) and env.observation_space.dtype == np.float32


def _rollout(env, seed, n=30, options=None):
    obs, info = env.reset(seed=seed, options=options)
    pol = ScriptedController()
    pol.reset(env)
    traj = [obs]
    for _ in range(n):
        obs, r, term, trunc, _ = env.step(pol(obs))
        traj.append(obs)
        if term or trunc:
            break
    return info["params"], np.array(traj)


def test_seeding_is_reproducible(env):
    p1, t1 = _rollout(env, 7, options={"randomize": True})
    p2, t2 = _rollout(env, 7, options={"randomize": True})
    p3, _ = _rollout(env, 8, options={"randomize": True})
    assert p1 == p2 and np.array_equal(t1, t2)
    assert p1 != p3


def test_reset_options_override_and_validate(env):
    _, info = env.reset(seed=0, options={"randomize": True, "mass_kg": 0.02, "force_limit_N": 0.9})
    assert info["params"]["mass_kg"] == 0.02 and info["params"]["force_limit_N"] == 0.9
    with pytest.raises(ParameterError, match="unknown reset options"):
        env.reset(options={"masss": 1.0})
    with pytest.raises(ParameterError, match="object_size_m"):
        env.reset(options={"object_size_m": (0.05, 0.02, 0.02)})   # larger than the gap was made for


def test_force_limit_terminates_with_crush(env):
    env.reset(seed=0, options={"force_limit_N": 0.2})
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.array([1.0], np.float32))
        if term:
            break
    assert term and not trunc and info["crushed"] and info["max_normal_N"] > 0.2
    assert r <= -50.0 + 1e-6 and info["is_success"] is False


def test_never_closing_is_a_drop(env):
    env.reset(seed=0)
    for _ in range(env.unwrapped.n_steps):
        obs, r, term, trunc, info = env.step(np.array([0.0], np.float32))
        if term or trunc:
            break
    assert term and info["dropped"] and info["phase"] == "lift"


def test_actions_are_clipped(env):
    env.reset(seed=1)
    o1, r1, *_ = env.step(np.array([0.3], np.float32))
    o1b, *_ = env.step(np.array([1.0], np.float32))
    env.reset(seed=1)
    o2, r2, *_ = env.step(np.array([0.3], np.float32))
    o2b, *_ = env.step(np.array([7.5], np.float32))
    assert np.array_equal(o1, o2) and np.array_equal(o1b, o2b) and o2b[12] == 1.0


def test_nan_action_raises(env):
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="NaN"):
        env.step(np.array([np.nan], np.float32))


def test_switch_env_actions():
    e = gym.make(SWITCH_ID)
    e.reset(seed=0)
    with pytest.raises(ParameterError, match="0 \\(off\\), 1 \\(on\\) or 2"):
        e.step(3)
    obs, *_ = e.step(1)
    assert np.isclose(obs[12], 3.0 * e.unwrapped.dt)      # slew-rate limited driver: 3/s
    e.close()


def test_scripted_holds_and_releases_nominal_object(env):
    ret, ok, peak, outcome, steps = run_episode(env, ScriptedController(), seed=0)
    assert ok and outcome == "released" and steps == env.unwrapped.n_steps
    assert peak < env.unwrapped.force_limit_N and ret > 60


def test_fast_normal_forces_match_contact_reader(env):
    u = env.unwrapped
    env.reset(seed=0)
    for _ in range(15):
        env.step(np.array([0.5], np.float32))
    fast = u.rig.normal_forces()
    slow = u.rig.reader.read(u.data)
    assert max(fast) > 0.1
    assert np.allclose(fast, [slow[F].normal_N for F in u.rig.fingers], rtol=1e-12, atol=1e-12)
    # the contact sensors (normal_forces) and the loop over data.contact read the same efc_force
    assert np.allclose(fast, u.rig.normal_forces_loop(), rtol=1e-12, atol=1e-12)


def test_sim_frame_for_replays(env):
    env.reset(seed=0)
    f = env.unwrapped.sim_frame()
    assert {"time", "bodies", "contacts", "forces", "scalars", "geoms"} <= set(f)
    assert "object" in f["bodies"] and "carriage" in f["bodies"]
    assert "geoms" not in env.unwrapped.sim_frame()


def test_vector_env_sync_smoke():
    venv = gym.make_vec(ID, num_envs=2, vectorization_mode="sync")
    obs, info = venv.reset(seed=[1, 2])
    assert obs.shape == (2, 16) and obs.dtype == np.float32
    for _ in range(4):
        obs, r, term, trunc, info = venv.step(np.full((2, 1), 0.2, np.float32))
    assert r.shape == (2,) and obs.shape == (2, 16)
    venv.close()


def test_scene_argument():
    with pytest.raises(ParameterError, match="does not exist"):
        gym.make(ID, scene="no/such/scene.toml")


def test_random_policy_fails(env):
    res = evaluate(RandomController(), env=env, episodes=3, seed=0)
    assert res.success_rate == 0.0


def test_training_smoke(tmp_path):
    from gripper_twin.env.cem import train_cem
    from gripper_twin.env.policies import TanhPolicy, load_trained

    logd = train_cem(steps=600, out=tmp_path, population=4, elite=2, episodes=1, workers=1, progress=False)
    assert logd["env_steps"] >= 600 and logd["iterations"] >= 1
    assert (tmp_path / "policy.npz").is_file() and (tmp_path / "learning_curve.png").is_file()
    pol = load_trained(tmp_path / "policy.npz")
    assert isinstance(pol, TanhPolicy) and np.allclose(pol.params, logd["policy"].params)
    e = gym.make(ID)
    run_episode(e, pol, seed=1)
    e.close()


def test_evaluate_cli(capsys):
    from gripper_twin.cli import main

    assert main(["evaluate", "--policy", "scripted", "--episodes", "2", "--no-randomize"]) == 0
    out = capsys.readouterr().out
    assert "success rate 100.0 %" in out and "max force" in out
    assert main(["evaluate", "--policy", "no_such_file.npz", "--episodes", "1"]) == 2


README_TRAINED_SUCCESS = 0.867     # README: the shipped CEM policy, 300 held-out randomised episodes (260 / 300)


def test_shipped_trained_policy_on_held_out_seeds():
    """models/grasp_cem on the first 40 of the README's 300 held-out randomised episodes (seeds 1 000 000…),
    paired with the scripted controller on the same seeds (the same objects):

    * its success rate agrees with the README's 86.7 % within 2.58 binomial standard errors of 40 episodes
      (a two-sided 99 % band: fails below 72.8 %);
    * paired with the scripted controller, the one-sided 95 % upper bound of (trained − scripted) is ≥ 0:
      these episodes give no evidence that it is worse. (That it is better, +6.3 points with a paired SE of
      1.6, is a 300-episode measurement in the README; 40 episodes cannot show it.)"""
    from gripper_twin.env.baselines import load_policy
    from gripper_twin.env.compare import paired_difference

    n = 40
    e = gym.make(ID, randomize=True)
    trained = evaluate(load_policy("trained"), env=e, episodes=n)
    scripted = evaluate(ScriptedController(), env=e, episodes=n)
    e.close()
    p = README_TRAINED_SUCCESS
    assert abs(trained.success_rate - p) <= 2.58 * np.sqrt(p * (1 - p) / n), trained.success_rate
    pair = paired_difference(trained.success_flags, scripted.success_flags)
    assert pair.n == n and pair.a_successes == trained.successes and pair.b_successes == scripted.successes
    assert pair.upper_bound(1.645) >= 0.0, pair.to_dict()


def test_paired_difference_by_hand():
    """d = mean(a − b) and SE = sqrt((discordant/N − d²)/N), checked on a 5-episode example worked by hand."""
    from gripper_twin.env.compare import paired_difference

    pd = paired_difference([1, 1, 0, 0, 1], [1, 0, 1, 0, 0])
    assert (pd.a_only, pd.b_only, pd.a_successes, pd.b_successes) == (2, 1, 3, 2)
    assert pd.difference == pytest.approx(0.2) and pd.standard_error == pytest.approx(np.sqrt((0.6 - 0.04) / 5))
    assert pd.lower_bound(1.645) == pytest.approx(0.2 - 1.645 * np.sqrt(0.112))
    with pytest.raises(ParameterError, match="same, non-zero number"):
        paired_difference([1, 0], [1])


def test_ppo_training_smoke(tmp_path):
    """The optional Stable-Baselines3 path (pip install -e '.[rl]'): a few PPO updates, a saved policy that
    loads and acts, and the learning-curve plot. Skipped where the extra is not installed (CI)."""
    pytest.importorskip("stable_baselines3", reason="optional extra gripper-twin[rl] (stable-baselines3, torch) "
                        "not installed: the PPO path is not tested")
    from gripper_twin.env.policies import SB3Policy, load_trained
    from gripper_twin.env.ppo import train_ppo

    logd = train_ppo(steps=1024, out=tmp_path, n_envs=1, progress=False, log=lambda *a: None, log_std_init=-1.0)
    assert logd["env_steps"] >= 1024
    assert (tmp_path / "policy.zip").is_file() and (tmp_path / "learning_curve.png").is_file()
    pol = load_trained(tmp_path / "policy.zip")
    assert isinstance(pol, SB3Policy)
    e = gym.make(ID)
    obs, _ = e.reset(seed=3)
    a = pol(obs)
    assert e.action_space.contains(np.asarray(a, dtype=np.float32).reshape(e.action_space.shape))
    e.close()


def test_grip_shaping_pays_only_for_a_safe_grip_before_the_lift():
    """grip_reward (off by default): paid in the wait phase while both fingers press below 80 % of the limit."""
    e = gym.make(ID, grip_reward=1.0)
    pol = ScriptedController()
    obs, _ = e.reset(seed=5)
    pol.reset(e)
    paid = []
    done = False
    while not done:
        obs, r, term, trunc, info = e.step(pol(obs))
        done = term or trunc
        if info["reward_grip"]:
            nf = info["normal_N"]
            assert info["phase"] == "wait" and min(nf) > 0.05 and max(nf) < 0.8 * info_limit(e)
        paid.append(info["reward_grip"])
    e.close()
    assert sum(paid) > 0
    e0 = gym.make(ID)
    e0.reset(seed=5)
    _, _, _, _, info0 = e0.step(np.array([0.0], np.float32))
    e0.close()
    assert "reward_grip" not in info0


def info_limit(e):
    return e.unwrapped.params.force_limit_N


def test_tanh_policy_parameter_count_matches_its_docstring_and_the_shipped_policy():
    from pathlib import Path

    from gripper_twin.env.policies import FEATURES, TanhPolicy

    pol = TanhPolicy()
    # a grip map and a release map over the 7 features + force ratio + contact flag, and one bias per phase
    assert len(FEATURES) == 7 and pol.n_params == 2 * (7 + 2) + 5 == 23
    assert "2 × 9 + 5 = 23" in TanhPolicy.__doc__
    shipped = TanhPolicy.load(Path(__file__).resolve().parents[1] / "models" / "grasp_cem" / "policy.npz")
    assert shipped.n_params == 23
