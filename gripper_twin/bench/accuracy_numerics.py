"""The numerics of ``bench accuracy``: observed order, Richardson extrapolation, Pareto front (pure functions)."""
from __future__ import annotations

import math


def observed_order(ns, us, lo=0.05, hi=8.0):
    """Order p of u(n) = u* + C n^-p from three step counts n1 < n2 < n3 (None if not monotone)."""
    (n1, n2, n3), (u1, u2, u3) = ns, us
    d12, d23 = u1 - u2, u2 - u3
    if d12 == 0.0 or d23 == 0.0 or d12 * d23 < 0.0:
        return None
    target = d12 / d23

    def f(p):
        return (n1 ** -p - n2 ** -p) / (n2 ** -p - n3 ** -p)

    if not f(lo) <= target <= f(hi):
        return None
    a, b = lo, hi
    for _ in range(100):
        m = 0.5 * (a + b)
        a, b = (m, b) if f(m) < target else (a, m)
    return 0.5 * (a + b)


def richardson(n1, u1, n2, u2, p):
    """Step-extrapolated value from u(n1), u(n2), n2 > n1, error ~ n^-p."""
    return u2 + (u2 - u1) / ((n2 / n1) ** p - 1.0)


def pareto_front(points):
    """Indices of points (time, error) not dominated by another (<= in both, < in one). Sorted by time."""
    idx = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in idx:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front
