"""``gripper-twin evaluate``, ``gripper-twin train`` and ``gripper-twin env bench|check|render``."""
from ..cli import register
from .baselines import cmd_evaluate
from .bench import cmd_env
from .train import cmd_train

register("evaluate", "grasp env: success rate, mean return, max force of a policy (scripted | random | trained | FILE)")(cmd_evaluate)
register("train", "grasp env: train a policy (CEM, numpy only; or PPO with Stable-Baselines3)")(cmd_train)
register("env", "grasp env: throughput bench, gymnasium check_env, render an episode")(cmd_env)
