"""The two maxima of Fig. 7: a bounded scalar optimisation around the best point of the coarse h_N sweep."""
from __future__ import annotations

import numpy as np


def maximise_tip(hs, runs, stage, objective, xatol) -> dict:
    """Maximum of the tip deflection of ``stage`` over h_N: bracket at the sweep's best point, then Brent."""
    from scipy.optimize import minimize_scalar

    vals = np.array([r["stages"][stage]["tip_uy"] if r["ok"] else -np.inf for r in runs])
    if not np.isfinite(vals).any():
        return {"ok": False, "error": "every run of the h_N sweep failed"}
    i = int(np.argmax(vals))
    lo, hi = hs[max(i - 1, 0)], hs[min(i + 1, len(hs) - 1)]
    res = minimize_scalar(objective, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    h_best, v_best = float(res.x), float(-res.fun)
    if v_best < vals[i]:  # cannot happen for a unimodal bracket; keep the better point
        h_best, v_best = float(hs[i]), float(vals[i])
    edge = i in (0, len(hs) - 1) or min(h_best - lo, hi - h_best) < 2 * xatol
    return {"ok": bool(np.isfinite(v_best) and v_best > -1e5), "h_N": h_best, "max": v_best, "bracket": [lo, hi],
            "sweep_best": {"h_N": float(hs[i]), "tip_uy": float(vals[i])}, "evaluations": int(res.nfev),
            "xatol": xatol, "at_bracket_edge": bool(edge)}
