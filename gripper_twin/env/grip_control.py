"""A field-holding grip controller with slip feedback on the field (observations only): :class:`GripController`.

The force-regulating controllers (:class:`~.baselines.ScriptedController`, :class:`~.baselines.SlipController`)
keep the normal force at a target through the lift. Two things the held-out failures showed (README,
Gymnasium environment): when the weight comes onto the fingers at lift-off the normal force of a firmly held
object *rises* (a heavy one: up to ≈ 1.6× within one 20 ms step), and a regulator that pulls the field back
then loosens the grip; and once an object slides, its lag grows from 0.7 mm to 4 mm in three steps, far faster
than a ratcheted force target reaches the field through an integral force loop. So this controller

1. *closes* (wait phase) as the scripted one: the command rises at ``approach_rate`` (from ``preclose``)
   until contact, then integral force regulation to ``fraction`` × the force limit, F the larger normal force
   (entries 4, 5; with ``offset_N`` > 0 the target is min(``fraction``·F_lim + ``offset_N``, ``cap``·F_lim):
   the grip an object needs, m g/(2μ), is absolute, the crush margin relative). It notes the command u_c at first contact (F ≥ ``contact_N``) and (u_w, F_w) at the end
   of the wait phase;
2. from the lift on (base above ``lifted_m``), *holds the field* and reacts to two events only:

   - slip: s = (base height) − (object height) (entries 13, 8, m), low-pass filtered with ``smooth``; each
     time s_f exceeds its largest value so far (and ``s0``), the command rises by ``slip_gain`` × the excess
     (at most ``max_boost`` per step): the reaction goes to the field directly, not through a force target,
     and a lag that stays (the fingers' elastic sag under the weight) is answered once;
   - force: above ``guard`` × the limit the command falls, u ← u − k_g·(F/F_lim − guard) per step;
   - ceiling: u ≤ u_w + (u_w − u_c)·(``ceiling``·F_lim/F_w − 1), the closing line (force linear in the
     command beyond contact) extrapolated to ``ceiling`` × the limit;

3. *releases* (reversed field ``release_command``) at the release phase, or during lowering once the object
   is predicted within ``touchdown_m`` of its rest height 1.5 steps ahead (as the scripted controller), or
   earlier by the time the field needs to open: n = d + ⌈(a − ``release_open``·u_c)/r⌉ steps, a the applied
   command (entry 12), d the action delay and r the field's slew limit per step, both identified online
   from entry 12 (d: the steps before the first command shows; r: the largest step the driver made while
   the command asked for more; ``release_slew`` while no limit was seen). It releases when the base,
   n steps ahead on the rig's schedule, minus the current lag is below ``touchdown_m``. Without this, a
   delayed, slew-limited field was still gripping when the object met the table, and the base pushing it
   down crushed it (the sim-to-real crushes in lowering of the README).

Its constants were chosen by hand on training seeds (< 10⁶), nominal and with the sim-to-real options on
(``models/grasp_grip``, provenance in its README); :func:`load_grip_controller` reads them.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from ..errors import ParameterError, check_range
from ..io import atomic_write_text
from .baselines import OBS_BASE, OBS_FIELD, OBS_LIMIT, OBS_OBJECT_VZ, OBS_OBJECT_Z, OBS_TIME

_MAX_DELAY = 10      # steps: a longer action delay is taken as 10 in the release timing


@dataclass(frozen=True)
class GripParams:
    """The controller's constants (units in the module doc; ranges checked by :meth:`check`)."""

    fraction: float = 0.55          # closing force target, × the force limit
    preclose: float = 0.0           # command before contact starts here (no contact below it)
    approach_rate: float = 1.5      # 1/s: command rise before contact
    gain: float = 6.0               # 1/(N s): integral force gain while closing
    slip_gain: float = 100.0        # command per m of filtered slip beyond s0, per step
    s0: float = 3e-4                # m
    smooth: float = 0.5             # slip low-pass weight per step
    guard: float = 0.85             # × the force limit
    guard_gain: float = 1.0         # command per unit force ratio above guard, per step
    lifted_m: float = 1e-3          # base height from which slip is read (m)
    max_boost: float = 1.0          # largest slip-driven command rise per step
    ceiling: float = 1.3            # field ceiling: the command predicted to press with ceiling × the limit
    contact_N: float = 0.05         # force that marks first contact (N)
    release_command: float = -0.3
    touchdown_m: float = 3e-3
    release_slew: float = 2.0       # field change per step assumed at release while no slew limit was seen
    release_open: float = 1.0       # the grip counts as open below release_open × the command at first contact
    offset_N: float = 0.0           # closing force target min(fraction × limit + offset_N, cap × limit) (N)
    cap: float = 0.95               # × the force limit

    RANGES = {"fraction": (0.05, 0.95), "preclose": (0.0, 0.5), "approach_rate": (0.1, 50.0), "gain": (0.0, 100.0),
              "slip_gain": (0.0, 1e4), "s0": (0.0, 0.01), "smooth": (0.01, 1.0), "guard": (0.1, 1.0),
              "guard_gain": (0.0, 10.0), "ceiling": (0.1, 5.0), "max_boost": (0.0, 1.0), "contact_N": (0.0, 1.0), "lifted_m": (0.0, 0.03), "release_command": (-1.0, 0.0),
              "touchdown_m": (0.0, 0.01), "release_slew": (0.01, 2.0), "release_open": (0.0, 1.5),
              "offset_N": (0.0, 2.0), "cap": (0.05, 0.95)}

    def check(self) -> "GripParams":
        for f in fields(self):
            lo, hi = self.RANGES[f.name]
            check_range(f"grip controller {f.name}", getattr(self, f.name), lo, hi)
        return self


class GripController:
    """The grip controller of the module doc (policy protocol: ``reset(env, seed)``, ``__call__(obs)``)."""

    def __init__(self, params: GripParams | None = None, **kw):
        p = params if params is not None else GripParams()
        if kw:
            bad = set(kw) - {f.name for f in fields(GripParams)}
            if bad:
                raise ParameterError(f"unknown grip controller constants {sorted(bad)}")
            p = GripParams(**{**asdict(p), **kw})
        self.p = p.check()
        self.discrete = False

    def reset(self, env, seed=None):
        env = env.unwrapped
        if not hasattr(env.action_space, "low"):
            raise ParameterError("the grip controller drives the continuous env GripperTwin/Grasp-v0")
        self.dt = env.dt
        sch = env.schedule
        self.t_lift = sch.edges[0] / sch.duration
        self.t_lower = sch.edges[2] / sch.duration
        self.t_release = sch.edges[3] / sch.duration
        self.u, self.slip = 0.0, 0.0
        self.u_contact, self.u_max, self.F_close, self.u_close = None, 1.0, 0.0, 0.0
        self.closing, self.s_peak = True, 0.0
        self.n_steps = max(1, int(round(sch.duration / self.dt)))
        self.height = sch.height
        self.sent = []                   # commands sent, per step
        self.delay, self.slew = None, None   # estimated action delay (steps), field slew limit (per step)
        self.a_prev = 0.0                # applied field command of the step before the last (entry 12)

    def _identify(self, a: float) -> None:
        """Action delay and slew limit from the applied command ``a`` (entry 12, exact) of the last step."""
        k = len(self.sent) - 1           # a was applied in step k
        if k < 0:
            return
        if self.delay is None:           # the first command is > 0: the applied one stays 0 for `delay` steps
            if abs(a) > 1e-7 or k >= _MAX_DELAY:
                self.delay = k
        if self.delay is not None and k - self.delay >= 0:
            target, step = self.sent[k - self.delay], abs(a - self.a_prev)
            if abs(target - self.a_prev) > step + 1e-4 and step > 1e-4:     # the driver could not follow
                self.slew = step if self.slew is None else max(self.slew, step)
        self.a_prev = a

    def _release_now(self, t: float, a: float, lag: float) -> bool:
        """Lowering: release when the object is predicted within ``touchdown_m`` of the table by the time the
        applied field (delayed, slew-limited) falls from ``a`` to ``release_open`` × the contact command."""
        p = self.p
        u_open = p.release_open * (self.u_contact if self.u_contact is not None else 0.0)
        rate = self.slew if self.slew is not None else p.release_slew
        n = (self.delay or 0) + int(np.ceil(max(a - u_open, 0.0) / rate - 1e-9))
        k = int(round(t * self.n_steps))
        return self.height((k + n) * self.dt) - lag < p.touchdown_m

    def __call__(self, obs):
        p = self.p
        F = float(max(obs[4], obs[5]))
        limit = max(float(obs[OBS_LIMIT]), 1e-6)
        t = float(obs[OBS_TIME])
        z_next = float(obs[OBS_OBJECT_Z]) + 1.5 * float(obs[OBS_OBJECT_VZ]) * self.dt
        base = float(obs[OBS_BASE])
        a = float(obs[OBS_FIELD])
        self._identify(a)
        if t >= self.t_release - 1e-6 or (t >= self.t_lower and (
                z_next < p.touchdown_m or self._release_now(t, a, base - float(obs[OBS_OBJECT_Z])))):
            self.u = p.release_command
        elif t < self.t_lift - 1e-6 or base <= p.lifted_m:
            if self.u_contact is None and F >= p.contact_N:
                self.u_contact = self.u
            if F < 0.02:
                self.u = max(self.u + p.approach_rate * self.dt, p.preclose)
            else:
                self.u += p.gain * (min(p.fraction * limit + p.offset_N, p.cap * limit) - F) * self.dt
            if t < self.t_lift - 1e-6:
                self.F_close, self.u_close = F, self.u
        else:
            if self.closing:     # field ceiling from the closing phase's force-vs-command line
                self.closing = False
                Fc, uc = self.F_close, self.u_close
                if self.u_contact is not None and Fc > p.contact_N and uc > self.u_contact:
                    self.u_max = uc + (uc - self.u_contact) * (p.ceiling * limit / Fc - 1.0)
            self.slip += p.smooth * (base - float(obs[OBS_OBJECT_Z]) - self.slip)
            ref = max(self.s_peak, p.s0)
            if self.slip > ref:      # new slip beyond the largest so far: more field, in proportion
                self.u += min(p.slip_gain * (self.slip - ref), p.max_boost)
                self.s_peak = self.slip
            r = F / limit
            if r > p.guard:
                self.u -= p.guard_gain * (r - p.guard)
            self.u = min(self.u, self.u_max)
        self.u = float(np.clip(self.u, -1.0, 1.0))
        self.sent.append(self.u)
        return np.array([self.u], dtype=np.float32)


def save_grip_controller(path, params: GripParams, meta=None) -> Path:
    """Write the constants (and provenance ``meta``) as JSON, atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps({"kind": "grip_controller", "params": asdict(params), "meta": meta or {}},
                                       indent=1))
    return path


def load_grip_controller(path) -> GripController:
    """A :class:`GripController` from a file written by :func:`save_grip_controller`."""
    try:
        d = json.loads(Path(path).read_text())
        if d.get("kind") != "grip_controller":
            raise ValueError("not a grip controller file")
        return GripController(GripParams(**d["params"]))
    except (OSError, ValueError, TypeError, KeyError) as e:
        raise ParameterError(f"{str(path)!r} is not a grip controller file (models/grasp_grip/controller.json): {e}") \
            from None
