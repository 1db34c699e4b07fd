"""Errors raised at the project's public boundaries.

Bad input: :class:`ParameterError` (a ``ValueError``). Run-time failures of valid input: :class:`ConvergenceError`
(the FE Newton solver) and :class:`SimulationError` (MuJoCo), both ``RuntimeError``.
"""
from __future__ import annotations


class ParameterError(ValueError):
    """A user-supplied parameter is outside its allowed range.

    The message always names the parameter, the value given and the allowed range.
    """


def range_text(lo=None, hi=None, lo_open=False, hi_open=False) -> str:
    """Interval notation: ``[0, 1)``, ``(0, inf)``."""
    left = "(" if lo_open or lo is None else "["
    right = ")" if hi_open or hi is None else "]"
    return f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"


def check_range(name: str, value, lo=None, hi=None, *, lo_open=False, hi_open=False, unit: str = "",
                strict: bool = False):
    """Raise :class:`ParameterError` unless ``lo <= value <= hi`` (open ends on request).

    Returns ``float(value)`` so that callers can validate and convert in one line. ``strict``: only int and
    float are numbers (a string such as "50" or a bool from a file is refused, not converted).
    """
    rng = range_text(lo, hi, lo_open, hi_open)
    u = f" {unit}" if unit else ""
    try:
        if strict and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise TypeError
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number in the allowed range {rng}{u}, got {value!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise ParameterError(f"{name} must be a finite number in the allowed range {rng}{u}, got {value!r}")
    lo_ok = lo is None or (v > lo if lo_open else v >= lo)
    hi_ok = hi is None or (v < hi if hi_open else v <= hi)
    if not (lo_ok and hi_ok):
        raise ParameterError(f"{name} = {value!r}{u} is outside the allowed range {rng}{u}")
    return v


class SimulationError(RuntimeError):
    """A simulation failed at run time although its input was valid: MuJoCo went unstable (bad acceleration,
    a non-finite state; MuJoCo would silently reset the data and start over). Not bad input: the CLI maps it,
    like :class:`ConvergenceError`, to exit status 1, :class:`ParameterError` to 2."""


class ConvergenceError(RuntimeError):
    """Newton's method failed even after cutting the load step.

    Attributes
    ----------
    stage : str            name of the load segment
    step : int             global step index (0-based) that failed
    load : dict            the load state (H, Theta, ...) that was being reached
    residual_history : list[float]  residual norms of the last attempt
    reason : str           short cause ("max iterations", "inverted element", ...)
    where : tuple | None   (x, y) in h of the offending element, when known
    """

    def __init__(self, message, *, stage="", step=-1, load=None, residual_history=(), reason="", where=None):
        super().__init__(message)
        self.stage = stage
        self.step = step
        self.load = dict(load or {})
        self.residual_history = list(residual_history)
        self.reason = reason
        self.where = where
