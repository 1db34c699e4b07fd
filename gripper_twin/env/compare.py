"""Paired comparison of two policies' success on the same episodes (same seeds, so the same objects).

With per-episode successes a_i, b_i ∈ {0, 1} on N common seeds, the difference of success rates is
d = mean(D_i), D_i = a_i − b_i ∈ {−1, 0, 1}. Only the discordant episodes (n_ab: a succeeds and b fails,
n_ba: the reverse) carry information about d; its standard error is the sample one of the mean of D,
SE = sqrt(((n_ab + n_ba)/N − d²) / N) (the normal approximation behind McNemar's test). Pairing removes the
episode-to-episode variance both policies share (an infeasible draw fails for both), so the paired SE is
smaller than that of two independent samples, sqrt(p_a(1 − p_a)/N + p_b(1 − p_b)/N).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError


@dataclass(frozen=True)
class PairedDifference:
    n: int
    a_successes: int
    b_successes: int
    a_only: int       # episodes a succeeds and b fails
    b_only: int

    @property
    def difference(self) -> float:
        """Success rate of a minus that of b (fraction, not points)."""
        return (self.a_only - self.b_only) / self.n

    @property
    def standard_error(self) -> float:
        d = self.difference
        return math.sqrt(max((self.a_only + self.b_only) / self.n - d * d, 0.0) / self.n)

    def lower_bound(self, z: float = 1.645) -> float:
        """One-sided lower confidence bound of the difference (z = 1.645: 95 %, normal approximation)."""
        return self.difference - z * self.standard_error

    def upper_bound(self, z: float = 1.645) -> float:
        return self.difference + z * self.standard_error

    def to_dict(self) -> dict:
        return {"episodes": self.n, "a_successes": self.a_successes, "b_successes": self.b_successes,
                "a_only": self.a_only, "b_only": self.b_only, "difference": self.difference,
                "standard_error": self.standard_error, "lower_95": self.lower_bound(), "upper_95": self.upper_bound()}


def paired_difference(a_flags, b_flags) -> PairedDifference:
    """From per-episode success flags of two policies on the same seeds, in the same order
    (:attr:`gripper_twin.env.baselines.EvalResult.success_flags`)."""
    a, b = [bool(x) for x in a_flags], [bool(x) for x in b_flags]
    if len(a) != len(b) or not a:
        raise ParameterError(f"paired comparison needs the same, non-zero number of episodes; got {len(a)} and {len(b)}")
    return PairedDifference(n=len(a), a_successes=sum(a), b_successes=sum(b),
                            a_only=sum(x and not y for x, y in zip(a, b)),
                            b_only=sum(y and not x for x, y in zip(a, b)))
