"""Gymnasium environments ``GripperTwin/Grasp-v0`` (continuous field) and ``GripperTwin/GraspSwitch-v0`` (discrete).

The documentation is the class docstring of :class:`GraspEnv` (and :class:`GraspSwitchEnv` for the differences).
The physical set-up (lift carriage, table, per-episode object parameters) is :mod:`gripper_twin.env.rig`.
"""
from __future__ import annotations

import copy
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, fields, replace

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces, utils

from ..errors import ParameterError, check_range

PHASES = ("wait", "lift", "hold", "lower", "release")
GRIP_BAND_N = 0.05      # lower edge of the optional grip shaping band (N; see GraspEnv, Rewards)


@dataclass(frozen=True)
class Schedule:
    """The base's fixed motion (s, m): wait, lift by ``lift_m`` (cosine profile), hold, lower back, release."""

    wait_s: float = 0.4
    lift_s: float = 0.3
    hold_s: float = 0.5
    lower_s: float = 0.3
    release_s: float = 0.3
    lift_m: float = 0.03

    def __post_init__(self):
        for f in fields(self):
            if f.name != "lift_m":
                check_range(f"schedule {f.name}", getattr(self, f.name), 0.0, 60.0, unit="s")
        check_range("schedule lift_s", self.lift_s, 0.0, 60.0, lo_open=True, unit="s")
        check_range("schedule lower_s", self.lower_s, 0.0, 60.0, lo_open=True, unit="s")
        check_range("schedule lift_m", self.lift_m, 0.0, 0.08, lo_open=True, unit="m")

    @property
    def edges(self) -> tuple:
        """Start times of lift, hold, lower, release, and the end."""
        t1 = self.wait_s
        t2 = t1 + self.lift_s
        t3 = t2 + self.hold_s
        t4 = t3 + self.lower_s
        return t1, t2, t3, t4, t4 + self.release_s

    @property
    def duration(self) -> float:
        return self.edges[-1]

    def phase(self, t: float) -> str:
        for name, edge in zip(PHASES, self.edges):
            if t < edge:
                return name
        return PHASES[-1]

    def height(self, t: float) -> float:
        """Commanded base height above its start (m) at time t."""
        t1, t2, t3, t4, _ = self.edges
        if t <= t1 or t >= t4:
            return 0.0
        if t < t2:
            s = (t - t1) / self.lift_s
        elif t <= t3:
            return self.lift_m
        else:
            s = 1.0 - (t - t3) / self.lower_s
        return self.lift_m * 0.5 * (1.0 - math.cos(math.pi * s))


@dataclass(frozen=True)
class Randomization:
    """Uniform ranges (lo, hi) of the per-episode parameters drawn at reset when randomisation is on."""

    object_scale: tuple = (0.8, 1.0)     # × the nominal object's extents (the gap is resolved for scale 1)
    mass_kg: tuple = (0.005, 0.050)
    friction: tuple = (0.3, 1.0)
    field_error: tuple = (-0.15, 0.15)   # relative calibration error: applied field = (1 + e) · commanded
    force_limit_N: tuple = (0.5, 2.0)    # per-finger normal force that crushes the object
    # sim-to-real ranges, None = not drawn (off; SIM_TO_REAL has the documented default ranges)
    obs_noise: tuple | None = None               # × OBS_NOISE_STD (1)
    force_latency_steps: tuple | None = None     # integers, inclusive (control steps)
    action_delay_steps: tuple | None = None      # integers, inclusive (control steps)
    field_slew_kA_m_s: tuple | None = None       # kA/m per s
    finger_stiffness_error: tuple | None = None  # relative: k = (1 + e) · k_calibrated
    object_shapes: tuple | None = None           # drawn uniformly from these names

    def __post_init__(self):
        bounds = {"object_scale": (0.3, 1.0), "mass_kg": (1e-5, 1.0), "friction": (0.05, 3.0),
                  "field_error": (-0.5, 0.5), "force_limit_N": (0.01, 10.0)}
        for name, (lo, hi) in bounds.items():
            v = getattr(self, name)
            if not hasattr(v, "__len__") or len(v) != 2:
                raise ParameterError(f"randomization {name} must be a (lo, hi) pair, got {v!r}")
            a = check_range(f"randomization {name}[0]", v[0], lo, hi)
            b = check_range(f"randomization {name}[1]", v[1], lo, hi)
            if a > b:
                raise ParameterError(f"randomization {name} = {v!r}: lo > hi")
            object.__setattr__(self, name, (a, b))
        for name in SIM_TO_REAL_OPTIONS:
            v = getattr(self, name if name != "object_shape" else "object_shapes")
            if v is None:
                continue
            if name == "object_shape":
                if isinstance(v, str) or not len(v):
                    raise ParameterError(f"randomization object_shapes = {v!r} must be a non-empty tuple of "
                                         f"{', '.join(OBJECT_SHAPES)}")
                object.__setattr__(self, "object_shapes", tuple(check_sim_to_real("object_shape", x) for x in v))
                continue
            if not hasattr(v, "__len__") or len(v) != 2:
                raise ParameterError(f"randomization {name} must be a (lo, hi) pair or None, got {v!r}")
            a, b = (check_sim_to_real(name, x) for x in v)
            if a > b:
                raise ParameterError(f"randomization {name} = {v!r}: lo > hi")
            object.__setattr__(self, name, (a, b))

    def draw_sim_to_real(self, rng) -> dict:
        """The sim-to-real values drawn from ``rng`` (only the ranges that are not None, in a fixed order)."""
        out = {}
        for name in ("obs_noise", "field_slew_kA_m_s", "finger_stiffness_error"):
            r = getattr(self, name)
            if r is not None:
                out[name] = float(rng.uniform(*r))
        for name in ("force_latency_steps", "action_delay_steps"):
            r = getattr(self, name)
            if r is not None:
                out[name] = int(rng.integers(r[0], r[1] + 1))
        if self.object_shapes is not None:
            out["object_shape"] = self.object_shapes[int(rng.integers(len(self.object_shapes)))]
        return out


@dataclass(frozen=True)
class EpisodeParams:
    """The parameters of one episode (SI), drawn or fixed at reset; returned in ``info["params"]``."""

    object_size_m: tuple
    mass_kg: float
    friction: float
    field_error: float
    force_limit_N: float
    x_offset_m: float
    object_shape: str = "box"
    obs_noise: float = 0.0                      # × OBS_NOISE_STD, or the per-channel std itself (a 16-tuple)
    force_latency_steps: int = 0
    action_delay_steps: int = 0
    field_slew_kA_m_s: float | None = None
    finger_stiffness_error: float = 0.0


OBJECT_SHAPES = ("box", "cylinder", "sphere")
SIM_TO_REAL_OPTIONS = ("obs_noise", "force_latency_steps", "action_delay_steps", "field_slew_kA_m_s",
                       "finger_stiffness_error", "object_shape")
RESET_OPTIONS = ("randomize", "object_scale", "object_size_m", "mass_kg", "friction", "field_error", "force_limit_N",
                 "x_offset_m") + SIM_TO_REAL_OPTIONS
# typical sensor noise, one standard deviation per observation channel (its unit): obs_noise = 1
OBS_NOISE_STD = np.array([2e-4, 2e-4, 2e-4, 2e-4,      # fingertips (m): 0.2 mm
                          0.02, 0.02,                  # normal forces (N)
                          5e-4, 5e-4, 5e-4,            # object position (m): 0.5 mm
                          0.02, 0.02, 0.02,            # object velocity (m/s)
                          0.0, 1e-4, 0.0, 0.0])        # field command, base height (m), time, force limit: exact
# the documented default ranges of the sim-to-real options (Randomization(**SIM_TO_REAL))
SIM_TO_REAL = dict(obs_noise=(0.0, 1.0), force_latency_steps=(0, 2), action_delay_steps=(0, 2),
                   field_slew_kA_m_s=(1000.0, 5000.0), finger_stiffness_error=(-0.1, 0.1),
                   object_shapes=OBJECT_SHAPES)
_MAX_DELAY_STEPS = 25


def check_sim_to_real(name: str, v):
    """One sim-to-real option's value, validated (ParameterError: one line naming the option and its range)."""
    if name == "obs_noise":
        if np.ndim(v) == 0:
            return check_range("obs_noise", v, 0.0, 10.0, unit="× OBS_NOISE_STD")
        a = np.asarray(v, dtype=float).reshape(-1)
        span = np.array([b[2] - b[1] for b in _OBS_BOUNDS])
        if a.shape != span.shape or not np.all(np.isfinite(a)) or np.any(a < 0) or np.any(a > span):
            raise ParameterError(f"obs_noise = {v!r}: a number in [0, 10] (× OBS_NOISE_STD) or {span.size} standard "
                                 "deviations in [0, the channel's span] (the channels' units)")
        return tuple(float(x) for x in a)
    if name in ("force_latency_steps", "action_delay_steps"):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or int(v) != v \
                or not 0 <= v <= _MAX_DELAY_STEPS:
            raise ParameterError(f"{name} = {v!r} must be an integer in [0, {_MAX_DELAY_STEPS}] (control steps)")
        return int(v)
    if name == "field_slew_kA_m_s":
        return None if v is None else check_range(name, v, 0.0, 1e6, lo_open=True, unit="kA/m per s")
    if name == "finger_stiffness_error":
        return check_range(name, v, -0.5, 0.5)
    if name == "object_shape":
        if v not in OBJECT_SHAPES:
            raise ParameterError(f"object_shape = {v!r}; allowed: {', '.join(OBJECT_SHAPES)}")
        return v
    raise ParameterError(f"unknown sim-to-real option {name!r}; allowed: {', '.join(SIM_TO_REAL_OPTIONS)}")
_OBS_BOUNDS = (  # index: (name, low, high, unit)
    ("tip A x (relative to the base)", -0.1, 0.1, "m"),
    ("tip A z (relative to the base)", -0.1, 0.1, "m"),
    ("tip B x (relative to the base)", -0.1, 0.1, "m"),
    ("tip B z (relative to the base)", -0.1, 0.1, "m"),
    ("normal force finger A on the object", 0.0, 10.0, "N"),
    ("normal force finger B on the object", 0.0, 10.0, "N"),
    ("object x (relative to its nominal rest position)", -0.2, 0.2, "m"),
    ("object y", -0.2, 0.2, "m"),
    ("object z", -0.2, 0.2, "m"),
    ("object velocity x", -5.0, 5.0, "m/s"),
    ("object velocity y", -5.0, 5.0, "m/s"),
    ("object velocity z", -5.0, 5.0, "m/s"),
    ("applied field command (fraction of max_field_kA_m)", -1.0, 1.0, "1"),
    ("base height above its start", -0.1, 0.1, "m"),
    ("time / episode duration", 0.0, 1.0, "1"),
    ("object force limit", 0.0, 10.0, "N"),
)


def _has_display() -> bool:
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class GraspEnv(gym.Env, utils.EzPickle):
    r"""
    ## Description
    A two-finger soft gripper (the paper's NiTi/MAE bi-layer fingers, simulated in MuJoCo through the FE surrogate,
    :mod:`gripper_twin.sim`) has to pick up an object, hold it while the gripper is lifted, and put it down again.
    The fingers are programmed (bent toward each other) so that without field they stand open around the object,
    which rests on a table between them; a magnetic field along the closing axis bends them further and closes the
    grip. The agent's only control is that field. The gripper base follows a fixed schedule (``schedule``):

    | phase   | default duration | base motion                                   | what the controller must do                |
    |---------|------------------|-----------------------------------------------|--------------------------------------------|
    | wait    | 0.4 s            | at rest                                       | close on the object                        |
    | lift    | 0.3 s            | up by `lift_m` = 3 cm (cosine profile)        | hold it (friction carries the weight)      |
    | hold    | 0.5 s            | up                                            | hold it                                    |
    | lower   | 0.3 s            | back down to the start                        | hold it until it stands on the table again |
    | release | 0.3 s            | at rest                                       | open the fingers                           |

    Objects are fragile: each has a per-finger normal-force limit (``force_limit_N``); squeezing harder crushes it.
    The weight, friction and size of the object and the calibration of the field are randomised per episode when
    ``randomize=True`` (see Starting State), so a fixed field is not a solution: a controller has to use the force
    feedback. One step is `dt` = `frame_skip` × the physics step = 20 × 1 ms = 20 ms (50 Hz control, an episode is
    90 steps).

    ## Action Space
    `Box(-1, 1, (1,), float32)`: the field command as a fraction of the maximum field.

    | Num | Action                                   | Min | Max | Unit                                          |
    |-----|------------------------------------------|-----|-----|-----------------------------------------------|
    | 0   | magnetic field along the closing axis    | -1  | 1   | fraction of `max_field_kA_m` (150 kA/m)       |

    Positive fields close the fingers, negative ones open them beyond their programmed shape. The applied field is
    H = (1 + e)·a·`max_field_kA_m` with e the episode's calibration error (unobserved), held constant over the
    step and clipped to the surrogate's range (±178 kA/m for the shipped finger). Actions outside [-1, 1] are
    clipped; an action containing NaN raises :class:`gripper_twin.errors.ParameterError`. With `field_rate`
    set, the field driver is slew-rate limited: the applied command moves toward the action by at most
    `field_rate`·dt per step (default: no limit, the field follows the action at once).

    ## Observation Space
    `Box(low, high, (16,), float32)`; values are clipped to the bounds (the termination tests use the unclipped
    values). Positions are in the world frame (z up, x the closing axis; finger A at x < 0).

    | Num | Observation                                         | Min  | Max | Unit |
    |-----|-----------------------------------------------------|------|-----|------|
    | 0   | tip A x: end-face midpoint of finger A, relative to the base | -0.1 | 0.1 | m |
    | 1   | tip A z, relative to the base                       | -0.1 | 0.1 | m    |
    | 2   | tip B x                                             | -0.1 | 0.1 | m    |
    | 3   | tip B z                                             | -0.1 | 0.1 | m    |
    | 4   | normal contact force of finger A on the object      | 0    | 10  | N    |
    | 5   | normal contact force of finger B on the object      | 0    | 10  | N    |
    | 6   | object x, relative to its nominal rest position     | -0.2 | 0.2 | m    |
    | 7   | object y                                            | -0.2 | 0.2 | m    |
    | 8   | object z (its height above the rest position)       | -0.2 | 0.2 | m    |
    | 9   | object velocity x                                   | -5   | 5   | m/s  |
    | 10  | object velocity y                                   | -5   | 5   | m/s  |
    | 11  | object velocity z                                   | -5   | 5   | m/s  |
    | 12  | applied field command (the last action, clipped and slew-limited) | -1 | 1 | fraction of `max_field_kA_m` |
    | 13  | base height above its start                         | -0.1 | 0.1 | m    |
    | 14  | time since reset / episode duration                 | 0    | 1   | 1    |
    | 15  | the object's force limit                            | 0    | 10  | N    |

    The field entry is the *commanded* field; the calibration error is not observed. Entries 13–14 tell the
    controller the phase of the schedule, 15 how hard it may squeeze.

    ## Rewards
    Per step: r = `hold_reward`·[held] + `release_reward`·[released] + `release_bonus`·[released at the last step]
    − `field_cost`·a² − `crush_penalty`·[crushed] − `drop_penalty`·[dropped] (+ `grip_reward`·[gripping], an
    optional shaping term, 0 by default), with

    - *held*: the base is at least 5 mm above its start and the object has risen with it (it is less than 5 mm
      lower relative to the base than at the start);
    - *released*: in the release phase, both fingers' normal forces are below 0.01 N and the object stands on
      the table (within 3 mm of its rest height, slower than 5 cm/s);
    - *crushed*, *dropped*: see Episode End; a is the applied field command;
    - *gripping*: in the wait phase (before the lift), both fingers press on the object with more than
      `GRIP_BAND_N` (0.05 N) and less than 80 % of its force limit.

    Defaults: `hold_reward` 1 (≈ 50 held steps in a perfect episode), `release_reward` 1 (15 release-phase
    steps), `release_bonus` 5, `crush_penalty` 50, `drop_penalty` 30, `field_cost` 0.01; a perfect episode
    scores ≈ 70. The release reward is paid per step so that opening early in the release phase pays more
    than opening at the last moment. The penalties exceed the hold reward an episode can collect, so that a
    failure late in the episode (crushing the object on the table after carrying it) scores below zero, far
    below a success: with a crush penalty of 20, trained policies learned to grip too hard and crush 20 % of
    the objects at the end. `info` has the terms (`reward_hold`, `reward_field`, `reward_release`,
    `reward_crush`, `reward_drop`), `phase`, `normal_N` (per finger, end of step), `max_normal_N` (largest
    over the step's `force_checks` samples), `held`, `crushed`, `dropped`, `released`, `sim_unstable`,
    `field_kA_m` (applied), `params` (the episode's :class:`EpisodeParams` as a dict) and, at the end of an
    episode, `is_success`: not crushed, not dropped, and released at the last step.

    ## Starting State
    Field 0, fingers on their programmed shape (open), base at its start, the object at rest on the table, centred
    between the fingertips up to a uniform x offset in ±`reset_noise_scale` (0.5 mm). The episode's parameters
    (:class:`EpisodeParams`) are the nominal ones — the design's object (20 mm box, 10 g, friction 0.8),
    calibration error 0, `force_limit_N` 1.5 N — or, with `randomize=True`, drawn uniformly from `randomization`
    (:class:`Randomization`): object scale 0.8–1.0 × nominal extents, mass 5–50 g, friction 0.3–1.0, field
    calibration error ±15 %, force limit 0.5–2.0 N. Some draws are infeasible: a heavy, slippery object with a
    low force limit needs more grip than it survives (and when the weight comes onto the fingers at lift-off
    their normal force rises, by up to ≈ 2× for the heaviest objects). All draws come from `self.np_random`,
    always in the same order, so `reset(seed=s)` is reproducible. `reset(options=...)` overrides any of them for one episode:
    `{"randomize": bool, "object_scale": float, "object_size_m": (x, y, z), "mass_kg": float, "friction": float,
    "field_error": float, "force_limit_N": float, "x_offset_m": float}`, and so does it for the sim-to-real options
    (`obs_noise`, `force_latency_steps`, `action_delay_steps`, `field_slew_kA_m_s`, `finger_stiffness_error`,
    `object_shape`; see Arguments). They are off by default (the env is then the same, bit for bit, as without
    them); with `randomize=True` each is drawn from its range in `randomization` when that range is not None
    (`Randomization(**SIM_TO_REAL)` has the documented default ranges of the Arguments table), after the other
    draws. Observation noise and force latency change only what the controller sees: rewards and episode ends
    use the true state. `get_state()` / `set_state(state)` snapshot and restore everything (MuJoCo's state,
    the model fields the episode wrote, the env's variables and buffers, the rng): an episode can be replayed
    or branched from any step, bit for bit. :mod:`gripper_twin.env.oracle` labels episodes feasible (its
    privileged planner found a schedule that succeeds), infeasible (a stated necessary condition fails) or
    undecided.

    ## Episode End
    ### Termination
    1. *Crushed*: a finger's normal force on the object exceeds the force limit. It is sampled `force_checks`
       (4) times per step, i.e. every 5 ms; a contact spike shorter than that can be missed.
    2. *Dropped*: during lift, hold or lower the object has fallen more than `drop_tol_m` (1 cm) behind the base
       (this includes never picking it up), or at any time it is more than 2 cm below its rest height.
    3. The simulation went unstable (MuJoCo's bad-acceleration warning): `info["sim_unstable"]` is True.

    ### Truncation
    At the end of the schedule (90 steps by default). The env truncates by itself; the ids are also registered
    with `max_episode_steps` = 90 (so `gym.make` adds a `TimeLimit` and `TimeAwareObservation` accepts the env).
    Changing `schedule` or `frame_skip` changes the length `n_steps`: then pass `max_episode_steps=n_steps` (or
    -1) to `gym.make`, or the TimeLimit cuts the episode at 90 steps.

    ### Vectorised use
    `gymnasium.make_vec("GripperTwin/Grasp-v0", num_envs=n, vectorization_mode="sync" | "async")` works; the
    vector env's autoreset mode is gymnasium's default, `AutoresetMode.NEXT_STEP`: the step after an episode's
    last step resets that sub-env and returns its first observation (reward 0, terminated and truncated False),
    and the action of that step is ignored.

    ## Arguments
    ```python
    import gymnasium as gym
    import gripper_twin.env  # registers the ids (``import gripper_twin`` does too)
    env = gym.make("GripperTwin/Grasp-v0", randomize=True, max_field_kA_m=150.0)
    ```

    | Parameter           | Type                 | Default   | Description                                                         |
    |---------------------|----------------------|-----------|---------------------------------------------------------------------|
    | `scene`             | str or None          | `None`    | the gripper and nominal object: a scene file (`envs/*.toml`, :mod:`gripper_twin.scenes`; its effects and phases are not used, the env's schedule replaces the phases) or a design JSON (:func:`gripper_twin.sim.load_design`); None = the paper's gripper with a 2 mm fingertip clearance |
    | `max_field_kA_m`    | float                | `150.0`   | field of action 1.0 (kA/m)                                          |
    | `frame_skip`        | int                  | `20`      | physics steps per env step (dt = frame_skip × 1 ms)                 |
    | `schedule`          | Schedule or dict     | see above | the base's motion (:class:`Schedule`)                               |
    | `randomize`         | bool                 | `False`   | draw the episode parameters at every reset                          |
    | `randomization`     | Randomization or dict| see above | ranges of the draws (:class:`Randomization`)                        |
    | `force_limit_N`     | float                | `1.5`     | nominal force limit (N per finger)                                  |
    | `reset_noise_scale` | float                | `5e-4`    | half-width of the object's initial x offset (m)                     |
    | `force_checks`      | int                  | `4`       | normal-force samples per step for the crush test                    |
    | `drop_tol_m`        | float                | `0.01`    | slip relative to the base that counts as a drop (m)                 |
    | `hold_reward`, `release_reward`, `release_bonus`, `crush_penalty`, `drop_penalty`, `field_cost` | float | 1, 1, 5, 50, 30, 0.01 | reward weights (see Rewards) |
    | `grip_reward`       | float                | `0.0`     | optional shaping weight for gripping before the lift (see Rewards) |
    | `field_rate`        | float or None        | `None`    | slew-rate limit of the field driver (fraction of the max field per s) |
    | `obs_noise`         | float or 16 floats   | `0.0`     | sim-to-real: Gaussian observation noise, × `OBS_NOISE_STD` (per channel, its unit: tips 0.2 mm, forces 0.02 N, object position 0.5 mm, velocity 0.02 m/s, base height 0.1 mm, field/time/limit exact) in [0, 10], or the 16 standard deviations themselves (channel units, each in [0, the channel's span]); default range (0, 1) |
    | `force_latency_steps` | int                | `0`       | sim-to-real: the force channels (4, 5) show the forces of n control steps ago (0 before the episode), n in [0, 25]; default range (0, 2) |
    | `action_delay_steps` | int                 | `0`       | sim-to-real: the field driver applies the action of n control steps ago (field 0 before), n in [0, 25]; default range (0, 2) |
    | `field_slew_kA_m_s` | float or None        | `None`    | sim-to-real: slew-rate limit of the field in kA/m per s, in (0, 10⁶] (combined with `field_rate`: the tighter wins); default range (1000, 5000) |
    | `finger_stiffness_error` | float           | `0.0`     | sim-to-real: the fingers' joint stiffness (and its proportional damping) is (1 + e) × the model file's calibrated value, e in [−0.5, 0.5]; default range (−0.1, 0.1) |
    | `object_shape`      | str or None          | `None`    | sim-to-real: "box", "cylinder" (axis along y) or "sphere", with the object's first extent as width/diameter (None = the design's shape); default range: all three |
    | `model`             | str or None          | `None`    | an SI model file (`models/*/model.toml`): the fingers are its finger, and `solver.dimension = 3` selects the shipped 3-D surrogate table (forces from the finite-width finger), as `gripper-twin grasp --model` does (:func:`gripper_twin.sim.model_design.design_for_model_file`; another finger than the table's is refused) |
    | `render_mode`       | str or None          | `None`    | "rgb_array" (offscreen: MUJOCO_GL=egl or osmesa) or "human" (needs a display) |
    | `width`, `height`   | int                  | 480, 480  | rgb_array image size                                                |
    | `camera`            | str                  | `"front"` | MJCF camera ("front", "perspective")                                |

    ## Version History
    * v0: initial version.
    """

    # "human" is offered only where a display exists (check_env renders every declared mode)
    metadata = {"render_modes": ["rgb_array"] + (["human"] if _has_display() else []), "render_fps": 50}

    def __init__(self, scene=None, max_field_kA_m: float = 150.0, frame_skip: int = 20, schedule=None,
                 randomize: bool = False, randomization=None, force_limit_N: float = 1.5,
                 reset_noise_scale: float = 5e-4, force_checks: int = 4, drop_tol_m: float = 0.01,
                 hold_reward: float = 1.0, release_reward: float = 1.0, release_bonus: float = 5.0,
                 crush_penalty: float = 50.0, drop_penalty: float = 30.0, field_cost: float = 0.01,
                 grip_reward: float = 0.0,
                 field_rate: float | None = None,
                 obs_noise=0.0, force_latency_steps: int = 0, action_delay_steps: int = 0,
                 field_slew_kA_m_s: float | None = None, finger_stiffness_error: float = 0.0,
                 object_shape: str | None = None,
                 render_mode: str | None = None, width: int = 480, height: int = 480, camera: str = "front",
                 model=None, **kwargs):
        utils.EzPickle.__init__(self, scene=scene, max_field_kA_m=max_field_kA_m, frame_skip=frame_skip,
                                schedule=schedule, randomize=randomize, randomization=randomization,
                                force_limit_N=force_limit_N, reset_noise_scale=reset_noise_scale,
                                force_checks=force_checks, drop_tol_m=drop_tol_m, hold_reward=hold_reward,
                                release_reward=release_reward, release_bonus=release_bonus,
                                crush_penalty=crush_penalty, drop_penalty=drop_penalty, field_cost=field_cost,
                                grip_reward=grip_reward,
                                field_rate=field_rate, obs_noise=obs_noise, force_latency_steps=force_latency_steps,
                                action_delay_steps=action_delay_steps, field_slew_kA_m_s=field_slew_kA_m_s,
                                finger_stiffness_error=finger_stiffness_error, object_shape=object_shape,
                                render_mode=render_mode, width=width, height=height,
                                camera=camera, model=model, **kwargs)
        from .rig import GraspRig

        self._init_options(kwargs, max_field_kA_m, frame_skip, schedule, randomization, force_limit_N,
                           reset_noise_scale, force_checks, drop_tol_m, render_mode, width, height)
        self.randomize = bool(randomize)
        self.field_rate = None if not field_rate else check_range("field_rate", field_rate, 0.0, 1e4, lo_open=True,
                                                                   unit="1/s")
        self.weights = dict(hold=float(hold_reward), release=float(release_reward), bonus=float(release_bonus),
                            crush=float(crush_penalty), drop=float(drop_penalty), field=float(field_cost),
                            grip=float(grip_reward))
        from ..sim.model_design import design_for_model_file

        self.rig = GraspRig(design_for_model_file(_design_from_scene(scene), model))
        given = dict(obs_noise=obs_noise, force_latency_steps=force_latency_steps,
                     action_delay_steps=action_delay_steps, field_slew_kA_m_s=field_slew_kA_m_s,
                     finger_stiffness_error=finger_stiffness_error,
                     object_shape=self.rig.shape if object_shape is None else object_shape)
        self.sim_to_real = {k: check_sim_to_real(k, v) for k, v in given.items()}   # defaults of the options
        self._kscale, self._rate = 1.0, self.field_rate
        self._perturb, self._fbuf, self._abuf, self._noise_rng, self._noise_std = False, None, None, None, None
        self.sim = self.rig.sim
        self.model, self.data = self.rig.model, self.rig.data
        d = self.data   # views of mjData's buffers (they do not move), read at every step
        self._ctrl, self._xpos, self._site_xpos = d.ctrl, d.xpos, d.site_xpos
        self._qpos, self._qvel, self._mocap_pos = d.qpos, d.qvel, d.mocap_pos
        self.frame_skip = int(frame_skip)
        self.dt = self.frame_skip * float(self.model.opt.timestep)
        self.n_steps = max(1, int(round(self.schedule.duration / self.dt)))
        self.metadata = {**type(self).metadata, "render_fps": int(np.round(1.0 / self.dt))}
        # per step and force-check chunk: the base's commanded velocity and its height at the chunk's end
        cuts = [(self.frame_skip * c) // self.force_checks for c in range(self.force_checks + 1)]
        self._chunk_len = [int(n) for n in np.diff(cuts)]
        h = float(self.model.opt.timestep)
        t_end = np.array([[(k * self.frame_skip + b) * h for b in cuts[1:]] for k in range(self.n_steps)])
        self._h_end = np.vectorize(self.schedule.height)(t_end)
        h_start = np.concatenate([[0.0], self._h_end.ravel()[:-1]]).reshape(self._h_end.shape)
        self._vel = (self._h_end - h_start) / (np.diff(cuts) * h)[None, :]
        self._plan = [[(n, float(v)) for n, v in zip(self._chunk_len, row)] for row in self._vel]
        self._plan_rest = [(n, 0.0) for n in self._chunk_len]
        self._phase_of_step = [self.schedule.phase((k + 0.5) * self.dt) for k in range(self.n_steps)]
        self._badqacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
        sc = self.sim.scales
        self.H_max = sc.field_from_kA_m(self.max_field_kA_m)
        self.H_range = self.sim.coupling.field_range
        self.nominal_size = np.array(self.rig.design.object.size_m, dtype=float)
        self.render_mode, self.camera, self.width, self.height = render_mode, camera, int(width), int(height)
        lo = np.array([b[1] for b in _OBS_BOUNDS], dtype=np.float32)
        hi = np.array([b[2] for b in _OBS_BOUNDS], dtype=np.float32)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self._obs_lo, self._obs_hi = lo.astype(np.float64), hi.astype(np.float64)
        self._state = np.zeros(len(_OBS_BOUNDS))
        self.action_space = self._make_action_space()
        self.observation_structure = {"tips": 4, "normal_N": 2, "object_pos": 3, "object_vel": 3, "field": 1,
                                      "base_height": 1, "time": 1, "force_limit": 1}
        self._renderer = self._viewer = None
        self._k, self._u, self.params = 0, 0.0, None
        self._frame_geoms = True

    # ------------------------------------------------------------------ construction helpers
    def _init_options(self, extra, max_field_kA_m, frame_skip, schedule, randomization, force_limit_N,
                      reset_noise_scale, force_checks, drop_tol_m, render_mode, width, height):
        if extra:
            raise ParameterError(f"unknown GripperTwin env arguments {sorted(extra)}")
        self.max_field_kA_m = check_range("max_field_kA_m", max_field_kA_m, 0.0, 1e4, lo_open=True, unit="kA/m")
        if int(frame_skip) != frame_skip or not 1 <= frame_skip <= 1000:
            raise ParameterError(f"frame_skip = {frame_skip!r} must be an integer in [1, 1000]")
        self.schedule = _coerce(Schedule, schedule, "schedule")
        self.randomization = _coerce(Randomization, randomization, "randomization")
        self.force_limit_N = check_range("force_limit_N", force_limit_N, 0.0, 10.0, lo_open=True, unit="N")
        self.reset_noise_scale = check_range("reset_noise_scale", reset_noise_scale, 0.0, 0.005, unit="m")
        if int(force_checks) != force_checks or not 1 <= force_checks <= frame_skip:
            raise ParameterError(f"force_checks = {force_checks!r} must be an integer in [1, frame_skip]")
        self.force_checks = int(force_checks)
        self.drop_tol_m = check_range("drop_tol_m", drop_tol_m, 0.0, 0.1, lo_open=True, unit="m")
        if render_mode is not None and render_mode not in type(self).metadata["render_modes"] + ["human"]:
            raise ParameterError(f"render_mode = {render_mode!r}; allowed: None, 'rgb_array', 'human'")
        if render_mode == "human" and not _has_display():
            raise ParameterError("render_mode='human' needs a display (DISPLAY is not set); use 'rgb_array'")
        for n, v in (("width", width), ("height", height)):
            if int(v) != v or not 16 <= v <= 4096:
                raise ParameterError(f"{n} = {v!r} must be an integer in [16, 4096]")

    def _make_action_space(self):
        return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.params = self._draw_params(options or {})
        p = self.params
        self.rig.set_object(p.object_size_m, p.mass_kg, p.friction, shape=p.object_shape)
        ks = 1.0 + p.finger_stiffness_error
        if ks != 1.0 or self._kscale != 1.0:     # back to the calibrated stiffness first (the coupling's values)
            self.sim.coupling.set_field(0.0, force=True)
        self.rig.reset(p.x_offset_m)
        self._kscale = ks
        if ks != 1.0:
            self._scale_fingers()
        self._start_sim_to_real(p)
        self._k, self._u, self._held_steps, self._frame_geoms = 0, 0.0, 0, True
        self._nf = self.rig.normal_forces()
        self._fill_state()
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), {"params": asdict(p), "phase": "wait"}

    def step(self, action):
        u = self._command(action)
        if self._abuf is not None:       # action delay: apply the command of action_delay_steps steps ago
            self._abuf.append(u)
            u = self._abuf.popleft()
        max_nf = self._simulate(u)
        self._fill_state()
        reward, terminated, truncated, info = self._outcome(max_nf)
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, terminated, truncated, info

    def _get_obs(self) -> np.ndarray:
        x = self._state
        if self._perturb:                # sim-to-real: what the controller sees, not what the tests use
            x = x.copy()
            if self._fbuf is not None:   # force-sensor latency
                self._fbuf.append(x[4:6].copy())
                x[4:6] = self._fbuf[0]
            if self._noise_std is not None:
                x += self._noise_rng.normal(0.0, 1.0, x.size) * self._noise_std
        return np.minimum(np.maximum(x, self._obs_lo), self._obs_hi).astype(np.float32)

    def _start_sim_to_real(self, p: EpisodeParams) -> None:
        """Per-episode buffers and generators of the sim-to-real options (all None when they are off)."""
        from collections import deque

        self._rate = self.field_rate
        if p.field_slew_kA_m_s is not None:
            r = p.field_slew_kA_m_s / self.max_field_kA_m
            self._rate = r if self._rate is None else min(self._rate, r)
        self._abuf = deque([0.0] * p.action_delay_steps) if p.action_delay_steps else None
        self._fbuf = deque(maxlen=p.force_latency_steps + 1) if p.force_latency_steps else None
        if self._fbuf is not None:
            self._fbuf.extend([np.zeros(2)] * p.force_latency_steps)   # zero force before the episode
        std = OBS_NOISE_STD * p.obs_noise if np.ndim(p.obs_noise) == 0 else np.asarray(p.obs_noise, dtype=float)
        self._noise_std = std if np.any(std > 0) else None
        self._noise_rng = None
        if self._noise_std is not None:   # its own stream, seeded from np_random (only when noise is on)
            self._noise_rng = np.random.default_rng(int(self.np_random.integers(2 ** 63)))
        self._perturb = self._fbuf is not None or self._noise_std is not None

    def _scale_fingers(self) -> None:
        """Finger parameter error: the coupling's stiffness and (stiffness-proportional) damping × (1 + e)."""
        c, m = self.sim.coupling, self.model
        for F in c.fingers:
            m.jnt_stiffness[c.jid[F]] *= self._kscale
            m.dof_damping[c.dadr[F]] *= self._kscale

    # ------------------------------------------------------------------ pieces of step / reset
    def _fill_state(self) -> None:
        """The observation vector, unclipped (float64), into ``self._state`` (index table: class doc)."""
        rig, x = self.rig, self._state
        c = self._xpos[rig.carriage]
        x[0:4] = (self._site_xpos[rig.tip_sites][:, ::2] - c[::2]).ravel()
        x[4], x[5] = self._nf
        q, v = rig.obj_qadr, rig.obj_dadr
        x[6:9] = self._qpos[q:q + 3] - rig.object0
        x[9:12] = self._qvel[v:v + 3]
        x[12] = self._u
        x[13] = c[2] - rig.base0[2]
        x[14] = self._k / self.n_steps
        x[15] = self.params.force_limit_N

    def _command(self, action) -> float:
        """Field command in [-1, 1] from an action (clipped; NaN raises)."""
        a = np.asarray(action, dtype=np.float64)
        if a.size != 1:
            raise ParameterError(f"action must have 1 element (the field command), got shape {np.shape(action)}")
        u = float(a.reshape(-1)[0])
        if u != u:
            raise ParameterError("action is NaN: the field command must be a number in [-1, 1]")
        return -1.0 if u < -1.0 else (1.0 if u > 1.0 else u)

    def _simulate(self, u: float) -> float:
        """Apply field u for one step (base moving on schedule); returns the largest sampled normal force."""
        rig = self.rig
        if self._rate is not None:   # slew-rate limited field driver (field_rate, field_slew_kA_m_s)
            step = self._rate * self.dt
            u = min(max(u, self._u - step), self._u + step)
        self._u = u
        H = min(max(u * self.H_max * (1.0 + self.params.field_error), self.H_range[0]), self.H_range[1])
        if self.sim.set_field(H) and self._kscale != 1.0:
            self._scale_fingers()
        plan = self._plan[self._k] if self._k < self.n_steps else self._plan_rest
        max_nf, m, d, ctrl, lift, clock, spent = 0.0, self.model, self.data, self._ctrl, rig.lift, time.perf_counter, 0.0
        step, forces = mujoco.mj_step, rig.normal_forces
        for n, v in plan:               # force-check chunks: steps, commanded base velocity (m/s)
            ctrl[lift] = v
            t0 = clock()
            step(m, d, nstep=n)
            spent += clock() - t0
            nf = forces()
            max_nf = max(max_nf, *nf)
        rig.mj_time_s += spent
        self._mocap_pos[rig.mocap, 2] = rig.base0[2] + self._h_end[min(self._k, self.n_steps - 1), -1]
        self._nf = nf
        self._k += 1
        return max_nf

    def _outcome(self, max_nf: float):
        """Reward, terminated, truncated, info after a step (see the class doc, Rewards and Episode End)."""
        x, w, u = self._state, self.weights, self._u
        phase = self._phase_of_step[min(self._k, self.n_steps) - 1]
        z, rise = x[8], x[13]
        slip = rise - z
        held = bool(rise > 0.005 and slip < 0.005)
        crushed = bool(max_nf > self.params.force_limit_N)
        dropped = bool((phase in ("lift", "hold", "lower") and slip > self.drop_tol_m) or z < -0.02)
        unstable = bool(self.data.warning[self._badqacc].number > 0)
        terminated = crushed or dropped or unstable
        truncated = (not terminated) and self._k >= self.n_steps
        released = bool(phase == "release" and max(self._nf) < 0.01 and abs(z) < 0.003
                        and x[9] * x[9] + x[10] * x[10] + x[11] * x[11] < 0.0025)
        self._held_steps += held
        terms = {"reward_hold": w["hold"] * held, "reward_field": -w["field"] * u * u,
                 "reward_release": w["release"] * released + w["bonus"] * (released and truncated),
                 "reward_crush": -w["crush"] * crushed, "reward_drop": -w["drop"] * dropped}
        if w["grip"]:   # optional shaping: both fingers press, below 80 % of the limit, before the lift
            lo, hi = GRIP_BAND_N, 0.8 * self.params.force_limit_N
            terms["reward_grip"] = w["grip"] * bool(phase == "wait" and all(lo < f < hi for f in self._nf))
        info = {**terms, "phase": phase, "normal_N": np.array(self._nf), "max_normal_N": max_nf, "held": held,
                "crushed": crushed, "dropped": dropped, "released": released, "sim_unstable": unstable,
                "field_kA_m": self.sim.scales.field_to_kA_m(self.sim.H)}
        if terminated or truncated:
            info["is_success"] = bool(released and self._held_steps > 0)
            info["params"] = asdict(self.params)
        return float(sum(terms.values())), terminated, truncated, info

    def _draw_params(self, options: dict) -> EpisodeParams:
        bad = set(options) - set(RESET_OPTIONS)
        if bad:
            raise ParameterError(f"unknown reset options {sorted(bad)}; allowed: {', '.join(RESET_OPTIONS)}")
        r, rng = self.randomization, self.np_random
        draws = {k: float(rng.uniform(*getattr(r, k))) for k in
                 ("object_scale", "mass_kg", "friction", "field_error", "force_limit_N")}
        x_off = float(rng.uniform(-self.reset_noise_scale, self.reset_noise_scale))
        randomize = options.get("randomize", self.randomize)
        real = {**self.sim_to_real, **(r.draw_sim_to_real(rng) if randomize else {})}
        real = {k: check_sim_to_real(k, options.get(k, v)) for k, v in real.items()}
        ob = self.rig.design.object
        v = draws if randomize else \
            {"object_scale": 1.0, "mass_kg": ob.mass_kg, "friction": ob.friction, "field_error": 0.0,
             "force_limit_N": self.force_limit_N}
        v = {**v, **{k: options[k] for k in v if k in options}}
        scale = check_range("object_scale", v["object_scale"], 0.3, 1.0)
        size = options.get("object_size_m")
        size = self.nominal_size * scale if size is None else np.asarray(size, dtype=float).reshape(-1)
        if size.shape != self.nominal_size.shape or np.any(size > self.nominal_size * (1 + 1e-9)) or np.any(size <= 0):
            raise ParameterError(f"object_size_m = {size.tolist()}: needs {self.nominal_size.size} values in "
                                 f"(0, nominal {self.nominal_size.tolist()}] m (the gap is resolved for the nominal object)")
        return EpisodeParams(object_size_m=tuple(float(s) for s in size),
                             mass_kg=check_range("mass_kg", v["mass_kg"], 1e-5, 1.0, unit="kg"),
                             friction=check_range("friction", v["friction"], 0.0, 10.0),
                             field_error=check_range("field_error", v["field_error"], -0.9, 0.9),
                             force_limit_N=check_range("force_limit_N", v["force_limit_N"], 0.0, 10.0, lo_open=True,
                                                       unit="N"),
                             x_offset_m=check_range("x_offset_m", options.get("x_offset_m", x_off), -0.005, 0.005,
                                                    unit="m"), **real)

    # ------------------------------------------------------------------ state (replay, branching)
    _MODEL_FIELDS = ("geom_type", "geom_quat", "qpos_spring", "jnt_stiffness", "dof_damping", "geom_size", "geom_rbound", "geom_aabb",
                     "geom_pos", "geom_friction", "body_mass", "body_inertia", "body_ipos", "body_iquat")
    _ENV_FIELDS = ("_k", "_u", "_held_steps", "_frame_geoms", "_kscale", "_rate", "_perturb", "_noise_std")

    def get_state(self) -> dict:
        """The complete state after the last ``reset``/``step``, as a dict of copies (see :meth:`set_state`).

        MuJoCo's full physics state (``mj_getState(mjSTATE_INTEGRATION)``: time, qpos, qvel, act, warm start,
        ctrl, mocap, equality flags, …) and its warning counters; the model fields that reset and the field
        coupling write (the fingers' rest angles, stiffness and damping, the object's size, mass, inertia,
        friction, the table's height); the applied field; the env's own variables (step count, hence phase and
        time, applied command, held-step count, last normal forces, the observation vector, the episode's
        :class:`EpisodeParams`) and the state of ``self.np_random``."""
        if self.params is None:
            raise ParameterError("get_state() before reset(): the env has no episode yet")
        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        phys = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, phys, spec)
        return {"physics": phys, "warning_number": np.array([w.number for w in d.warning]),
                "model": {f: getattr(m, f).copy() for f in self._MODEL_FIELDS if hasattr(m, f)},
                "field_H": self.sim.H, "half_z": self.rig.half_z, "shape": self.rig.shape,
                "env": {f: getattr(self, f) for f in self._ENV_FIELDS},
                "normal_N": list(self._nf), "obs_state": self._state.copy(), "params": self.params,
                "rng": copy.deepcopy(self.np_random.bit_generator.state),
                "extra": self._extra_state()}

    def set_state(self, state: dict) -> None:
        """Restore a :meth:`get_state` snapshot: the following steps with the same actions reproduce the original
        trajectory bit for bit (observations, rewards, info), and later resets draw the same episodes."""
        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        try:
            phys = np.asarray(state["physics"], dtype=np.float64)
            model = state["model"]
        except (TypeError, KeyError) as e:
            raise ParameterError(f"set_state: not a GraspEnv.get_state() snapshot (missing {e})") from None
        if phys.shape != (mujoco.mj_stateSize(m, spec),):
            raise ParameterError(f"set_state: physics state has {phys.size} values, this model needs "
                                 f"{mujoco.mj_stateSize(m, spec)} (a snapshot of another env?)")
        self.sim.coupling.set_field(float(state["field_H"]), force=True)
        for f, v in model.items():
            getattr(m, f)[...] = v
        self.rig.half_z, self.rig.shape = state["half_z"], state["shape"]
        mujoco.mj_setState(m, d, phys, spec)
        mujoco.mj_forward(m, d)
        for w, n in zip(d.warning, state["warning_number"]):
            w.number = int(n)
        for f, v in state["env"].items():
            setattr(self, f, v)
        self._nf = list(state["normal_N"])
        self._state[:] = state["obs_state"]
        self.params = state["params"]
        self.np_random.bit_generator.state = copy.deepcopy(state["rng"])
        self._set_extra_state(state.get("extra", {}))

    def _extra_state(self) -> dict:
        """The sim-to-real buffers and noise generator (copies)."""
        return copy.deepcopy({"fbuf": self._fbuf, "abuf": self._abuf, "noise_rng": self._noise_rng})

    def _set_extra_state(self, extra: dict) -> None:
        extra = copy.deepcopy(extra)
        self._fbuf, self._abuf, self._noise_rng = extra["fbuf"], extra["abuf"], extra["noise_rng"]

    @property
    def mj_time_s(self) -> float:
        """Wall time spent inside ``mj_step`` since construction (s); for the overhead benchmark."""
        return self.rig.mj_time_s

    # ------------------------------------------------------------------ rendering, replay, close
    def render(self):
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                from ..sim.render import ensure_offscreen_gl

                ensure_offscreen_gl()
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            self._renderer.update_scene(self.data, camera=self.camera)
            return self._renderer.render().copy()
        if self.render_mode == "human":
            if self._viewer is None:
                from mujoco import viewer   # not ``import mujoco.viewer``: that would make ``mujoco`` local here

                self._viewer = viewer.launch_passive(self.model, self.data)
            self._viewer.sync()
        return None

    def sim_frame(self) -> dict:
        """The current state for :class:`gripper_twin.replay.sim.RecordEpisode` (geoms on the first frame)."""
        from ..replay.sim import mujoco_frame

        scalars = {"gripper/field_kA_m": self.sim.scales.field_to_kA_m(self.sim.H),
                   **{f"gripper/normal_N/{F}": float(f) for F, f in zip(self.rig.fingers, self._nf)},
                   "gripper/base_height_m": self.rig.base_rise()}
        frame = mujoco_frame(self.model, self.data, scalars=scalars, geoms=self._frame_geoms)
        self._frame_geoms = False
        return frame

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


class GraspSwitchEnv(GraspEnv):
    """``GripperTwin/GraspSwitch-v0``: :class:`GraspEnv` with a switched field.

    ## Action Space
    `Discrete(3)`:

    | Num | Action                                                   | Field (kA/m)                          |
    |-----|----------------------------------------------------------|---------------------------------------|
    | 0   | off                                                      | 0                                     |
    | 1   | on: closes the fingers                                   | +`switch_field` × `max_field_kA_m`    |
    | 2   | reversed: opens them beyond the programmed shape         | −`switch_field` × `max_field_kA_m`    |

    `switch_field` (default 0.6, i.e. 90 kA/m, the paper's grip field) is an extra argument. The field driver is
    slew-rate limited, `field_rate` = 3 /s by default (0 → on in 0.2 s): switched on at once, the fingers slam
    onto the object and the contact force peaks at 3–4.5 N, which crushes every object of the default
    randomisation. Holding a force between the levels therefore means switching on and off. Observation entry 12
    is the driver's output. An action that is not 0, 1 or 2 raises ParameterError.
    Everything else (observations, rewards, episode end, arguments) is as in :class:`GraspEnv`.

    ## Version History
    * v0: initial version.
    """

    def __init__(self, switch_field: float = 0.6, field_rate: float | None = 3.0, **kwargs):
        self.switch_field = check_range("switch_field", switch_field, 0.0, 1.0, lo_open=True)
        super().__init__(field_rate=field_rate, **kwargs)
        self._ezpickle_kwargs = {**self._ezpickle_kwargs, "switch_field": switch_field}

    def _make_action_space(self):
        return spaces.Discrete(3)

    def _command(self, action) -> float:
        a = np.asarray(action).reshape(-1)
        if a.size != 1 or not np.isfinite(a.astype(float)[0]) or float(a[0]) not in (0.0, 1.0, 2.0):
            raise ParameterError(f"action = {action!r}: GraspSwitch-v0 takes 0 (off), 1 (on) or 2 (reversed)")
        return (0.0, self.switch_field, -self.switch_field)[int(a[0])]


def _coerce(cls, value, name):
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if isinstance(value, dict):
        allowed = {f.name for f in fields(cls)}
        bad = set(value) - allowed
        if bad:
            raise ParameterError(f"unknown {name} keys {sorted(bad)}; allowed: {sorted(allowed)}")
        return replace(cls(), **value)
    raise ParameterError(f"{name} must be a {cls.__name__} or a dict, got {type(value).__name__}")


def default_design():
    """The paper's gripper with a 2 mm fingertip clearance around the nominal object (20 mm box, 10 g)."""
    from ..sim.design import GripperDesign

    return GripperDesign(clearance_m=2e-3, table=True)


def _design_from_scene(scene):
    """The design for ``scene=`` (see the Arguments table)."""
    from pathlib import Path

    if scene is None:
        return default_design()
    p = Path(scene)
    if not p.is_file():
        raise ParameterError(f"scene {str(p)!r} does not exist")
    suffix = p.suffix.lower()
    if suffix == ".json":
        from ..sim.design import load_design

        d = load_design(p)
    elif suffix == ".toml":
        try:
            from ..scenes import load_scene, scene_design
        except ImportError as e:
            raise ParameterError(f"scene {str(p)!r}: the scene module is not available ({e})") from None
        d = scene_design(load_scene(p))
    else:
        raise ParameterError(f"scene {str(p)!r}: expected a scene file (.toml, gripper_twin.scenes) or a gripper "
                             "design (.json)")
    if d.object is None:
        raise ParameterError(f"scene {str(p)!r} has no object to grasp")
    return d.replace(table=True)
