"""Stable-Baselines3 PPO on the grasp envs (optional: needs ``stable-baselines3`` and ``torch``, imported only
when called; on the project's machines ``pip install torch==2.13.0 stable-baselines3`` takes the local CPU build
of torch)."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .policies import SB3Policy
from .training_output import plot_curve, write_train_log

def sb3_classes():
    """(PPO, BaseCallback) from Stable-Baselines3, or a ParameterError that says how to install it."""
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
    except ImportError as e:
        raise ParameterError(f"--algo ppo needs Stable-Baselines3 and torch ({e}); install them with "
                             "'pip install torch==2.13.0 stable-baselines3' (the local CPU build of torch; not a "
                             "plain 'pip install torch'), or use --algo cem (numpy only)") from None
    return PPO, BaseCallback


def train_ppo(steps: int = 200_000, out=None, seed: int = 0, env_id: str = "GripperTwin/Grasp-v0",
              randomize: bool = True, n_envs: int = 2, progress: bool = True, log=print,
              log_std_init: float = 0.0, env_kwargs: dict | None = None) -> dict:
    """Stable-Baselines3 PPO on ``n_envs`` sync sub-envs; episode returns logged for the learning curve.

    ``log_std_init``: initial log standard deviation of the Gaussian policy (SB3's default 0: σ = 1, i.e.
    random fields over the whole range, which crush nearly every object).

    Measured (README): 300 k steps at σ₀ = 1 and 400 k at σ₀ = e⁻¹ both end on the policy that never closes
    (every episode a drop, return −30, 0 % success): the drop penalty is smaller than the crush penalty that
    exploration keeps meeting, and a hold is rarely found by chance. The CEM policy's structure avoids that."""
    PPO, BaseCallback = sb3_classes()
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env

    from . import register_envs

    register_envs()
    venv = make_vec_env(lambda: gym.make(env_id, randomize=randomize, **(env_kwargs or {})), n_envs=n_envs, seed=seed)
    hist, t0 = [], time.perf_counter()

    class _Curve(BaseCallback):
        def _on_step(self):
            for info in self.locals.get("infos", []):
                ep = info.get("episode")
                if ep is not None:
                    hist.append({"env_steps": int(self.num_timesteps), "wall_s": time.perf_counter() - t0,
                                 "episode_return": float(ep["r"]), "is_success": bool(info.get("is_success", False))})
            return True

    model = PPO("MlpPolicy", venv, seed=seed, verbose=0, device="cpu", n_steps=512,
                batch_size=128, learning_rate=3e-4, gamma=0.99, policy_kwargs={"log_std_init": float(log_std_init)})
    model.learn(total_timesteps=int(steps), callback=_Curve(), progress_bar=False)
    wall = time.perf_counter() - t0
    logd = {"algo": "ppo", "env_id": env_id, "randomize": randomize, "seed": seed, "env_steps": int(model.num_timesteps),
            "wall_s": wall, "n_envs": n_envs, "log_std_init": float(log_std_init), "env_kwargs": dict(env_kwargs or {}),
            "history": hist}
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        model.save(str(out / "policy.zip"))
        write_train_log(out, logd)
        curve = _smooth_episodes(hist)
        plot_curve(curve, out / "learning_curve.png", f"PPO on {env_id} (randomise={randomize})")
    venv.close()
    logd["policy"] = SB3Policy(model)
    return logd


def _smooth_episodes(hist, window: int = 50) -> list:
    r = np.array([h["episode_return"] for h in hist])
    out = []
    for i in range(0, len(hist), max(1, window // 5)):
        lo = max(0, i - window + 1)
        out.append({"env_steps": hist[i]["env_steps"], "policy_mean_return": float(r[lo:i + 1].mean())})
    return out
