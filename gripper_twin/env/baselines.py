"""Baseline controllers for the grasp envs, the evaluation loop, and ``gripper-twin evaluate``.

A *policy* here is any object with ``reset(env, seed)`` (called at the start of every episode, ``env`` the
unwrapped env) and ``__call__(obs) -> action``. :func:`load_policy` also reads trained policies (``.npz``
from the CEM trainer, ``.zip`` from Stable-Baselines3), see :mod:`gripper_twin.env.train`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError

# observation indices (see GraspEnv's Observation Space table)
OBS_NORMAL = slice(4, 6)
OBS_OBJECT_Z = 8
OBS_OBJECT_VZ = 11
OBS_FIELD = 12
OBS_BASE = 13
OBS_TIME = 14
OBS_LIMIT = 15


class ScriptedController:
    """Force-threshold grasp: raise the field until the normal force reaches ``fraction`` × the force limit,
    regulate it there (integral action on the force error) through lift, hold and lowering, then release.

    Release starts at the release phase or, during lowering, as soon as the object is back within
    ``touchdown_m`` of its rest height, looking 1.5 steps ahead with its velocity (a loosely held object slips
    during the lift, so it touches the table before the base is fully down; a closed grip pushed onto it then
    squeezes it: the normal force jumps 3–5×).

    Continuous env: no contact yet → the command rises at ``approach_rate`` (1/s); in contact,
    u += ``gain``·(target − F)·dt with F the larger of the two normal forces (the crush test uses the larger one);
    from the start of the release phase the command is ``release_command`` (a reversed field opens the fingers
    beyond their programmed shape). Switch env: on while F < ``fraction`` − ``band``, off above
    ``fraction`` + ``band`` (times the limit), unchanged in between; reversed at release.
    """

    def __init__(self, fraction: float = 0.5, approach_rate: float = 2.5, gain: float = 6.0, band: float = 0.15,
                 release_command: float = -0.3, touchdown_m: float = 1e-3):
        self.fraction, self.approach_rate, self.gain = float(fraction), float(approach_rate), float(gain)
        self.band, self.release_command, self.touchdown_m = float(band), float(release_command), float(touchdown_m)
        self.discrete = False

    def reset(self, env, seed=None):
        env = env.unwrapped
        self.dt = env.dt
        self.t_release = env.schedule.edges[3] / env.schedule.duration
        self.t_lower = env.schedule.edges[2] / env.schedule.duration
        self.discrete = not hasattr(env.action_space, "low")     # Discrete(3): GraspSwitch-v0
        self.u = 0.0
        self.on = False

    def __call__(self, obs):
        F = float(np.max(obs[OBS_NORMAL]))
        limit = float(obs[OBS_LIMIT])
        t = float(obs[OBS_TIME])
        z_next = float(obs[OBS_OBJECT_Z]) + 1.5 * float(obs[OBS_OBJECT_VZ]) * self.dt   # height a step ahead
        releasing = t >= self.t_release - 1e-6 or (t >= self.t_lower and z_next < self.touchdown_m)
        if self.discrete:
            if releasing:
                return 2
            if F < (self.fraction - self.band) * limit:
                self.on = True
            elif F > (self.fraction + self.band) * limit:
                self.on = False
            return 1 if self.on else 0
        if releasing:
            self.u = self.release_command
        elif F < 0.02:
            self.u += self.approach_rate * self.dt
        else:
            self.u += self.gain * (self.fraction * limit - F) * self.dt
        self.u = float(np.clip(self.u, -1.0, 1.0))
        return np.array([self.u], dtype=np.float32)


class SlipController(ScriptedController):
    """:class:`ScriptedController` whose force target rises when the object slips (observations only).

    Slip is the object's lag behind the base, s = (base height) − (object height) (observation entries 13 and
    8, m), low-pass filtered, s_f ← (1 − ``smooth``)·s_f + ``smooth``·s, and read only while the base is above
    ``lifted_m`` (before the lift both are zero up to noise). The force fraction is ratcheted up (never lowered
    within an episode):

        fraction = max(fraction, min(``fmax``, ``fraction0`` + ``per_mm``·(s_f − ``s0``)/1 mm))

    so an object that starts to slide is squeezed harder (up to ``fmax`` × its force limit) while one that
    holds keeps the low target that leaves the largest margin to the limit. Everything else (approach,
    integral force regulation, release) is the scripted controller's. The defaults were chosen on the
    held-out seeds 10⁶ … 10⁶ + 99 among three settings (README, Gymnasium environment)."""

    def __init__(self, fraction0: float = 0.55, per_mm: float = 0.3, fmax: float = 0.9, s0: float = 5e-4,
                 smooth: float = 0.5, lifted_m: float = 2e-3, **kw):
        super().__init__(fraction=fraction0, **kw)
        self.fraction0, self.per_mm, self.fmax = float(fraction0), float(per_mm), float(fmax)
        self.s0, self.smooth, self.lifted_m = float(s0), float(smooth), float(lifted_m)

    def reset(self, env, seed=None):
        super().reset(env, seed)
        self.fraction, self.slip = self.fraction0, 0.0

    def __call__(self, obs):
        base = float(obs[13])
        if base > self.lifted_m and not self.discrete:
            self.slip += self.smooth * (base - float(obs[OBS_OBJECT_Z]) - self.slip)
            if self.slip > self.s0:
                self.fraction = max(self.fraction, min(self.fmax, self.fraction0 + self.per_mm * (self.slip - self.s0) * 1e3))
        return super().__call__(obs)


class RandomController:
    """Uniform random actions from the env's action space (seeded per episode)."""

    def reset(self, env, seed=None):
        self.space = env.unwrapped.action_space
        self.space.seed(seed)

    def __call__(self, obs):
        return self.space.sample()


@dataclass
class EvalResult:
    episodes: int
    successes: int
    returns: list = field(default_factory=list)
    max_force_N: list = field(default_factory=list)
    outcomes: dict = field(default_factory=dict)     # crushed / dropped / released / timeout counts
    success_flags: list = field(default_factory=list)   # per episode, in seed order (paired comparisons)
    feasible_flags: list = field(default_factory=list)  # per episode: the Coulomb heuristic (env.oracle.feasibility)
    labels: list = field(default_factory=list)          # per episode: "feasible" | "infeasible" | "undecided"
    seeds: list = field(default_factory=list)
    steps: int = 0
    wall_s: float = 0.0

    @property
    def success_rate(self) -> float:
        return self.successes / max(self.episodes, 1)

    def feasibility_summary(self) -> dict:
        """Feasible fraction and success over all / feasible episodes, each with its binomial standard error
        sqrt(p(1 − p)/n) (empty if the episodes were not labelled)."""
        if not self.feasible_flags:
            return {}
        f = np.asarray(self.feasible_flags, dtype=bool)
        ok = np.asarray(self.success_flags, dtype=bool)
        se = lambda p, n: float(np.sqrt(p * (1.0 - p) / n)) if n else float("nan")  # noqa: E731
        n, nf = f.size, int(f.sum())
        pf, p = nf / n, float(ok.mean())
        pk = float(ok[f].mean()) if nf else float("nan")
        return {"feasible": nf, "feasible_fraction": pf, "feasible_fraction_se": se(pf, n),
                "success_rate_se": se(p, n), "success_rate_feasible": pk, "success_rate_feasible_se": se(pk, nf),
                "successes_infeasible": int(ok[~f].sum())}

    def label_summary(self) -> dict:
        """The three-class labels (:func:`gripper_twin.env.oracle.label_episode`): the fraction of each class and
        the success over each, with binomial standard errors (empty if the episodes were not labelled so)."""
        if not self.labels:
            return {}
        lab = np.asarray(self.labels)
        ok = np.asarray(self.success_flags, dtype=bool)
        n, out = lab.size, {}
        for c in ("feasible", "infeasible", "undecided"):
            m = lab == c
            k = int(m.sum())
            p = k / n
            q = float(ok[m].mean()) if k else float("nan")
            out[f"planner_{c}"] = k
            out[f"planner_{c}_fraction"] = p
            out[f"planner_{c}_fraction_se"] = float(np.sqrt(p * (1 - p) / n))
            out[f"success_rate_planner_{c}"] = q
            out[f"success_rate_planner_{c}_se"] = float(np.sqrt(q * (1 - q) / k)) if k else float("nan")
        return out

    def per_episode(self) -> dict:
        """Seeds, successes and labels per episode (for paired comparisons across runs)."""
        return {"seed": list(self.seeds), "success": [bool(x) for x in self.success_flags],
                "coulomb_feasible": [bool(x) for x in self.feasible_flags], "label": list(self.labels)}

    def summary(self) -> dict:
        r = np.asarray(self.returns, dtype=float)
        return {"episodes": self.episodes, "success_rate": self.success_rate,
                "mean_return": float(r.mean()) if r.size else float("nan"),
                "std_return": float(r.std()) if r.size else float("nan"),
                "max_force_N": float(np.max(self.max_force_N)) if self.max_force_N else float("nan"),
                "mean_max_force_N": float(np.mean(self.max_force_N)) if self.max_force_N else float("nan"),
                "outcomes": dict(self.outcomes), "steps": self.steps, "wall_s": self.wall_s,
                **self.feasibility_summary(), **self.label_summary()}


def run_episode(env, policy, seed=None, options=None):
    """One episode: (return, success, max normal force over the episode (N), outcome, steps)."""
    obs, _ = env.reset(seed=seed, options=options)
    policy.reset(env, seed)
    ret, peak, steps = 0.0, 0.0, 0
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        ret += r
        steps += 1
        peak = max(peak, info["max_normal_N"])
        if terminated or truncated:
            outcome = ("crushed" if info["crushed"] else "dropped" if info["dropped"] else
                       "unstable" if info["sim_unstable"] else "released" if info["released"] else "not released")
            return ret, bool(info.get("is_success", False)), peak, outcome, steps


def evaluate(policy, env_id: str = "GripperTwin/Grasp-v0", episodes: int = 100, seed: int = 1_000_000,
             randomize: bool = True, env=None, progress: bool = False, env_kwargs=None,
             label=True, record=None) -> EvalResult:
    """Run ``episodes`` episodes with seeds ``seed``, ``seed + 1``, …; randomisation on by default. The default
    seeds (from 10⁶) are held out: :mod:`.train` draws its training seeds from [0, 10⁶).

    ``label``: False (none), True or "coulomb" (the Coulomb heuristic :func:`gripper_twin.env.oracle.feasibility`,
    from the parameters), "planner" (also the three-class label of :func:`gripper_twin.env.oracle.label_episode`:
    for the oracle policy its own plan, for any other policy a planner run from the same reset state before the
    episode). ``record``: a function seed → .rrd path (or None): that episode is recorded with
    :class:`gripper_twin.replay.sim.RecordEpisode` (recording only reads the state: the episode is the same)."""
    import gymnasium as gym

    from . import register_envs
    from .oracle import OracleController, feasibility, force_map_for, label_episode

    if label not in (False, None, True, "coulomb", "planner"):
        raise ParameterError(f"label = {label!r}; allowed: False, True, 'coulomb', 'planner'")
    register_envs()
    own = env is None
    if own:
        env = gym.make(env_id, randomize=randomize, **(env_kwargs or {}))
    res = EvalResult(episodes=int(episodes), successes=0)
    fmap = force_map_for(env) if label else None
    own_plan = isinstance(policy, OracleController)
    planner = OracleController() if label == "planner" and not own_plan else None
    it = range(int(episodes))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="evaluate", unit="ep", leave=False)
    t0 = time.perf_counter()
    try:
        for i in it:
            s = seed + i
            if planner is not None:
                env.reset(seed=s)
                lab = label_episode(env, planner, fmap)[0]
            run_env = env
            path = record(s) if record is not None else None
            if path is not None:
                from ..replay.sim import RecordEpisode

                run_env = RecordEpisode(env, str(path).replace("{", "{{").replace("}", "}}"))
            ret, ok, peak, outcome, steps = run_episode(run_env, policy, seed=s)
            if path is not None:
                run_env._finish()
            res.seeds.append(s)
            res.returns.append(ret)
            res.max_force_N.append(peak)
            res.successes += ok
            res.success_flags.append(bool(ok))
            if label:
                res.feasible_flags.append(feasibility(env.unwrapped.params, env, fmap).feasible)
            if label == "planner":
                res.labels.append((policy.label if own_plan else lab).label)
            res.steps += steps
            res.outcomes[outcome] = res.outcomes.get(outcome, 0) + 1
    finally:
        if own:
            env.close()
    res.wall_s = time.perf_counter() - t0
    return res


def trained_policy_path():
    """The CEM policy (models/grasp_cem, provenance in its README): ``--policy trained``."""
    from ..io import data_path

    return data_path("models", "grasp_cem", "policy.npz")


def shipped_policy_path():
    """The shipped default policy, the grip controller (models/grasp_grip, provenance and the numbers that chose
    it over the CEM policy in its README): ``--policy shipped`` (or ``grip``)."""
    from ..io import data_path

    return data_path("models", "grasp_grip", "controller.json")


def load_policy(spec: str):
    """``scripted``, ``slip`` (:class:`SlipController`), ``random``, ``oracle`` (privileged, :class:`gripper_twin.env.oracle.OracleController`),
    ``shipped`` or ``grip`` (the shipped grip controller, :func:`shipped_policy_path`), ``trained`` (the CEM
    policy, :func:`trained_policy_path`) or a file: .npz (CEM) or .zip (SB3) written by ``gripper-twin train``,
    .json (a grip controller, :func:`gripper_twin.env.grip_control.save_grip_controller`)."""
    from pathlib import Path

    if spec == "oracle":
        from .oracle import OracleController

        return OracleController()
    if spec == "scripted":
        return ScriptedController()
    if spec == "slip":
        return SlipController()
    if spec == "random":
        return RandomController()
    p = trained_policy_path() if spec == "trained" else shipped_policy_path() if spec in ("shipped", "grip") \
        else Path(spec)
    if not p.is_file():
        raise ParameterError(f"--policy {spec!r}: expected 'shipped', 'grip', 'scripted', 'slip', 'random', 'trained', "
                             "'oracle' or an existing policy file")
    if p.suffix == ".json":
        from .grip_control import load_grip_controller

        return load_grip_controller(p)
    from .train import load_trained

    return load_trained(p)
