"""Force guard of the scene phases: keep a finger's normal force below ``force_limit_N`` by lowering the field.

Rule, applied at every physics step to F = the largest finger normal force (N) and the field H (kA/m):

0. **Look-ahead.** Before a control step raises the field from H to H', :meth:`ForceGuard.allows` extrapolates
   the force with the smaller of the gains per kA/m the last two control steps' field changes produced,
   F' = F + min(ΔF/ΔH)·(H' − H) (the smaller one: the step of first contact gains an impact, not a slope);
   above ``trigger``·limit the ramp stops at H (as in rule 1). With a contact
   that answers a field increment within one physics step (time constant one step), the force gains an
   increment's worth in that first step, before rule 1 can act: 0.284 → 0.302 N at 36 → 38 kA/m in
   ``envs/fragile_object.toml`` without this rule.
1. **Ramp stop.** A phase with ``force_limit_N`` arms the guard with its limit. It raises its field only while
   F ≤ ``trigger``·limit; the first physics step above it sets the field back to the value before the current
   control step's increment, and from then on the phase no longer drives the field. (Checked only at the
   control steps, a ramp overshoots by what the force gains in one control step: 0.019 N per 5 ms at
   400 kA/m/s in ``envs/fragile_object.toml``, more than the 5 % margin of a 0.3 N limit.)
2. **Correction.** After that, F > ``trigger``·limit scales the field by ``target``·limit / F. The grip force
   grows about in proportion to the field above first contact, F ≈ k·(H − H_c) with H_c ≥ 0, so scaling H by
   r < 1 scales F by at most r: a correction does not leave the force above its aim. The guard then waits
   ``cooldown_s`` for the fingers to respond before it corrects again, unless the force rises above the one
   it last corrected or, rising at its last step's rate, would pass the limit in the next step: an object that moves under the field (squeezed up into the fingertips once its
   placement weld is released) can push the force up while the field goes down.
3. **Carry-over.** The guard keeps protecting the object in the following phases until one sets a field
   without a limit (a phase with a limit of its own re-arms it with that limit).

What no field controller can follow is a force step faster than the fingers respond: the weld switched off
within one physics step (0.269 -> 0.284 N in the fragile scene; released over 50 ms, the force gains 0.0008 N
in that step and peaks at 0.277 N). Scenes release it softly (``release_s``,
:class:`gripper_twin.scenes.run.WeldRelease`). Nor can it undo the impact of fingers that close fast: the
approach must be slow enough that first contact stays below the limit (e.g. a 0.1 s ramp to 120 kA/m hits the
fragile scene's sphere with 0.35 N).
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
    _F_last: float = 0.0             # the force after the last physics step (N)
    _at_allows: tuple | None = None  # (F, H) when the last control step began
    _slopes: tuple = (0.0, 0.0)      # force gained per kA/m by the last two control steps' field changes (N m/kA)

    def _cooldown_steps(self) -> int:
        return max(1, round(self.cooldown_s / self.dt))

    def start_phase(self, sets_field: bool, limit_N: float | None) -> None:
        """A new phase: one with a limit of its own arms the guard with it; one that sets a field without a
        limit ends the carried-over guard (rule 3)."""
        if sets_field or limit_N is not None:
            self.limit_N = limit_N
        self.took_over = False

    def allows(self, H_next_kA_m: float, H_kA_m: float) -> bool:
        """Rule 0: may the phase move the field from ``H_kA_m`` to ``H_next_kA_m`` at the next control step?
        Refusing takes over (the phase no longer drives the field)."""
        prev, self._at_allows = self._at_allows, (self._F_last, H_kA_m)
        if prev is not None and H_kA_m != prev[1]:
            self._slopes = (self._slopes[1], (self._F_last - prev[0]) / (H_kA_m - prev[1]))
        if self.limit_N is None or self.took_over:
            return not self.took_over
        if self._F_last + min(self._slopes) * (H_next_kA_m - H_kA_m) > self.trigger * self.limit_N:
            self.took_over = True
            return False
        return True

    def observe(self, force_N: float, H_kA_m: float, H_before_kA_m: float) -> float | None:
        """The field (kA/m) to apply after a physics step that ended at ``force_N`` with the field ``H_kA_m``
        (``H_before_kA_m`` before the current control step), or None to leave the field as it is."""
        new = None
        F_prev, self._F_last = self._F_last, force_N
        if self.limit_N is not None and force_N > self.trigger * self.limit_N:
            if not self.took_over:                                                 # rule 1: stop the ramp
                new = min(H_before_kA_m, H_kA_m)
            elif (self._wait <= 0 or force_N > self._F_corrected                  # rule 2
                  or 2.0 * force_N - F_prev > self.limit_N):   # at this rate the next step would pass the limit
                new = H_kA_m * self.target * self.limit_N / force_N
        if new is not None:
            self._wait, self._F_corrected = self._cooldown_steps(), force_N
        self._wait -= 1
        self.took_over = self.took_over or new is not None
        return new
