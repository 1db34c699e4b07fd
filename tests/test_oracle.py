"""Env state snapshots (get_state / set_state) and the privileged oracle's feasibility labels and plans."""
import math

import gymnasium as gym
import numpy as np
import pytest

import gripper_twin.env  # noqa: F401  (registers the ids)
from gripper_twin.env.baselines import EvalResult, ScriptedController, run_episode
from gripper_twin.env.oracle import (OracleController, feasibility, force_map_for, hold_limit_ok, label_episode,
                                     lift_acceleration, required_grip_N)
from gripper_twin.errors import ParameterError

ID = "GripperTwin/Grasp-v0"


@pytest.fixture(scope="module")
def env():
    e = gym.make(ID, randomize=True)
    yield e.unwrapped
    e.close()


def _episode(env, seed, policy):
    """Snapshots before every step, the actions and (obs, reward, terminated, truncated, max force) after it."""
    obs, _ = env.reset(seed=seed)
    policy.reset(env, seed)
    snaps, acts, out = [], [], []
    while True:
        snaps.append(env.get_state())
        a = policy(obs)
        acts.append(a)
        obs, r, te, tr, info = env.step(a)
        out.append((obs, r, te, tr, info["max_normal_N"], info["normal_N"]))
        if te or tr:
            return snaps, acts, out


def test_set_state_round_trip_is_bit_exact_after_randomised_resets(env):
    """Branch an episode at its start, middle and last step, after another (randomised) episode has changed the
    model's object and the env's rng: the replay is identical bit for bit, and so is the next reset's draw."""
    snaps, acts, out = _episode(env, 1_000_003, ScriptedController())
    assert len(acts) == env.n_steps      # a full (successful) episode, so the branches cover every phase
    for k0 in (0, len(acts) // 2, len(acts) - 1):
        env.reset(seed=17)                            # another object, calibration, rng state
        env.step(np.array([0.7], np.float32))
        env.set_state(snaps[k0])
        for a, (o0, r0, te0, tr0, m0, n0) in zip(acts[k0:], out[k0:]):
            o, r, te, tr, info = env.step(a)
            assert np.array_equal(o, o0) and r == r0 and (te, tr) == (te0, tr0)
            assert info["max_normal_N"] == m0 and np.array_equal(info["normal_N"], n0)
    env.set_state(snaps[-1])
    p1 = env.reset()[1]["params"]
    env.reset(seed=5)
    env.set_state(snaps[-1])
    assert env.reset()[1]["params"] == p1


def test_set_state_refuses_a_foreign_snapshot_with_one_line(env):
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="set_state") as e:
        env.set_state({"physics": np.zeros(3), "model": {}})
    assert "\n" not in str(e.value)
    with pytest.raises(ParameterError, match="set_state"):
        env.set_state([1, 2])
    fresh = gym.make(ID).unwrapped
    with pytest.raises(ParameterError, match="before reset"):
        fresh.get_state()


def test_lift_acceleration_matches_the_schedules_second_derivative(env):
    """Eq. (1)'s a_max = π²L/(2T²) against a central difference of Schedule.height (the base's motion)."""
    s, h = env.schedule, 1e-5
    t = np.linspace(s.edges[0] + 2 * h, s.edges[1] - 2 * h, 4001)
    acc = np.array([(s.height(x + h) - 2 * s.height(x) + s.height(x - h)) / h ** 2 for x in t])
    assert lift_acceleration(s) == pytest.approx(np.abs(acc).max(), rel=1e-3)
    # 2 μ N = m (g + a): a 10 g object with μ = 0.5 needs 0.1 N per finger at rest
    assert required_grip_N(0.01, 0.5, 0.0) == pytest.approx(0.0981)


def test_obviously_infeasible_episode_is_labelled_so_and_no_policy_succeeds(env):
    """50 g, μ = 0.3, 0.5 N limit: friction can carry at most 2μF_lim = 0.30 N of the 0.49 N weight, so eq. (2)
    labels it infeasible (and the Coulomb heuristic too: 0.95 N needed per finger). Independently, the planner's
    search over field schedules finds none and the scripted controller fails."""
    opts = dict(randomize=False, mass_kg=0.05, friction=0.3, force_limit_N=0.5, object_scale=1.0, x_offset_m=0.0)
    env.reset(seed=0, options=opts)
    lab, plan = label_episode(env)
    assert lab.label == "infeasible" and lab.reason == "hold" and plan is None and lab.rollouts == 0
    assert not lab.coulomb.feasible and lab.coulomb.reason == "window"
    assert lab.coulomb.required_N == pytest.approx(0.05 * (9.81 + lift_acceleration(env.schedule)) / 0.6)
    search = OracleController(levels=np.arange(0.3, 1.01, 0.1), ramp_steps=10, release_offsets=(0,), refine=3)
    env.reset(seed=0, options=opts)
    assert search.plan(env)[1] is False and search.rollouts >= 8
    oracle = OracleController()
    for policy in (oracle, ScriptedController()):
        _, ok, *_ = run_episode(env, policy, seed=0, options=opts)
        assert not ok
    assert not oracle.found and oracle.label.label == "infeasible"


def test_obviously_feasible_episode_is_labelled_so_and_the_oracle_succeeds(env):
    """10 g, μ = 0.8, 1.5 N limit: 0.07 N needed per finger, a twenty-fold window; the planner finds a schedule
    (label feasible), and executing it succeeds, also with a 15 % calibration error it corrects for."""
    for err in (0.0, -0.15):
        opts = dict(randomize=False, mass_kg=0.01, friction=0.8, force_limit_N=1.5, field_error=err)
        env.reset(seed=0, options=opts)
        lab = feasibility(env.params, env, force_map_for(env))
        assert lab.feasible and lab.reason == "ok" and lab.required_N < 0.1
        oracle = OracleController(levels=np.arange(0.3, 0.81, 0.1))    # a coarse search keeps the test short
        _, ok, peak, outcome, _ = run_episode(env, oracle, seed=0, options=opts)
        assert oracle.label.label == "feasible" and oracle.label.reason == "planned"
        assert ok and oracle.found and outcome == "released" and peak < 1.5


def test_hold_condition_is_eq2_at_its_boundary(env):
    """Eq. (2) by hand: 2μF_lim against m(g − 2δ/T_h²), δ = 1 cm, T_h = 0.5 s: g_eff = 9.81 − 0.08 = 9.73 m/s²."""
    env.reset(seed=0, options=dict(randomize=False, mass_kg=0.02, force_limit_N=0.5))
    p = env.params
    mu0 = 0.02 * 9.73 / (2 * 0.5)
    from dataclasses import replace
    assert hold_limit_ok(replace(p, friction=mu0 * 1.001), env)
    assert not hold_limit_ok(replace(p, friction=mu0 * 0.999), env)
    # a sphere or a cylinder can be carried by tilted contact normals: no condition is stated
    assert hold_limit_ok(replace(p, friction=mu0 * 0.5, object_shape="sphere"), env)
    assert hold_limit_ok(replace(p, friction=mu0 * 0.5, object_shape="cylinder"), env)


def test_a_cylinder_the_planner_cannot_hold_is_undecided_not_infeasible(env):
    """The same heavy, slippery object as a cylinder: no necessary condition is stated for it, and the (coarse)
    planner finds no schedule, so the label is the third class."""
    opts = dict(randomize=False, mass_kg=0.05, friction=0.3, force_limit_N=0.5, object_shape="cylinder")
    env.reset(seed=0, options=opts)
    search = OracleController(levels=np.arange(0.3, 1.01, 0.1), ramp_steps=10, release_offsets=(0,), refine=2,
                              exhaustive=False)
    lab, plan = label_episode(env, search)
    assert lab.label == "undecided" and lab.reason == "no schedule found" and plan is None and lab.rollouts > 0


def test_field_label_when_the_largest_field_grips_too_little(env):
    """A field of 0.5 of a weak driver cannot reach a grip that a heavy object needs: reason 'field'."""
    weak = gym.make(ID, max_field_kA_m=40.0).unwrapped
    weak.reset(seed=0, options=dict(mass_kg=0.05, friction=0.5, force_limit_N=2.0))
    lab = feasibility(weak.params, weak, force_map_for(weak))
    assert lab.max_grip_N < lab.required_N < lab.limit_N and lab.reason == "field" and not lab.feasible
    weak.close()


def test_feasibility_summary_by_hand():
    r = EvalResult(episodes=4, successes=2, success_flags=[True, True, False, False],
                   feasible_flags=[True, True, True, False])
    s = r.feasibility_summary()
    assert s["feasible"] == 3 and s["feasible_fraction"] == 0.75
    assert s["feasible_fraction_se"] == pytest.approx(math.sqrt(0.75 * 0.25 / 4))
    assert s["success_rate_feasible"] == pytest.approx(2 / 3)
    assert s["success_rate_feasible_se"] == pytest.approx(math.sqrt(2 / 3 * 1 / 3 / 3))
    assert s["successes_infeasible"] == 0


def test_label_summary_by_hand():
    r = EvalResult(episodes=5, successes=3, success_flags=[True, True, False, True, False],
                   labels=["feasible", "feasible", "undecided", "undecided", "infeasible"])
    s = r.label_summary()
    assert (s["planner_feasible"], s["planner_infeasible"], s["planner_undecided"]) == (2, 1, 2)
    assert s["planner_undecided_fraction_se"] == pytest.approx(math.sqrt(0.4 * 0.6 / 5))
    assert s["success_rate_planner_feasible"] == 1.0 and s["success_rate_planner_undecided"] == 0.5
    assert s["success_rate_planner_undecided_se"] == pytest.approx(0.5 / math.sqrt(2))
    assert EvalResult(episodes=1, successes=0).label_summary() == {}


def test_evaluate_cli_reports_feasibility(capsys, tmp_path):
    """The adapter prints the feasible fraction and the success over feasible episodes, and writes them."""
    import json

    from gripper_twin.cli import main

    out = tmp_path / "s.json"
    assert main(["evaluate", "--policy", "scripted", "--episodes", "2", "--no-randomize", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Coulomb      100.0 %" in text and "on those     100.0 %" in text
    s = json.loads(out.read_text())
    assert s["feasible"] == 2 and s["success_rate_feasible"] == s["success_rate"] == 1.0
    assert s["per_episode"]["seed"] == [1_000_000, 1_000_001] and s["per_episode"]["success"] == [True, True]


def test_evaluate_with_planner_labels_runs_the_planner_for_any_policy(tmp_path):
    """--label planner for the scripted controller: the planner labels the nominal episode feasible from the same
    reset state, and the scripted episode that follows is the one it would run unlabelled."""
    from gripper_twin.env.baselines import evaluate

    plain = evaluate(ScriptedController(), episodes=1, randomize=False, label=False)
    labelled = evaluate(ScriptedController(), episodes=1, randomize=False, label="planner")
    assert labelled.labels == ["feasible"] and labelled.returns == plain.returns
    with pytest.raises(ParameterError, match="label"):
        evaluate(ScriptedController(), episodes=1, label="maybe")


def test_paired_eval_combines_only_chunks_every_policy_has(tmp_path):
    """The README table's arithmetic on constructed chunk files: two chunks of 2 seeds, the second missing for
    one policy, so only the first is used; by hand: oracle 1/2, scripted 2/2 → paired +0.5 ± 0.5."""
    import json

    from gripper_twin.env.paired_eval import combine

    def put(name, s0, success, label=None):
        d = {"seed": [s0, s0 + 1], "success": success, "label": label or []}
        (tmp_path / f"{name}_{s0}.json").write_text(json.dumps(d))

    put("oracle", 10, [True, False], ["feasible", "undecided"])
    put("scripted", 10, [True, True])
    put("oracle", 12, [True, True], ["feasible", "feasible"])
    r = combine(tmp_path, policies=("oracle", "scripted"))
    assert r["episodes"] == 2 and r["labels"]["undecided"]["count"] == 1
    s = r["scripted"]
    assert s["success"] == 1.0 and s["success_feasible"] == 1.0 and s["ratio_to_oracle"] == 2.0
    assert s["paired_minus_oracle"] == 0.5 and s["paired_se"] == pytest.approx(math.sqrt((0.5 - 0.25) / 2))
    assert r["oracle"]["success_feasible"] == 1.0 and r["oracle"]["se"] == pytest.approx(0.5 / math.sqrt(2))
    # the ratio's paired delta-method SE by hand: a − 2·o = (−1, 1), std 1, so 1 / (√2 · 0.5)
    assert s["ratio_se"] == pytest.approx(1.0 / (math.sqrt(2) * 0.5))


def test_paired_eval_table_without_feasible_episodes_has_nulls_not_nan(tmp_path):
    """A chunk where the oracle solved nothing and no episode is feasible: the success over feasible episodes and
    the ratio to the oracle are undefined, so they are JSON null (strict JSON, no NaN); the defined ones stay."""
    import json

    from gripper_twin.env.paired_eval import combine

    for name, success, label in (("oracle", [False, False], ["undecided", "infeasible"]),
                                 ("scripted", [True, False], [])):
        (tmp_path / f"{name}_0.json").write_text(json.dumps({"seed": [0, 1], "success": success, "label": label}))
    r = combine(tmp_path, policies=("oracle", "scripted"))
    json.dumps(r, allow_nan=False)   # raises on NaN
    s = r["scripted"]
    assert s["success"] == 0.5 and s["success_feasible"] is None and s["se_feasible"] is None
    assert s["ratio_to_oracle"] is None and s["ratio_se"] is None


def test_relabel_witness_turns_undecided_episodes_a_controller_solved_into_feasible(tmp_path):
    """Constructed chunks: of two undecided seeds, the scripted controller solved one; that one becomes feasible
    with the oracle's success True (the oracle would execute that run), the other stays undecided; a second
    call changes nothing (the chunk is marked)."""
    import json

    from gripper_twin.env.paired_eval import combine, relabel_witness

    def put(name, success, label=None):
        (tmp_path / f"{name}_10.json").write_text(json.dumps({"seed": [10, 11, 12], "success": success,
                                                              "label": label or []}))

    put("oracle", [True, False, False], ["feasible", "undecided", "undecided"])
    put("shipped", [True, False, False])
    put("scripted", [False, True, False])
    assert relabel_witness(tmp_path) == 1 and relabel_witness(tmp_path) == 0
    r = combine(tmp_path, policies=("oracle", "shipped", "scripted"))
    assert r["labels"]["feasible"]["count"] == 2 and r["labels"]["undecided"]["count"] == 1
    assert r["oracle"]["success"] == pytest.approx(2 / 3)


def test_slip_controller_ratchets_its_force_target_by_the_documented_rule(env):
    """SlipController's target: unchanged before the lift (base below 2 mm, whatever the object height), then
    fraction0 + per_mm·(s_f − s0) with s_f the filtered lag, never lowered; capped at fmax."""
    from gripper_twin.env.baselines import SlipController

    env.reset(seed=0, options=dict(randomize=False))
    c = SlipController(fraction0=0.5, per_mm=0.2, fmax=0.8, s0=5e-4, smooth=0.5)
    c.reset(env)
    obs = np.zeros(16, np.float32)
    obs[15] = 1.0
    obs[8] = -0.005                 # object 5 mm low while the base is down: not a slip
    c(obs)
    assert c.fraction == 0.5 and c.slip == 0.0
    obs[13], obs[8] = 0.010, 0.010 - 0.0025      # lifted, lagging 2.5 mm: s_f = 1.25 mm, then 1.875 mm
    c(obs)
    assert c.slip == pytest.approx(1.25e-3, rel=1e-5) and c.fraction == pytest.approx(0.5 + 0.2 * 0.75, rel=1e-4)
    c(obs)
    assert c.fraction == pytest.approx(0.5 + 0.2 * 1.375, rel=1e-4)
    obs[8] = 0.010                  # the lag vanishes: the filtered slip decays, the target stays
    c(obs)
    assert c.fraction == pytest.approx(0.5 + 0.2 * 1.375, rel=1e-4)
    obs[8] = 0.010 - 0.02           # a large lag: capped
    for _ in range(5):
        c(obs)
    assert c.fraction == 0.8


def test_a_sphere_out_of_reach_is_infeasible_and_nothing_touches_it(env):
    """A 16 mm sphere (scale 0.8) with the field 15 % weak: the largest command never makes contact, so the reach
    condition labels it infeasible after one rollout. Independently, neither the scripted controller nor any
    constant true field of the planner's grid ever presses on it (normal force 0 at every check)."""
    opts = dict(randomize=False, object_scale=0.8, object_shape="sphere", field_error=-0.15, mass_kg=0.01,
                friction=0.8, force_limit_N=1.5, x_offset_m=0.0)
    env.reset(seed=0, options=opts)
    lab, plan = label_episode(env)
    assert lab.label == "infeasible" and lab.reason == "reach" and plan is None and lab.rollouts == 1
    _, ok, peak, *_ = run_episode(env, ScriptedController(), seed=0, options=opts)
    assert not ok and peak == 0.0
    for level in (0.5, 0.85, 1.0):
        env.reset(seed=0, options=opts)
        a = np.array([level / 0.85], np.float32)
        while True:
            _, _, te, tr, info = env.step(a)
            assert info["max_normal_N"] == 0.0
            if te or tr:
                break
    # the full-size sphere is within reach
    env.reset(seed=0, options={**opts, "object_scale": 1.0})
    from gripper_twin.env.oracle import reach_ok
    assert reach_ok(env)


def test_a_closed_loop_witness_labels_feasible_when_the_open_loop_families_fail(env):
    """An easy episode (10 g, μ = 0.8, 1.5 N) with the planner's families cut to one level too weak to grip (0.05):
    no open-loop schedule succeeds, the shipped grip controller does, so its actions are the witness (label
    feasible), and the oracle executing them open loop succeeds. Without witnesses the label is undecided."""
    opts = dict(randomize=False, mass_kg=0.01, friction=0.8, force_limit_N=1.5, x_offset_m=0.0)
    weak = dict(levels=[0.05], ramp_steps=10, release_offsets=(0,), exhaustive=False)
    env.reset(seed=0, options=opts)
    lab, _ = label_episode(env, OracleController(**weak, witnesses=()))
    assert lab.label == "undecided"
    oracle = OracleController(**weak)
    _, ok, *_ = run_episode(env, oracle, seed=0, options=opts)
    assert oracle.label.label == "feasible" and oracle.plan_key == ("witness", "shipped") and ok


def test_paired_eval_refuses_bad_policies_and_seeds_in_one_line(tmp_path, capsys):
    # combine needs the oracle's labels (a KeyError traceback before); a negative seed reached the env
    from gripper_twin.env.paired_eval import main
    for argv in (["--policies", "shipped,scripted"], ["--policies", "oracle,bogus"], ["--seed", "-1"]):
        with pytest.raises(SystemExit) as e:
            main(["--out", str(tmp_path), *argv])
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and err[-1].startswith("python -m gripper_twin.env.paired_eval: error: --"), err
