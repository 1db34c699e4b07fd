"""Policies of the grasp envs: the CEM's :class:`TanhPolicy` (numpy), a Stable-Baselines3 model as a policy
(:class:`SB3Policy`), and :func:`load_trained` for either file. The fixed observation normalisation and the
seed split between training and held-out evaluation are defined here.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..errors import ParameterError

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
    hold and lower (a force regulator) and one "release" map over the 7 features plus the force ratio and the
    contact flag (:meth:`inputs`, 9 entries), with a bias per phase: 2 × 9 + 5 = 23 parameters (``n_params``).
    A single map for all phases would have to open the fingers at release against its own force-regulation term
    (which pushes the field up as the force drops); the earlier design, one map of the 7 features per phase
    (5 × 8 = 40 parameters), learned worse with CEM in the same budget. ``discrete`` envs: tanh(·) is mapped to 0 (off) / 1 (on) / 2 (reversed) by the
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
    """The policy in a file written by training: ``.npz`` (CEM, :class:`TanhPolicy`) or ``.zip`` (Stable-Baselines3)."""
    path = Path(path)
    if path.suffix == ".npz":
        return TanhPolicy.load(path)
    if path.suffix == ".zip":
        from .ppo import sb3_classes

        PPO = sb3_classes()[0]
        return SB3Policy(PPO.load(str(path), device="cpu"))
    raise ParameterError(f"policy file {str(path)!r}: expected .npz (CEM) or .zip (Stable-Baselines3)")
