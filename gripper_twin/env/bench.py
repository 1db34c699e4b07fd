"""``gripper-twin env bench|check|render``: throughput of the grasp env, the API check, a rendered episode.

Throughput is measured with a stateless force-regulating controller (:func:`regulator`: closes to half the
force limit, opens in the release phase), so that episodes run their full length with contact, lifting and
release, as in training; randomisation is on. Numbers:

* env steps/s of one env (``gym.make``, with its default wrappers) and of ``gym.make_vec`` with 2 and 8
  sub-envs, ``vectorization_mode="sync"`` and ``"async"`` (total sub-env steps per wall second; autoresets
  included, construction excluded);
* the env's overhead over the physics: wall time of ``env.step`` ÷ the ``mj_step`` time it contains
  (:attr:`GraspEnv.mj_time_s`, timed around every ``mj_step`` call) − 1, and how much of it the surrogate
  coupling's model updates take (:attr:`SurrogateCoupling.update_time_s`; part of the simulation, not of
  the env's bookkeeping).
"""
from __future__ import annotations

import os
import platform
import time

import numpy as np

ENV_ID = "GripperTwin/Grasp-v0"


def regulator(obs: np.ndarray, t_release: float = 1.5 / 1.8, fraction: float = 0.5) -> np.ndarray:
    """Stateless batch controller: field += 0.1·tanh(4·(fraction·limit − F)/limit) per step; −0.3 from t_release."""
    obs = np.atleast_2d(obs)
    F = obs[:, 4:6].max(axis=1)
    lim = obs[:, 15]
    u = np.clip(obs[:, 12] + 0.1 * np.tanh(4.0 * (fraction * lim - F) / lim), -1.0, 1.0)
    u = np.where(obs[:, 14] >= t_release - 1e-6, -0.3, u)
    return u[:, None].astype(np.float32)


def bench_single(steps: int = 3000, seed: int = 0) -> dict:
    import gymnasium as gym

    from . import register_envs

    register_envs()
    env = gym.make(ENV_ID, randomize=True)
    raw = env.unwrapped
    obs, _ = env.reset(seed=seed)
    t_rel = raw.schedule.edges[3] / raw.schedule.duration
    mj0, cp0 = raw.mj_time_s, raw.sim.coupling.update_time_s
    step_s, episodes = 0.0, 0
    t_all = time.perf_counter()
    for _ in range(steps):
        a = regulator(obs, t_rel)[0]
        t0 = time.perf_counter()
        obs, r, term, trunc, info = env.step(a)
        step_s += time.perf_counter() - t0
        if term or trunc:
            episodes += 1
            obs, _ = env.reset()
    wall = time.perf_counter() - t_all
    mj = raw.mj_time_s - mj0
    cp = raw.sim.coupling.update_time_s - cp0
    env.close()
    return {"steps": steps, "episodes": episodes, "wall_s": wall, "steps_per_s": steps / wall,
            "step_only_steps_per_s": steps / step_s, "step_ms": 1e3 * step_s / steps,
            "mj_step_ms": 1e3 * mj / steps, "overhead": step_s / mj - 1.0,
            "coupling_update_ms": 1e3 * cp / steps, "overhead_without_coupling": (step_s - cp) / mj - 1.0,
            "physics_steps_per_env_step": raw.frame_skip}


def bench_vector(num_envs: int, mode: str, steps: int = 600, seed: int = 0) -> dict:
    """``steps`` vector steps of ``gym.make_vec`` (num_envs sub-envs); throughput in sub-env steps/s."""
    import gymnasium as gym

    from . import register_envs

    register_envs()
    t0 = time.perf_counter()
    venv = gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode=mode, randomize=True)
    build = time.perf_counter() - t0
    obs, _ = venv.reset(seed=seed)
    mj0 = float(np.sum(venv.get_attr("mj_time_s")))
    t0 = time.perf_counter()
    for _ in range(steps):
        obs, r, term, trunc, info = venv.step(regulator(obs))
    wall = time.perf_counter() - t0
    mj = float(np.sum(venv.get_attr("mj_time_s"))) - mj0
    venv.close()
    n = steps * num_envs
    return {"num_envs": num_envs, "mode": mode, "vector_steps": steps, "env_steps": n, "wall_s": wall,
            "steps_per_s": n / wall, "build_s": build, "mj_step_s_total": mj,
            "wall_over_mj_per_core": wall * min(num_envs, os.cpu_count() or 1) / mj if mj > 0 else float("nan")}


def raw_mj_step_rate(steps: int = 5000, seed: int = 0) -> float:
    """mj_step calls/s of the env's model in a gripped state (no env, no Python per step)."""
    import gymnasium as gym
    import mujoco

    from . import register_envs

    register_envs()
    env = gym.make(ENV_ID)
    raw = env.unwrapped
    obs, _ = env.reset(seed=seed)
    for _ in range(20):
        obs, *_ = env.step(regulator(obs)[0])
    t0 = time.perf_counter()
    mujoco.mj_step(raw.model, raw.data, nstep=steps)
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def run_bench(steps: int = 3000, vec_steps: int = 400, envs=(2, 8), modes=("sync", "async"), log=print) -> dict:
    out = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()}}
    import mujoco

    out["machine"]["mujoco"] = mujoco.__version__
    out["raw_mj_steps_per_s"] = raw_mj_step_rate()
    log(f"raw mj_step (gripped, nstep loop): {out['raw_mj_steps_per_s']:.0f} physics steps/s "
        f"= {out['raw_mj_steps_per_s'] / 20:.0f} env-step equivalents/s")
    s = out["single"] = bench_single(steps)
    log(f"single env: {s['steps_per_s']:.0f} steps/s ({s['episodes']} episodes; env.step alone "
        f"{s['step_only_steps_per_s']:.0f}/s); step {s['step_ms']:.3f} ms = mj_step {s['mj_step_ms']:.3f} ms "
        f"+ {100 * s['overhead']:.1f} % (of which coupling updates {s['coupling_update_ms'] * 1e3:.0f} us; "
        f"without them {100 * s['overhead_without_coupling']:.1f} %)")
    out["vector"] = []
    for mode in modes:
        for n in envs:
            v = bench_vector(n, mode, vec_steps)
            out["vector"].append(v)
            log(f"make_vec {mode:<5} {n} envs: {v['steps_per_s']:.0f} env steps/s "
                f"(built in {v['build_s']:.1f} s)")
    return out


def render_episode(out, seed: int = 0, frames: int = 6) -> int:
    """Render one scripted episode of GripperTwin/Grasp-v0 (rgb_array) to a PNG strip of ``frames`` images at
    ``out``; returns 0."""
    import gymnasium as gym

    from ..sim.render import panel
    from . import register_envs
    from .baselines import ScriptedController

    register_envs()
    env = gym.make(ENV_ID, render_mode="rgb_array", randomize=True)
    pol = ScriptedController()
    obs, info = env.reset(seed=seed)
    pol.reset(env)
    n = env.unwrapped.n_steps
    keep = set(np.linspace(0, n - 1, frames).round().astype(int).tolist())
    imgs, labels, k = [], [], 0
    while True:
        obs, r, term, trunc, info = env.step(pol(obs))
        if k in keep or term or trunc:
            imgs.append(env.render())
            labels.append(f"t = {(k + 1) * env.unwrapped.dt:.2f} s, {info['phase']}, F = {obs[4]:.2f} N")
        k += 1
        if term or trunc:
            break
    env.close()
    p = panel(imgs, labels, out, title=f"GripperTwin/Grasp-v0, scripted controller, seed {seed}: "
                                       + ("success" if info.get("is_success") else "failure"))
    print(f"wrote {p}")
    return 0
