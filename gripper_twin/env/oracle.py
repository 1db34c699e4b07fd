"""A privileged oracle for the grasp env: feasibility labels and a field schedule planned on the rig.

**Three-class label** (:func:`label_episode`), from the episode's parameters and the simulation, never from
observations:

- *feasible*: the oracle's planner (below) found a field schedule within the rules (one action in [−1, 1]
  per step) that succeeds when simulated from the episode's reset state. Sufficient: that schedule is a
  witness. The oracle then succeeds on every feasible episode by construction (the env is deterministic and
  it executes the witness), so its success on feasible episodes is a fact about the planner, and the
  number to read is the undecided fraction.
- *infeasible*: a stated necessary condition fails. First (a box only):

      2 μ F_lim  ≤  m (g − 2 δ / T_h²)                                                                   (2)

  During the hold phase (T_h = 0.5 s, base at rest) friction must carry the weight: with normal forces
  N_A, N_B ≤ F_lim (else crushed) the friction is at most μ(N_A + N_B) ≤ 2μF_lim. With less, the object
  slides at a ≥ g − 2μF_lim/m and falls ½aT_h² ≥ δ = ``drop_tol_m`` (1 cm) behind the base: dropped.
  Assumes horizontal contact normals (fingertips on the box's vertical faces) and that the crush test's
  samples (every 5 ms) see a force held above the limit; for a cylinder or a sphere eq. 2 is not stated.
  Second necessary condition, for every shape (:func:`reach_ok`): *the fingers reach the object*. The rollout
  of the largest command (+1 from the first step, held; the episode's delay, slew limit, stiffness error and
  calibration error included) is the fastest and furthest closing any schedule can produce, if the fingers'
  closing is monotone in the field (the surrogate's rest angle grows with the field) and a step has the
  largest overshoot; if no finger touches the object at any force check of that rollout, no schedule can
  hold it (a hold needs friction, friction needs contact). Small spheres (diameter ≲ 16.6 mm) are out of reach.
- *undecided*: neither (the planner found nothing, eq. 2 holds and the object is within reach).

**Coulomb heuristic** (:func:`feasibility`, the earlier label, kept as a cheap reference). Two fingers pinch
an object of mass m with friction μ; while the gripper accelerates upward with a, 2μN ≥ m(g + a), so

    N_req = m (g + a_max) / (2 μ),      a_max = π² L / (2 T²)                                        (1)

with a_max the peak acceleration of the schedule's cosine lift of height L over time T (1.645 m/s² by
default). It reports "window" (N_req ≥ F_lim) or "field" (the grip at the largest applicable field, from the
rig's measured force-vs-field map :class:`GripForceMap`, is below N_req). Neither is a proof: an object may slip
up to ``drop_tol_m`` at the peak acceleration, and a soft finger's force rises when the weight comes on.

**Planner** (:class:`OracleController`): knows the episode (the env's ``params``) and plans on the rig itself,
branching the env from its reset state (:meth:`GraspEnv.get_state` / ``set_state``) and rolling out a family of
open-loop schedules: the *true* field (the command divided by 1 + e, so the calibration error is cancelled)
ramped over ``ramp_steps`` to a level, held through lift, hold and lower, then reversed (``release_command``)
from a release step. Fast search first, per ramp and release offset: bisection for the lowest level that
does not drop the object (more field grips harder), then upward to the first success; where a level crushes
before any succeeds, ``refine`` levels between it and the level below. If that fails everywhere, the whole
grid (0.20…1.00 in 0.05) and its refinements for the first ramp (10 steps) and release at the phase start
(this catches non-monotone outcomes). If every family fails, the closed-loop controllers ``witnesses`` (the
shipped grip controller, the scripted one) are run from the same state, and the actions of a successful run
are the witness (a closed-loop controller adapts its field to what it sees, which no single open-loop family
here does; with the sim-to-real options on it sees their noise and latency). The first successful
rollout is the plan; the executed episode is that rollout. With the sim-to-real options on, the rollouts
include them (delay, slew, stiffness error, shape; noise and latency do not affect an open-loop schedule).
Witnesses make the label depend on the shipped controller's file: a better controller can only move episodes
from undecided to feasible.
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


# ---------------------------------------------------------------------------------------------- three-class label
LABELS = ("feasible", "infeasible", "undecided")


def hold_limit_ok(params, env) -> bool:
    """The stated necessary condition (module doc, eq. 2): a box held through the hold phase needs
    2 μ F_lim > m (g − 2 δ / T_h²), with δ the drop tolerance and T_h the hold time. Always True for a
    cylinder or a sphere (a tilted contact normal can carry weight without friction: no condition stated)."""
    u = env.unwrapped
    if params.object_shape != "box":
        return True
    T = u.schedule.hold_s
    g_eff = G - (2.0 * u.drop_tol_m / (T * T) if T > 0 else 0.0)
    return 2.0 * params.friction * params.force_limit_N > params.mass_kg * g_eff


def reach_ok(env) -> bool:
    """The reach condition (module doc): True if the fingers touch the object (a normal force > 0 at any force
    check) in the rollout of the largest command (+1 every step) from the env's current (reset) state. The env's
    state is restored."""
    u = env.unwrapped
    snap = u.get_state()
    try:
        a = np.array([1.0], dtype=np.float32)
        for _ in range(u.n_steps - u._k):
            _, _, terminated, truncated, info = u.step(a)
            if info["max_normal_N"] > 0.0:
                return True
            if terminated or truncated:
                return False
        return False
    finally:
        u.set_state(snap)


@dataclass(frozen=True)
class EpisodeLabel:
    label: str              # "feasible", "infeasible" or "undecided" (LABELS)
    reason: str             # "planned" (a schedule succeeded in simulation), "hold" (eq. 2 fails), "reach" (the
    #                         largest field does not touch the object, reach_ok), "no schedule found"
    coulomb: Feasibility    # the necessary-condition heuristic of eq. (1) (:func:`feasibility`), for reference
    rollouts: int = 0       # planner rollouts spent


def label_episode(env, oracle=None, force_map=None):
    """(EpisodeLabel, planned actions or None) for the episode the env is at (just after ``reset``).

    *feasible*: the oracle's planner found a field schedule within the rules that succeeds in simulation (a
    sufficient condition: that schedule is a witness); *infeasible*: a necessary condition fails, eq. (2)
    (:func:`hold_limit_ok`) or the reach (:func:`reach_ok`, one rollout); *undecided*: neither. The env is left in
    the state it was given."""
    u = env.unwrapped
    coul = feasibility(u.params, u, force_map or force_map_for(u))
    if not hold_limit_ok(u.params, u):
        return EpisodeLabel("infeasible", "hold", coul), None
    if not reach_ok(u):
        return EpisodeLabel("infeasible", "reach", coul, 1), None
    oracle = OracleController() if oracle is None else oracle
    n0 = oracle.rollouts
    actions, found = oracle.plan(u)
    lab = EpisodeLabel("feasible" if found else "undecided", "planned" if found else "no schedule found", coul,
                       oracle.rollouts - n0)
    return lab, (actions if found else None)


class OracleController:
    """Privileged planner (module doc). ``levels``: the true-field fractions of the coarse grid;
    ``ramp_steps``: the closing ramps tried (one schedule family each); ``release_offsets``: release steps
    before the release phase; ``refine``: levels tried between a dropping and a crushing grid level;
    ``exhaustive``: after the fast search fails, roll out the whole grid for the first ramp and release offset
    (catches non-monotone outcomes); ``witnesses``: then run these observation-only controllers (names of
    :func:`~.baselines.load_policy`) from the same state: a successful run's actions are a witness too."""

    def __init__(self, levels=None, ramp_steps=(10, 20), release_command: float = -0.3,
                 release_offsets=(0, 4), refine: int = 8, exhaustive: bool = True,
                 witnesses=("shipped", "scripted")):
        self.levels = np.round(np.arange(0.20, 1.001, 0.05), 4) if levels is None else np.asarray(levels, float)
        ramps = (ramp_steps,) if np.ndim(ramp_steps) == 0 else tuple(ramp_steps)
        if not ramps or any(int(r) != r or r < 1 for r in ramps):
            raise ParameterError(f"ramp_steps = {ramp_steps!r} must be integers >= 1")
        self.ramps, self.release_command = tuple(int(r) for r in ramps), float(release_command)
        self.release_offsets = tuple(int(o) for o in release_offsets)
        self.refine, self.exhaustive = int(refine), bool(exhaustive)
        self.witnesses = tuple(witnesses)
        self._witness_cache = None   # [(name, policy)], loaded at the first witness search
        self.discrete = False
        self.rollouts = 0
        self.found = False

    # ------------------------------------------------------------------ plan
    def _actions(self, env, level: float, release_offset: int, ramp: int | None = None) -> list:
        u = env.unwrapped
        if u.params is None or not hasattr(u.action_space, "low"):
            raise ParameterError("the oracle drives the continuous env GripperTwin/Grasp-v0")
        ramp = self.ramps[0] if ramp is None else ramp
        k_rel = u._phase_of_step.index("release") - release_offset
        cmd = level / (1.0 + u.params.field_error)
        return [self.release_command if k >= k_rel else cmd * min(1.0, (k + 1) / ramp)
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

    def _outcome(self, env, snap, cache, level, off, ramp) -> str:
        key = (round(float(level), 9), off, ramp)
        if key not in cache:
            env.set_state(snap)
            cache[key] = self._rollout(env, self._actions(env, float(level), off, ramp))
        return cache[key]

    def _fast(self, env, snap, cache, off, ramp):
        """Bisection for the lowest grid level that does not drop (more field grips harder), then upward to the
        first success; if a crush comes first, the refined levels between it and the level below. A level or None."""
        L = self.levels
        f = lambda i: self._outcome(env, snap, cache, L[i], off, ramp)  # noqa: E731
        if f(len(L) - 1) == "dropped":
            return None
        lo, hi = -1, len(L) - 1          # f(hi) != dropped; all below lo+1 … assumed dropped
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if f(mid) == "dropped":
                lo = mid
            else:
                hi = mid
        for i in range(hi, len(L)):
            r = f(i)
            if r == "success":
                return float(L[i])
            if r == "crushed":
                if i > 0:
                    for lv in np.linspace(L[i - 1], L[i], self.refine + 2)[1:-1]:
                        r2 = self._outcome(env, snap, cache, lv, off, ramp)
                        if r2 == "success":
                            return float(lv)
                        if r2 == "crushed":
                            break
                return None
        return None

    def _grid(self, env, snap, cache, off, ramp):
        """Every grid level, then the refined levels of every drop → crush pair: the first success or None."""
        L = self.levels
        out = [self._outcome(env, snap, cache, lv, off, ramp) for lv in L]
        for i, r in enumerate(out):
            if r == "success":
                return float(L[i])
        for i in range(len(out) - 1):
            if out[i] != "crushed" and out[i + 1] == "crushed":
                for lv in np.linspace(L[i], L[i + 1], self.refine + 2)[1:-1]:
                    if self._outcome(env, snap, cache, lv, off, ramp) == "success":
                        return float(lv)
        return None

    def plan(self, env):
        """(actions, found): a schedule from the env's current (reset) state whose rollout succeeded; the state
        is restored. The env is deterministic (a snapshot includes its generators), so executing the returned
        actions from that state reproduces the successful rollout. Fast search over every family and release
        offset first, then (``exhaustive``) the whole grid."""
        u = env.unwrapped
        snap = u.get_state()
        cache: dict = {}
        try:
            tries = [(self._fast, r, o) for r in self.ramps for o in self.release_offsets]
            if self.exhaustive:
                tries.append((self._grid, self.ramps[0], self.release_offsets[0]))
            for search, ramp, off in tries:
                level = search(u, snap, cache, off, ramp)
                if level is not None:
                    self.plan_key = (level, off, ramp)
                    return self._actions(u, level, off, ramp), True
            for name, pol in self._witness_policies():
                u.set_state(snap)
                acts = self._policy_rollout(u, pol)
                if acts is not None:
                    self.plan_key = ("witness", name)
                    return acts, True
        finally:
            u.set_state(snap)
        self.plan_key = None
        return self._actions(u, 0.5, 0), False

    def _witness_policies(self):
        """The closed-loop controllers tried after the open-loop families (``witnesses``): name, policy (loaded
        once per oracle; each rollout resets its policy)."""
        if self._witness_cache is None:
            from .baselines import load_policy

            self._witness_cache = [(name, load_policy(name)) for name in self.witnesses]
        return self._witness_cache

    def _policy_rollout(self, env, policy):
        """Run an observation-only policy from the env's state (it sees :attr:`GraspEnv.last_obs` first); its
        actions if the episode succeeds, else None. Replayed open loop from the same state they give the same
        episode (the dynamics do not depend on what the policy observed)."""
        self.rollouts += 1
        policy.reset(env, None)
        obs, acts = env.last_obs, []
        while True:
            a = float(np.asarray(policy(obs), dtype=np.float64).reshape(-1)[0])
            acts.append(a)
            obs, _, terminated, truncated, info = env.step(np.array([a], dtype=np.float32))
            if terminated or truncated:
                return acts if info.get("is_success", False) else None

    # ------------------------------------------------------------------ policy protocol
    def reset(self, env, seed=None):
        """Label the episode (:func:`label_episode`: skips the planner when eq. 2 fails) and plan it."""
        self.label, plan = label_episode(env, self)
        self.found = plan is not None
        self._plan = plan if plan is not None else self._actions(env, 0.5, 0)
        self._k = 0

    def __call__(self, obs):
        a = self._plan[min(self._k, len(self._plan) - 1)]
        self._k += 1
        return np.array([a], dtype=np.float32)
