"""A privileged oracle for the grasp env: feasibility labels from physics, a field schedule planned on the rig.

**Feasibility label** (:func:`feasibility`), from the episode's parameters only (never from observations).
Two fingers pinch an object of mass m with friction μ; while the gripper accelerates upward with a, friction
must carry the weight and the inertial load, 2μN ≥ m(g + a) (Coulomb), so each finger needs

    N_req = m (g + a_max) / (2 μ),      a_max = π² L / (2 T²)                                        (1)

with a_max the peak acceleration of the schedule's cosine lift (or lower) of height L over time T
(:class:`~gripper_twin.env.grasp.Schedule`: 1.645 m/s² by default). The force window is [N_req, F_lim) with
F_lim the object's force limit. The episode is labelled *infeasible* if

1. the window is empty, N_req ≥ F_lim ("window"), or
2. the grip force at the largest field the driver can apply, H = min((1 + e)·H_max, surrogate range) with e the
   calibration error, is below N_req ("field"); that force comes from the rig's measured force-vs-field map
   (:class:`GripForceMap`: the steady normal force on the object at rest on the table, per object scale).

Otherwise it is *feasible*. (1) is a necessary condition: the sustained normal force in the lift must reach
N_req. It is not sufficient (a soft finger's contact force overshoots when the field steps and rises when the
weight comes onto it), so the labels are checked against the planner below in the README's measurements.

**Oracle controller** (:class:`OracleController`): knows the episode (the env's ``params``) and plans on the
rig itself, by branching the env from its reset state (:meth:`GraspEnv.get_state` / ``set_state``) and rolling
out a family of schedules: the *true* field (the command divided by 1 + e, so the calibration error is
cancelled) ramped over ``ramp_steps`` to a level, held through lift, hold and lower, then reversed
(``release_command``) from a release step. It tries the levels on a grid, refines between a level that drops
the object and the next that crushes it (a force window narrower than the grid step), and keeps the middle of
the longest run of successful levels (the largest margin on both sides). The env is
deterministic, so the executed episode is the planned one. If no candidate succeeds it falls back to level
0.5 at the release phase (``found`` is False) and fails like any other policy would.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

G = 9.81


def lift_acceleration(schedule) -> float:
    """Peak acceleration of the schedule's cosine lift/lower profile (m/s²), eq. (1): π²L/(2T²)."""
    T = min(schedule.lift_s, schedule.lower_s)
    return math.pi ** 2 * schedule.lift_m / (2.0 * T * T)


def required_grip_N(mass_kg: float, friction: float, accel: float, g: float = G) -> float:
    """Per-finger normal force (N) that holds mass m with friction μ under upward acceleration a, eq. (1)."""
    if friction <= 0:
        return math.inf
    return mass_kg * (g + accel) / (2.0 * friction)


class GripForceMap:
    """The rig's measured grip force vs applied field: steady per-finger normal force (N, the larger finger)
    on an object at rest on the table, on a grid of object scales × true field fractions (of ``max_field_kA_m``).

    Measured on a private env of the same configuration by holding each field for ``settle_steps`` steps from
    reset (mass 10 g, friction 0.8, no force limit: the squeeze of a resting object does not depend on them)."""

    def __init__(self, env, scales=(0.8, 0.9, 1.0), fields=None, settle_steps: int = 20):
        import gymnasium as gym

        u = env.unwrapped
        self.scales = np.asarray(scales, dtype=float)
        self.fields = np.linspace(0.0, u.H_range[1] / u.H_max, 13) if fields is None else np.asarray(fields, float)
        probe = gym.make("GripperTwin/Grasp-v0", scene=u._ezpickle_kwargs.get("scene"),
                         max_field_kA_m=u.max_field_kA_m, frame_skip=u.frame_skip).unwrapped
        self.force = np.zeros((self.scales.size, self.fields.size))
        for i, s in enumerate(self.scales):
            for j, f in enumerate(self.fields):
                probe.reset(seed=0, options=dict(randomize=False, object_scale=float(s), force_limit_N=10.0,
                                                 x_offset_m=0.0))
                for _ in range(settle_steps):
                    obs, *_ = probe.step([f])
                self.force[i, j] = float(max(obs[4], obs[5]))
        probe.close()

    def max_force(self, scale: float, field_fraction: float) -> float:
        """Largest steady grip force (N) at true fields up to ``field_fraction`` (bilinear in scale, field)."""
        s = float(np.clip(scale, self.scales[0], self.scales[-1]))
        col = np.array([np.interp(s, self.scales, self.force[:, j]) for j in range(self.fields.size)])
        f = min(field_fraction, self.fields[-1])
        grid = np.concatenate([self.fields[self.fields < f], [f]])
        return float(np.max(np.interp(grid, self.fields, col)))


@dataclass(frozen=True)
class Feasibility:
    feasible: bool
    reason: str            # "ok", "window" (N_req ≥ force limit) or "field" (max field grips below N_req)
    required_N: float      # eq. (1)
    limit_N: float
    max_grip_N: float      # grip force at the largest applicable field (GripForceMap)


def feasibility(params, env, force_map: GripForceMap) -> Feasibility:
    """Label one episode (its :class:`EpisodeParams`) for ``env`` (for the schedule and field range)."""
    u = env.unwrapped
    n_req = required_grip_N(params.mass_kg, params.friction, lift_acceleration(u.schedule))
    scale = float(np.max(np.asarray(params.object_size_m) / u.nominal_size))
    f_true = min((1.0 + params.field_error) * 1.0, u.H_range[1] / u.H_max)
    fmax = force_map.max_force(scale, f_true)
    if n_req >= params.force_limit_N:
        return Feasibility(False, "window", n_req, params.force_limit_N, fmax)
    if fmax < n_req:
        return Feasibility(False, "field", n_req, params.force_limit_N, fmax)
    return Feasibility(True, "ok", n_req, params.force_limit_N, fmax)


_MAPS: dict = {}


def force_map_for(env) -> GripForceMap:
    """One :class:`GripForceMap` per env configuration and process."""
    u = env.unwrapped
    key = (u._ezpickle_kwargs.get("scene"), u.max_field_kA_m, u.frame_skip)
    if key not in _MAPS:
        _MAPS[key] = GripForceMap(u)
    return _MAPS[key]


class OracleController:
    """Privileged planner (module doc). ``levels``: true-field fractions tried; ``release_offsets``: release
    steps before the release phase tried when no level succeeds with release at the phase start."""

    def __init__(self, levels=None, ramp_steps: int = 10, release_command: float = -0.3,
                 release_offsets=(0, 4), refine: int = 8):
        self.levels = np.round(np.arange(0.20, 1.001, 0.05), 4) if levels is None else np.asarray(levels, float)
        if ramp_steps < 1:
            raise ParameterError(f"ramp_steps = {ramp_steps!r} must be an integer >= 1")
        self.ramp_steps, self.release_command = int(ramp_steps), float(release_command)
        self.release_offsets = tuple(int(o) for o in release_offsets)
        self.refine = int(refine)
        self.discrete = False
        self.rollouts = 0

    # ------------------------------------------------------------------ plan
    def _actions(self, env, level: float, release_offset: int) -> list:
        u = env.unwrapped
        if u.params is None or not hasattr(u.action_space, "low"):
            raise ParameterError("the oracle drives the continuous env GripperTwin/Grasp-v0")
        k_rel = u._phase_of_step.index("release") - release_offset
        cmd = level / (1.0 + u.params.field_error)
        return [self.release_command if k >= k_rel else cmd * min(1.0, (k + 1) / self.ramp_steps)
                for k in range(u.n_steps)]

    def _rollout(self, env, actions) -> str:
        """Outcome of an open-loop rollout: "success", "crushed", "dropped" or "failed"."""
        self.rollouts += 1
        for a in actions:
            _, _, terminated, truncated, info = env.step(np.array([a], dtype=np.float32))
            if terminated or truncated:
                if info.get("is_success", False):
                    return "success"
                return "crushed" if info["crushed"] else "dropped" if info["dropped"] else "failed"
        return "failed"

    def _search(self, env, snap, levels, off):
        """The middle of the longest run of successful levels (None if none), and the outcomes."""
        out = []
        for lv in levels:
            env.set_state(snap)
            out.append(self._rollout(env, self._actions(env, float(lv), off)))
        best, i = None, 0
        while i < len(out):
            if out[i] == "success":
                j = i
                while j + 1 < len(out) and out[j + 1] == "success":
                    j += 1
                if best is None or j - i > best[1] - best[0]:
                    best = (i, j)
                i = j + 1
            else:
                i += 1
        return (None if best is None else float(levels[(best[0] + best[1]) // 2])), out

    def plan(self, env):
        """(actions, found): the planned schedule from the env's current (reset) state; the state is restored.

        A coarse pass over ``levels``; where a level drops the object and the next one crushes it (a force
        window narrower than the grid step), ``refine`` levels in between; then the earlier release steps."""
        u = env.unwrapped
        snap = u.get_state()
        try:
            for off in self.release_offsets:
                level, out = self._search(u, snap, self.levels, off)
                if level is None:
                    for i in range(len(out) - 1):
                        if out[i] == "dropped" and out[i + 1] == "crushed":
                            fine = np.linspace(self.levels[i], self.levels[i + 1], self.refine + 2)[1:-1]
                            level, _ = self._search(u, snap, fine, off)
                            if level is not None:
                                break
                if level is not None:
                    return self._actions(u, level, off), True
        finally:
            u.set_state(snap)
        return self._actions(u, 0.5, 0), False

    # ------------------------------------------------------------------ policy protocol
    def reset(self, env, seed=None):
        self._plan, self.found = self.plan(env)
        self._k = 0

    def __call__(self, obs):
        a = self._plan[min(self._k, len(self._plan) - 1)]
        self._k += 1
        return np.array([a], dtype=np.float32)
