"""Held-out accuracy of a surrogate table: recompute off-grid points with the FE solver.

Held-out points sit between the grid nodes in all three inputs (programming field, retention, field), so
they test the interpolation, not the FE values the table already holds. Errors reported:
  tip:        |Δ tip deflection| / max(|u_y,FE|, 0.2)  i.e. relative, or absolute where the deflection is < 0.2 h
  stiffness:  max |ΔK_ij| / ‖K_FE‖ (Frobenius)
  centreline: max |Δu| over the centreline points, in h
"""
from __future__ import annotations

import numpy as np

from .build import compute_column
from .query import Surrogate
from .spec import SurrogateSpec
from .table import SurrogateTable


def held_out_points(spec: SurrogateSpec, n_points: int, seed: int = 0):
    """(H_program, retention, [H values]) triples placed mid-cell, deterministic."""
    rng = np.random.default_rng(seed)
    P, R, H = (np.asarray(g) for g in (spec.H_program, spec.retention, spec.H))
    pts = []
    for k in range(n_points):
        i = rng.integers(0, P.size - 1)
        j = rng.integers(1, R.size - 1) if R.size > 2 else 0
        hp = P[i] + rng.uniform(0.3, 0.7) * (P[i + 1] - P[i])
        r = R[j] + rng.uniform(0.3, 0.7) * (R[j + 1] - R[j])
        cells = rng.choice(H.size - 1, size=min(4, H.size - 1), replace=False)
        hs = H[cells] + rng.uniform(0.3, 0.7, size=cells.size) * (H[cells + 1] - H[cells])
        pts.append((float(hp), float(r), np.sort(hs)))
    return pts


def check(table: SurrogateTable, n_points: int = 4, progress: bool = True, log=print, seed: int = 0) -> dict:
    spec = table.spec
    sur = Surrogate(table)
    rows = []
    pts = held_out_points(spec, n_points, seed)
    for hp, r, hs in pts:
        s2 = SurrogateSpec(design=spec.design, H_program=(0.0, hp) if hp > 0 else (0.0, 1e-9),
                           retention=(0.0, r) if r > 0 else (0.0, 1e-9), H=spec.H, n_centreline=spec.n_centreline)
        fe = compute_column(s2.to_dict(), 1, 1, H_values=hs)
        q = sur.query(hp, r, hs)
        for k, H in enumerate(hs):
            uy = fe["tip"][k, 1]
            tip_err = float(np.max(np.abs(q.tip[k, :2] - fe["tip"][k, :2])) / max(abs(uy), 0.2))
            Kf = fe["stiffness"][k]
            K_err = float(np.max(np.abs(q.stiffness[k] - Kf)) / np.linalg.norm(Kf))
            cl_err = float(np.max(np.abs(q.centreline[k] - fe["centreline"][k])))
            rows.append({"H_program": hp, "retention": r, "H": float(H), "tip_uy_fe": float(uy),
                         "tip_error": tip_err, "stiffness_error": K_err, "centreline_error_h": cl_err,
                         "fe_wall_s_per_point": fe["wall_s"] / len(hs)})
        if progress:
            log(f"  held-out H_program = {hp:.4f}, retention = {r:.3f}: max tip error "
                f"{max(x['tip_error'] for x in rows[-len(hs):]):.2e}")
    summary = {"points": len(rows),
               "max_tip_error": max(x["tip_error"] for x in rows),
               "max_stiffness_error": max(x["stiffness_error"] for x in rows),
               "max_centreline_error_h": max(x["centreline_error_h"] for x in rows),
               "rows": rows,
               "definition": __doc__.split("\n\n", 1)[1].strip()}
    return summary
