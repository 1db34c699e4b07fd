"""``gripper-twin evaluate``, ``gripper-twin train`` and ``gripper-twin env bench|check|render``."""
from __future__ import annotations

from .common import add_json_arg, write_json

EVALUATE_HELP = ("grasp env: success rate (over all and over feasible episodes), mean return, max force of a policy "
                 "(shipped | grip | scripted | slip | random | trained | oracle | FILE)")
TRAIN_HELP = "grasp env: train a policy (CEM, numpy only; or PPO with Stable-Baselines3)"
ENV_HELP = "grasp env: throughput bench, gymnasium check_env, render an episode"


# ---------------------------------------------------------------------------------------------- evaluate
def add_evaluate_args(p) -> None:
    p.add_argument("--policy", default="scripted", help="shipped | grip (the shipped grip controller, models/grasp_grip) | "
                        "scripted | slip | random | trained (the CEM policy, models/grasp_cem) | "
                        "oracle (privileged planner, Grasp-v0 only) | FILE (.npz from train --algo cem, .zip from PPO, "
                        ".json grip controller)")
    p.add_argument("--episodes", type=int, default=None, help="episodes (default 100; 1 with --rerun)")
    p.add_argument("--seed", type=int, default=1_000_000,
                   help="first episode seed (default 1000000: held out, training uses seeds below it)")
    p.add_argument("--env", default="GripperTwin/Grasp-v0", choices=("GripperTwin/Grasp-v0", "GripperTwin/GraspSwitch-v0"))
    p.add_argument("--no-randomize", action="store_true", help="nominal object and calibration (default: randomised)")
    p.add_argument("--sim-to-real", action="store_true",
                   help="also randomise the sim-to-real options over their documented ranges (gripper_twin.env.grasp.SIM_TO_REAL)")
    p.add_argument("--label", default="auto", choices=("auto", "coulomb", "planner"),
                   help="feasibility labels: coulomb (the Coulomb heuristic, from the parameters), planner (also "
                        "feasible / infeasible / undecided: a planner run per episode, ~1-10 s each); auto (default): "
                        "planner for --policy oracle (its own plan, no extra cost), coulomb otherwise")
    p.add_argument("--rerun", default=None, metavar="OUT.rrd",
                   help="record the evaluated episode(s) as rerun replays (several episodes: put {seed} in the name)")
    add_json_arg(p, help="write the summary (and per-episode seeds, successes, labels) as JSON")


def run_evaluate(args) -> int:
    from ..env.baselines import evaluate, load_policy
    from ..errors import ParameterError, check_range

    episodes = args.episodes if args.episodes is not None else (1 if args.rerun else 100)
    check_range("--episodes", episodes, 1, 1e7)
    record = None
    if args.rerun:
        if episodes > 1 and "{seed}" not in args.rerun:
            raise ParameterError(f"--rerun {args.rerun!r}: with --episodes {episodes} the name needs {{seed}} "
                                 "(one file per episode), or record one episode (--episodes 1)")
        record = lambda s: args.rerun.replace("{seed}", str(s))  # noqa: E731
    policy = load_policy(args.policy)
    from ..env.grasp import SIM_TO_REAL

    label = args.label if args.label != "auto" else ("planner" if args.policy == "oracle" else "coulomb")
    kw = dict(randomization=SIM_TO_REAL) if args.sim_to_real else None
    res = evaluate(policy, args.env, episodes, args.seed, randomize=not args.no_randomize, progress=True,
                   env_kwargs=kw, label=label, record=record)
    s = res.summary()
    print(f"gripper-twin evaluate: policy {args.policy}, {args.env}, {s['episodes']} episodes from seed {args.seed}, "
          f"randomisation {'off' if args.no_randomize else 'on'}{', sim-to-real on' if args.sim_to_real else ''}")
    print(f"  success rate {s['success_rate'] * 100:.1f} % ± {s['success_rate_se'] * 100:.1f} ({res.successes}/{res.episodes})")
    print(f"  Coulomb      {s['feasible_fraction'] * 100:.1f} % ± {s['feasible_fraction_se'] * 100:.1f} of the episodes "
          f"pass the heuristic 2μN ≥ m(g + a) within the force limit and the field's reach (gripper_twin.env.oracle)")
    print(f"  on those     {s['success_rate_feasible'] * 100:.1f} % ± {s['success_rate_feasible_se'] * 100:.1f} "
          f"({round(s['success_rate_feasible'] * s['feasible'])}/{s['feasible']}); successes on the others: "
          f"{s['successes_infeasible']}")
    if label == "planner":
        for c, what in (("feasible", "a planned schedule succeeded in simulation"),
                        ("infeasible", "the hold condition 2μF_lim > m(g - 2δ/T_h²) fails"),
                        ("undecided", "neither")):
            k = s[f"planner_{c}"]
            q = s[f"success_rate_planner_{c}"]
            on = f"; success on them {q * 100:.1f} % ± {s[f'success_rate_planner_{c}_se'] * 100:.1f}" if k else ""
            print(f"  {c:<12} {s[f'planner_{c}_fraction'] * 100:.1f} % ± {s[f'planner_{c}_fraction_se'] * 100:.1f} "
                  f"({k}/{res.episodes}: {what}){on}")
    print(f"  mean return  {s['mean_return']:.2f} (std {s['std_return']:.2f})")
    print(f"  max force    {s['max_force_N']:.3f} N (mean of the episodes' maxima {s['mean_max_force_N']:.3f} N)")
    print("  outcomes     " + ", ".join(f"{k} {v}" for k, v in sorted(s["outcomes"].items())))
    print(f"  {s['steps']} env steps in {s['wall_s']:.1f} s ({s['steps'] / max(s['wall_s'], 1e-9):.0f} steps/s)")
    if record is not None:
        print("  recorded     " + ", ".join(record(x) for x in res.seeds))
    if args.json:
        write_json(args.json, {"policy": args.policy, "env": args.env, "seed": args.seed,
                               "randomize": not args.no_randomize, "sim_to_real": args.sim_to_real, "label": label,
                               **s, "per_episode": res.per_episode()})
    return 0


# ---------------------------------------------------------------------------------------------- train
def add_train_args(p) -> None:
    p.add_argument("--algo", default="cem", choices=("cem", "ppo"), help="cem (numpy, default) or ppo (Stable-Baselines3)")
    p.add_argument("--steps", type=int, default=300_000, help="env steps budget (default 300000)")
    p.add_argument("--out", default="out/train", help="output folder (policy, learning_curve.png, train_log.json)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--env", default="GripperTwin/Grasp-v0", choices=("GripperTwin/Grasp-v0", "GripperTwin/GraspSwitch-v0"))
    p.add_argument("--no-randomize", action="store_true", help="train on the nominal object only")
    p.add_argument("--workers", type=int, default=None, help="CEM: scoring processes (default min(cores, 2))")
    p.add_argument("--population", type=int, default=24, help="CEM population (default 24)")
    p.add_argument("--episodes", type=int, default=12, help="CEM episodes per candidate (default 12)")
    p.add_argument("--episodes-growth", type=float, default=1.0,
                   help="CEM: episodes per candidate grow to this multiple of --episodes over 20 iterations (default 1)")
    p.add_argument("--max-wall-s", type=float, default=None, help="CEM: stop after this wall time")
    p.add_argument("--grip-reward", type=float, default=0.0,
                   help="PPO: shaping weight for gripping before the lift (env option grip_reward; default 0)")
    p.add_argument("--log-std-init", type=float, default=0.0,
                   help="PPO: initial log standard deviation of the action noise (default 0: σ = 1)")


def run_train(args) -> int:
    from pathlib import Path

    from ..env.train import train_cem, train_ppo
    from ..errors import check_range

    check_range("--steps", args.steps, 1, 1e10)
    if args.algo == "ppo":
        check_range("--grip-reward", args.grip_reward, 0.0, 100.0)
        check_range("--log-std-init", args.log_std_init, -5.0, 2.0)
        logd = train_ppo(args.steps, args.out, args.seed, args.env, randomize=not args.no_randomize,
                         log_std_init=args.log_std_init,
                         env_kwargs={"grip_reward": args.grip_reward} if args.grip_reward else None)
    else:
        check_range("--population", args.population, 4, 10_000)
        check_range("--episodes", args.episodes, 1, 1000)
        check_range("--episodes-growth", args.episodes_growth, 1.0, 100.0)
        logd = train_cem(args.steps, args.out, args.seed, args.env, randomize=not args.no_randomize,
                         population=args.population, elite=max(2, args.population // 5), episodes=args.episodes,
                         episodes_growth=args.episodes_growth, workers=args.workers, max_wall_s=args.max_wall_s)
    f = "policy.zip" if args.algo == "ppo" else "policy.npz"
    print(f"gripper-twin train: {args.algo} on {args.env}, {logd['env_steps']} env steps in {logd['wall_s']:.1f} s "
          f"({logd['env_steps'] / max(logd['wall_s'], 1e-9):.0f} steps/s)")
    if logd["history"] and "policy_mean_return" in logd["history"][-1]:
        h = logd["history"][-1]
        print(f"  last iteration: policy return {h['policy_mean_return']:.2f}, elite {h['elite_mean_return']:.2f}")
    print(f"  wrote {Path(args.out) / f}, {Path(args.out) / 'learning_curve.png'}, {Path(args.out) / 'train_log.json'}")
    print(f"  evaluate on held-out seeds: gripper-twin evaluate --policy {Path(args.out) / f} --env {args.env}")
    return 0


# ---------------------------------------------------------------------------------------------- env
def add_env_args(p) -> None:
    sub = p.add_subparsers(dest="env_command", required=True)
    b = sub.add_parser("bench", help="env steps/s (single, make_vec sync/async with 2 and 8 envs) and env overhead over mj_step")
    b.add_argument("--steps", type=int, default=3000, help="single-env steps (default 3000)")
    b.add_argument("--vec-steps", type=int, default=400, help="vector steps per configuration (default 400)")
    b.add_argument("--envs", default="2,8", help="sub-env counts (default 2,8)")
    b.add_argument("--modes", default="sync,async", help="vectorization modes (default sync,async)")
    add_json_arg(b, help=None)
    c = sub.add_parser("check", help="gymnasium's check_env on GripperTwin/Grasp-v0 and GraspSwitch-v0")
    c.add_argument("--render", action="store_true", help="also check the rgb_array render mode (needs EGL/OSMesa)")
    r = sub.add_parser("render", help="render one scripted episode (rgb_array) to a PNG strip")
    r.add_argument("--out", default="out/env_episode.png")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--frames", type=int, default=6)


def run_env(args) -> int:
    from ..errors import ParameterError, check_range

    if args.env_command == "bench":
        check_range("--steps", args.steps, 10, 1e8)
        check_range("--vec-steps", args.vec_steps, 10, 1e8)
        try:
            envs = tuple(int(v) for v in args.envs.split(","))
        except ValueError:
            raise ParameterError(f"--envs {args.envs!r}: expected comma-separated integers") from None
        modes = tuple(m.strip() for m in args.modes.split(","))
        bad = set(modes) - {"sync", "async"}
        if bad:
            raise ParameterError(f"--modes: unknown {sorted(bad)}; allowed: sync, async")
        from ..env.bench import run_bench

        res = run_bench(args.steps, args.vec_steps, envs, modes)
        if args.json:
            write_json(args.json, res)
        return 0
    if args.env_command == "check":
        import warnings

        import gymnasium as gym
        from gymnasium.utils.env_checker import check_env

        from ..env import ENV_IDS, register_envs

        register_envs()
        for env_id in ENV_IDS:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                env = gym.make(env_id, render_mode="rgb_array" if args.render else None)
                check_env(env.unwrapped, skip_render_check=not args.render)
                env.close()
            print(f"{env_id}: check_env passed, {len(caught)} warning(s)")
            for w in caught:
                print(f"  warning: {w.message}")
        return 0
    from ..env.bench import render_episode

    return render_episode(args.out, args.seed, args.frames)
