"""Query speed of the surrogate against the FE solve of the same point (a benchmark, not a test)."""
from __future__ import annotations

import time

import numpy as np


def _best(fn, repeat=5, number=1):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t) / number)
    return best


def bench(sur, n_batch: int = 10_000, seed: int = 0) -> dict:
    (p0, p1), (r0, r1), (h0, h1) = sur.ranges.values()
    rng = np.random.default_rng(seed)
    P, R, H = rng.uniform(p0, p1, n_batch), rng.uniform(r0, r1, n_batch), rng.uniform(h0, h1, n_batch)
    out = {}
    out["single query, tip only (us)"] = 1e6 * _best(lambda: sur.query(0.1, 1.0, 0.05, outputs=("tip",)), number=200)
    out["single query, all outputs (us)"] = 1e6 * _best(lambda: sur.query(0.1, 1.0, 0.05), number=200)
    t_batch = _best(lambda: sur.query(P, R, H, outputs=("tip", "stiffness")), repeat=3)
    out["batch 10k (tip + stiffness), queries/s"] = n_batch / t_batch
    sl = sur.slice(0.1, 1.0)
    out["slice: single tip query (us)"] = 1e6 * _best(lambda: sl.tip(0.05), number=2000)
    out["slice: single tip + stiffness (us)"] = 1e6 * _best(lambda: sl.evaluate(0.05), number=2000)
    t_sl = _best(lambda: (sl.tip(H), sl.stiffness(H)), repeat=5)
    out["slice: batch 10k (tip + stiffness), queries/s"] = n_batch / t_sl
    out["slice construction (us)"] = 1e6 * _best(lambda: sur.slice(0.1, 1.0), number=50)
    # FE solve of the same point: programming (paper protocol) + operating field + tangent stiffness
    from .build import compute_column

    spec = sur.table.spec
    t = time.perf_counter()
    compute_column(spec.to_dict(), list(spec.H_program).index(min(spec.H_program, key=lambda v: abs(v - 0.1))),
                   len(spec.retention) - 1, H_values=[0.05])
    fe = time.perf_counter() - t
    out["FE solve of one point (s)"] = fe
    out["FE / slice single-query time ratio"] = fe / (out["slice: single tip + stiffness (us)"] * 1e-6)
    return out
