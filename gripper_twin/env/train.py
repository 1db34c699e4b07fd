"""Training on the grasp envs: a dependency-free cross-entropy method (numpy, :mod:`.cem`) and Stable-Baselines3
PPO (optional, :mod:`.ppo`), with the policies in :mod:`.policies` and the log and learning curve in
:mod:`.training_output`; their public names are re-exported here.

* **CEM** (:func:`train_cem`): a diagonal Gaussian over the 23 parameters of :class:`TanhPolicy` (a grip map
  and a release map of 7 normalised observation entries plus the force ratio and a contact flag, biases per
  schedule phase, then tanh), refitted to the elite of each iteration's population.
* **PPO** (:func:`train_ppo`): Stable-Baselines3 (needs ``stable-baselines3`` and ``torch``).

Both write ``policy.npz`` / ``policy.zip``, ``learning_curve.png`` and ``train_log.json`` to ``--out``;
``gripper-twin evaluate --policy FILE`` reads either (:func:`load_trained`).
"""
from __future__ import annotations

from pathlib import Path

from .cem import ScoringPool, train_cem  # noqa: F401
from .policies import FEATURES, OBS_OFFSET, OBS_SCALE, TRAIN_SEEDS, SB3Policy, TanhPolicy, load_trained  # noqa: F401
from .ppo import train_ppo  # noqa: F401
from .training_output import plot_curve, write_train_log  # noqa: F401


# ---------------------------------------------------------------------------------------------- CLI
def _train_args(p):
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


def cmd_train(args):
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


cmd_train.add_args = _train_args
