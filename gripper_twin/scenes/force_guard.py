"""Force guard of the scene phases: keep a finger's normal force below ``force_limit_N`` by lowering the field.

Rule, applied at every physics step to F = the largest finger normal force (N) and the field H (kA/m):

1. **Ramp stop.** A phase with ``force_limit_N`` raises its field only while F ≤ ``trigger``·limit. The first
   physics step above it sets the field back to the value before the current control step's increment and
   *arms* the guard with that limit. (Checked only at the control steps, a ramp overshoots by what the force
   gains in one control step: 0.019 N per 5 ms at 400 kA/m/s in ``envs/fragile_object.toml``, more than the
   5 % margin of a 0.3 N limit.)
2. **Correction.** While armed, F > ``trigger``·limit scales the field by ``target``·limit / F, then waits
   ``cooldown_s`` for the fingers to respond before it may correct again. The grip force grows about in
   proportion to the field above first contact, F ≈ k·(H − H_c) with H_c ≥ 0, so scaling H by r < 1 scales F
   by at most r: a correction does not leave the force above its aim.
3. **Carry-over.** The armed guard keeps protecting the object in the following phases (e.g. while the object
   settles into the fingertips when its placement weld is released), until a phase sets a field or a limit of
   its own.

What the guard cannot follow is a force step faster than the fingers respond (the weld switched off within
one physics step): scenes release it softly (``release_s``, :class:`gripper_twin.scenes.run.WeldRelease`).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ForceGuard:
    dt: float                        # physics time step (s)
    trigger: float = 0.95            # act above this fraction of the limit
    target: float = 0.90             # aim at this fraction of the limit
    cooldown_s: float = 0.025        # time between corrections (s)
    limit_N: float | None = None     # armed with this limit (None: disarmed)
    took_over: bool = False          # the guard set the field in the current phase: the phase no longer drives it
    _wait: int = 0                   # physics steps until the next correction may act
    _F_corrected: float = 0.0        # the force at the last correction (N)

    def _cooldown_steps(self) -> int:
        return max(1, round(self.cooldown_s / self.dt))

    def start_phase(self, sets_field: bool, limit_N: float | None) -> None:
        """A new phase: one with a limit of its own arms the guard with it; one that sets a field without a
        limit ends the carried-over guard (rule 3)."""
        if sets_field or limit_N is not None:
            self.limit_N = limit_N
        self.took_over = False

    def observe(self, force_N: float, H_kA_m: float, H_before_kA_m: float) -> float | None:
        """The field (kA/m) to apply after a physics step that ended at ``force_N`` with the field ``H_kA_m``
        (``H_before_kA_m`` before the current control step), or None to leave the field as it is."""
        new = None
        if self.limit_N is not None and force_N > self.trigger * self.limit_N:
            if not self.took_over:                                                 # rule 1: stop the ramp
                new = min(H_before_kA_m, H_kA_m)
            elif self._wait <= 0 or force_N > self._F_corrected:                  # rule 2
                new = H_kA_m * self.target * self.limit_N / force_N
        if new is not None:
            self._wait, self._F_corrected = self._cooldown_steps(), force_N
        self._wait -= 1
        self.took_over = self.took_over or new is not None
        return new
