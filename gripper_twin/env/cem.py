"""Cross-entropy method (numpy only) for the :class:`~.policies.TanhPolicy` of the grasp envs.

:func:`train_cem` keeps a diagonal Gaussian over the policy's parameters; each iteration samples
``population`` parameter vectors, scores each by its mean return over ``episodes`` episodes (the same seeds for
all candidates of an iteration, fresh seeds every iteration, drawn from [0, :data:`~.policies.TRAIN_SEEDS`);
evaluation seeds start there and are held out) and refits the Gaussian to the ``elite`` best. Candidates are
scored in ``workers`` processes (:class:`ScoringPool`).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .policies import TRAIN_SEEDS, TanhPolicy
from .training_output import plot_curve, write_train_log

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


class ScoringPool:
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
    pool = ScoringPool(workers, env_id, env_kwargs)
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
        write_train_log(out, logd)
        plot_curve(hist, out / "learning_curve.png", f"CEM on {env_id} (randomise={randomize})")
    logd["policy"] = pol
    return logd
