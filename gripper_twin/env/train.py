"""Training on the grasp envs: a dependency-free cross-entropy method (numpy) and Stable-Baselines3 PPO (optional).

* **CEM** (:func:`train_cem`): a diagonal Gaussian over the 19 parameters of :class:`TanhPolicy` (a linear
  map of 7 normalised observation entries, one for gripping and one for releasing, biases per schedule phase,
  then tanh); each iteration samples ``population`` parameter vectors,
  scores each by its mean return over ``episodes`` episodes (the same seeds for all candidates of an iteration,
  fresh seeds every iteration, drawn from [0, 10⁶); evaluation seeds start at 10⁶ by default and are held
  out), and refits the Gaussian to the ``elite`` best. Candidates are scored in ``workers`` processes.
* **PPO** (:func:`train_ppo`): Stable-Baselines3 (needs ``stable-baselines3`` and ``torch``; on the project's
  machines ``pip install torch==2.13.0 stable-baselines3`` takes the local CPU build of torch).

Both write ``policy.npz`` / ``policy.zip``, ``learning_curve.png`` and ``train_log.json`` to ``--out``;
``gripper-twin evaluate --policy FILE`` reads either (:func:`load_trained`).
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..io import save_figure

# fixed observation normalisation (offset, scale) per entry, from the documented physical ranges
OBS_OFFSET = np.array([-0.012, -0.04, 0.012, -0.04, 0.5, 0.5, 0, 0, 0.01, 0, 0, 0, 0, 0.015, 0.5, 1.25])
OBS_SCALE = np.array([0.003, 0.003, 0.003, 0.003, 0.5, 0.5, 0.002, 0.002, 0.01, 0.05, 0.05, 0.05, 0.5, 0.015, 0.3, 0.5])
FEATURES = (4, 5, 8, 11, 12, 13, 15)   # normal forces A, B; object z, v_z; field; base height; force limit
TRAIN_SEEDS = 1_000_000     # training episodes use seeds in [0, TRAIN_SEEDS); held-out evaluation starts here


class TanhPolicy:
    """a = clip(u + δ_max·tanh(W[g(p)]·x + b[p]), −1, 1): a linear map of the observation per phase group, then tanh.

    x: the normalised observation entries ``features`` (default :data:`FEATURES`: the two normal forces, object
    height and vertical velocity, field, base height, force limit), ``(obs − OBS_OFFSET) / OBS_SCALE``; u: the
    observation's field entry (obs[12]), so the policy sets the *change* of the field command per step (holding a
    force is the zero output); p: the schedule phase (wait, lift, hold, lower, release), read from the
    observation's time entry (obs[14]) with the phase edges of the env's schedule (taken at :meth:`reset`, saved
    with the policy); g(p): its group, ``groups`` = (0, 0, 0, 0, 1) by default: one "grip" map for wait, lift,
    hold and lower (a force regulator) and one "release" map, with a bias per phase: 2 × 7 + 5 = 19 parameters.
    A single map for all phases would have to open the fingers at release against its own force-regulation term
    (which pushes the field up as the force drops); one map per phase (5 × 8 = 40 parameters) learns worse with
    CEM in the same budget. ``discrete`` envs: tanh(·) is mapped to 0 (off) / 1 (on) / 2 (reversed) by the
    thresholds ±1/3 and the field entry is ignored.
    """

    N_PHASE = 5

    def __init__(self, features=None, delta_max: float = 0.1, params=None, discrete: bool = False,
                 edges=(0.4 / 1.8, 0.7 / 1.8, 1.2 / 1.8, 1.5 / 1.8), groups=(0, 0, 0, 0, 1)):
        self.features = np.array(FEATURES if features is None else features, dtype=np.int64)
        self.n_obs, self.delta_max, self.discrete = int(self.features.size), float(delta_max), bool(discrete)
        self.edges = np.asarray(edges, dtype=float)
        self.groups = np.array(groups, dtype=np.int64)
        if self.groups.shape != (self.N_PHASE,) or self.groups.min() < 0:
            raise ParameterError(f"groups must give a group index for each of the {self.N_PHASE} phases")
        self.n_groups = int(self.groups.max()) + 1
        self._off, self._scale = OBS_OFFSET[self.features], OBS_SCALE[self.features]
        self.n_x = self.n_obs + 2
        self.params = np.zeros(self.n_params) if params is None else np.asarray(params, dtype=float).ravel().copy()
        if self.params.shape != (self.n_params,):
            raise ParameterError(f"TanhPolicy needs {self.n_params} parameters, got {self.params.shape}")
        k = self.n_groups * self.n_x
        self.W = self.params[:k].reshape(self.n_groups, self.n_x)
        self.b = self.params[k:]

    @property
    def n_params(self) -> int:
        return self.n_groups * self.n_x + self.N_PHASE

    def reset(self, env=None, seed=None):
        if env is not None:
            sch = env.unwrapped.schedule
            self.edges = np.array(sch.edges[:4]) / sch.duration

    def phase(self, obs) -> int:
        return int(np.searchsorted(self.edges, float(obs[14]) - 1e-9, side="right"))

    def inputs(self, o: np.ndarray) -> np.ndarray:
        """x: the normalised feature entries, then the force ratio max(F_A, F_B)/limit and a contact flag."""
        F = max(o[4], o[5])
        ratio = F / max(o[15], 1e-6)
        return np.concatenate([(o[self.features] - self._off) / self._scale, [(ratio - 0.5) / 0.3, float(F > 0.02)]])

    def __call__(self, obs):
        o = np.asarray(obs, dtype=float)
        p = self.phase(o)
        y = np.tanh(self.W[self.groups[p]] @ self.inputs(o) + self.b[p])
        if self.discrete:
            return int(0 if abs(y) < 1 / 3 else (1 if y > 0 else 2))
        return np.array([np.clip(o[12] + self.delta_max * y, -1.0, 1.0)], dtype=np.float32)

    def save(self, path, meta=None) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, params=self.params, features=self.features, delta_max=self.delta_max, discrete=self.discrete,
                 edges=self.edges, groups=self.groups, meta=json.dumps(meta or {}))
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path) -> "TanhPolicy":
        try:
            z = np.load(path, allow_pickle=False)
            return cls(z["features"], float(z["delta_max"]), z["params"], bool(z["discrete"]), z["edges"], z["groups"])
        except (OSError, KeyError, ValueError) as e:
            raise ParameterError(f"{str(path)!r} is not a policy written by 'gripper-twin train --algo cem': {e}") from None


class SB3Policy:
    """A Stable-Baselines3 model as a policy (deterministic actions)."""

    def __init__(self, model):
        self.model = model

    def reset(self, env=None, seed=None):
        pass

    def __call__(self, obs):
        a, _ = self.model.predict(obs, deterministic=True)
        return a


def load_trained(path):
    path = Path(path)
    if path.suffix == ".npz":
        return TanhPolicy.load(path)
    if path.suffix == ".zip":
        PPO = _sb3()[0]
        return SB3Policy(PPO.load(str(path), device="cpu"))
    raise ParameterError(f"policy file {str(path)!r}: expected .npz (CEM) or .zip (Stable-Baselines3)")


# ---------------------------------------------------------------------------------------------- CEM
_WORKER: dict = {}


def _worker_init(env_id, env_kwargs):
    import gymnasium as gym

    from . import register_envs

    register_envs()
    _WORKER["env"] = gym.make(env_id, **env_kwargs)


def _score(args):
    """Mean return (and success count, steps) of one parameter vector over the given seeds."""
    from .baselines import run_episode

    params, spec, seeds = args
    pol = TanhPolicy(params=params, **spec)
    total, ok, steps = 0.0, 0, 0
    for s in seeds:
        ret, success, _, _, n = run_episode(_WORKER["env"], pol, seed=int(s))
        total += ret
        ok += success
        steps += n
    return total / len(seeds), ok, steps


class _Pool:
    """Scores candidates in ``workers`` processes (or in this process for workers = 1)."""

    def __init__(self, workers, env_id, env_kwargs):
        self.workers = int(workers)
        if self.workers > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            ctx = mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
            self.ex = ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_worker_init,
                                          initargs=(env_id, env_kwargs))
        else:
            _worker_init(env_id, env_kwargs)
            self.ex = None

    def map(self, tasks):
        if self.ex is None:
            return [_score(t) for t in tasks]
        return list(self.ex.map(_score, tasks, chunksize=max(1, len(tasks) // (4 * self.workers))))

    def close(self):
        if self.ex is not None:
            self.ex.shutdown()


def train_cem(steps: int = 200_000, out=None, seed: int = 0, env_id: str = "GripperTwin/Grasp-v0",
              randomize: bool = True, population: int = 24, elite: int = 5, episodes: int = 12,
              sigma0: float = 0.5, extra_noise: float = 0.1, noise_iterations: int = 20, sigma_min: float = 0.02,
              reseed_every: int = 1, delta_max: float = 0.1, smoothing: float = 0.0, groups=(0, 0, 0, 0, 1),
              episodes_growth: float = 1.0, growth_iterations: int = 20, workers: int | None = None,
              max_wall_s: float | None = None, progress: bool = True) -> dict:
    """Cross-entropy method until ``steps`` env steps (or ``max_wall_s``) are used; returns the training log.

    The refitted standard deviation gets extra noise ``extra_noise``·(1 − k/``noise_iterations``) at iteration k
    (Szita & Lőrincz 2006), against the premature collapse of plain CEM. The episodes per candidate grow
    linearly from ``episodes`` to ``episodes_growth``·``episodes`` over ``growth_iterations`` iterations: late
    in training candidates differ by a few per cent of success, which 16 episodes cannot resolve (the return's
    spread over objects is ≈ 28). Every iteration also scores the
    Gaussian's mean on the iteration's seeds (the history's ``policy_*`` entries); the last mean is saved as
    ``policy.npz``."""
    if elite < 2 or elite > population:
        raise ParameterError(f"elite = {elite} must be in [2, population = {population}]")
    discrete = env_id.endswith("GraspSwitch-v0")
    spec = {"discrete": discrete, "delta_max": delta_max, "groups": groups}
    rng = np.random.default_rng(seed)
    mean = np.zeros(TanhPolicy(**spec).n_params)
    std = np.full_like(mean, sigma0)
    workers = workers or min(os.cpu_count() or 1, 2)
    env_kwargs = {"randomize": randomize}
    pool = _Pool(workers, env_id, env_kwargs)
    hist, used, t0, it = [], 0, time.perf_counter(), 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=int(steps), desc="cem", unit="step", leave=False)
    seeds = np.zeros(0, dtype=np.int64)
    try:
        while used < steps and (max_wall_s is None or time.perf_counter() - t0 < max_wall_s):
            n_ep = int(round(episodes * (1 + (episodes_growth - 1) * min(1.0, it / max(growth_iterations, 1)))))
            if it == 0 or (reseed_every and it % reseed_every == 0) or n_ep != len(seeds):
                seeds = rng.integers(0, TRAIN_SEEDS, size=n_ep)
            cand = mean + std * rng.standard_normal((population, mean.size))
            res = pool.map([(c, spec, seeds) for c in cand] + [(mean, spec, seeds)])
            scores = np.array([r[0] for r in res[:-1]])
            mean_score, mean_ok = res[-1][0], res[-1][1]
            n = sum(r[2] for r in res)
            used += n
            top = cand[np.argsort(scores)[-elite:]]
            a = smoothing
            mean = a * mean + (1 - a) * top.mean(axis=0)
            var = a * std ** 2 + (1 - a) * top.var(axis=0)
            std = np.maximum(np.sqrt(var) + extra_noise * max(0.0, 1.0 - it / noise_iterations), sigma_min)
            it += 1
            hist.append({"iteration": it, "env_steps": used, "wall_s": time.perf_counter() - t0,
                         "population_mean_return": float(scores.mean()), "elite_mean_return": float(np.sort(scores)[-elite:].mean()),
                         "best_return": float(scores.max()), "policy_mean_return": float(mean_score),
                         "policy_success_rate": mean_ok / len(seeds), "episodes": len(seeds),
                         "sigma_mean": float(std.mean())})
            if bar is not None:
                bar.update(n)
                bar.set_postfix(ret=f"{mean_score:.1f}", elite=f"{hist[-1]['elite_mean_return']:.1f}")
    finally:
        pool.close()
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    logd = {"algo": "cem", "env_id": env_id, "randomize": randomize, "seed": seed, "env_steps": used, "wall_s": wall,
            "iterations": it, "population": population, "elite": elite, "episodes_per_candidate": episodes,
            "n_params": int(mean.size), "workers": workers, "history": hist}
    pol = TanhPolicy(params=mean, **spec)
    if out is not None:
        out = Path(out)
        pol.save(out / "policy.npz", meta={k: v for k, v in logd.items() if k != "history"})
        _write_log(out, logd)
        plot_curve(hist, out / "learning_curve.png", f"CEM on {env_id} (randomise={randomize})")
    logd["policy"] = pol
    return logd


# ---------------------------------------------------------------------------------------------- PPO
def _sb3():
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
    PPO, BaseCallback = _sb3()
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
        _write_log(out, logd)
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


# ---------------------------------------------------------------------------------------------- output
def _write_log(out: Path, logd: dict) -> None:
    from ..io import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "train_log.json", json.dumps({k: v for k, v in logd.items() if k != "policy"}, indent=2))


def plot_curve(hist, path, title: str, reference: dict | None = None) -> Path:
    """Return vs env steps (the policy's mean, and the CEM elite/population means when present)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    x = [h["env_steps"] for h in hist]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for key, label in (("policy_mean_return", "policy (mean)"), ("elite_mean_return", "elite mean"),
                       ("population_mean_return", "population mean")):
        if hist and key in hist[0]:
            ax.plot(x, [h[key] for h in hist], label=label)
    for name, value in (reference or {}).items():
        ax.axhline(value, ls="--", lw=0.8, color="gray")
        ax.text(x[0] if x else 0, value, f" {name}", va="bottom", fontsize=8, color="gray")
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


# ---------------------------------------------------------------------------------------------- CLI
