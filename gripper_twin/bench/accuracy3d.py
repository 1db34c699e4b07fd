"""``gripper-twin bench accuracy --dim 3``: mesh and step convergence of the 3-D finger, with times.

The paper's program at the paper finger's width (w = 2 h, h_N = 0.1, H0 = 0.1), default element (hex20r).

* Mesh convergence: the meshes (10, 1, 2, 1) × s (every direction refined by s, rounded; h = 1/s) at a fixed
  step count (``steps`` cooling steps, 2 per field ramp). The last three give the observed order p and the
  Richardson limit T∞ of T = T∞ + C h^p (p solved exactly for non-uniform ratios, by bisection); if p is
  outside [1, 8] (not in the asymptotic range) the finest mesh is the mesh reference, and the report says so.
* Step convergence: on one mesh (``step_mesh``), n, 2n, 4n cooling steps; order p_s = log2(|T_n − T_2n| /
  |T_2n − T_4n|) and the limit T_4n + (T_4n − T_2n)/(2^p_s − 1).
* Reference: the mesh limit at ``steps`` plus the step correction of the step study (the two errors add:
  their cross term is of higher order). Error of a run = max over the ``cooled`` and ``field_off`` tip
  deflections of |T/T_ref − 1|.

A benchmark, not a test (minutes; wall times depend on the machine's load, printed).
"""
from __future__ import annotations

import math
import os
import time

from ..fe import Geometry, Model, SolverSettings, paper_program
from ..fe.finger3d import Finger3D

KEYS = ("cooled", "field_off")
FULL = {"scales": (1.0, 1.5, 2.0, 3.0), "steps": 10, "step_mesh": "medium", "step_counts": (5, 10, 20)}
QUICK = {"scales": (1.0, 1.5, 2.0), "steps": 5, "step_mesh": "coarse", "step_counts": (5, 10, 20)}
ORDER_RANGE = (1.0, 8.0)


def run_case(mesh, steps: int, element: str = "hex20r", linear: str = "direct") -> dict:
    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh=mesh))
    t0 = time.perf_counter()
    f = Finger3D(m, element=element, linear=linear)
    res = f.run(paper_program(H=0.1, steps=steps, field_steps=2))
    wall = time.perf_counter() - t0
    f.close()
    return {"mesh": mesh, "steps": steps, "dofs": int(f.ndof), "newton": res.newton_iterations, "cuts": res.cuts,
            "wall_s": wall, "tips": {k: res.stages[k].tip_uy for k in res.stages}}


def richardson_nonuniform(h, T):
    """(T∞, p) of T_i = T∞ + C h_i^p through three points (h decreasing); p by bisection on the ratio
    (T1 − T2)/(T2 − T3) = (h1^p − h2^p)/(h2^p − h3^p). None, None if the differences change sign (not
    in the asymptotic range)."""
    (h1, h2, h3), (T1, T2, T3) = h, T
    d12, d23 = T1 - T2, T2 - T3
    if d23 == 0.0 or d12 / d23 <= 0.0:
        return None, None
    target = d12 / d23

    def ratio(p):
        return (h1 ** p - h2 ** p) / (h2 ** p - h3 ** p)

    lo, hi = 0.05, 12.0
    if not (ratio(lo) - target) * (ratio(hi) - target) < 0.0:
        return None, None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (ratio(lo) - target) * (ratio(mid) - target) <= 0.0:
            hi = mid
        else:
            lo = mid
    p = 0.5 * (lo + hi)
    C = d23 / (h2 ** p - h3 ** p)
    return T3 - C * h3 ** p, p


def run_accuracy3d(quick: bool = False, log=print) -> dict:
    d = QUICK if quick else FULL
    t0 = time.perf_counter()
    mesh_rows = []
    from .scaling3d import scaled_mesh3
    for sc in d["scales"]:
        r = run_case(scaled_mesh3(sc), d["steps"])
        r["h"] = 1.0 / sc
        mesh_rows.append(r)
        log(f"  mesh {str(r['mesh']):<14} {r['dofs']:>6} dofs {r['newton']:>4} Newton {r['wall_s']:7.1f} s  "
            + "  ".join(f"{k} {r['tips'][k]:.5f}" for k in KEYS), flush=True)
    step_rows = []
    for n in d["step_counts"]:
        r = next((x for x in mesh_rows if x["mesh"] == d["step_mesh"] and x["steps"] == n), None) or run_case(d["step_mesh"], n)
        step_rows.append(r)
        log(f"  steps {n:>3} on {d['step_mesh']:<7} {r['newton']:>4} Newton {r['wall_s']:7.1f} s  "
            + "  ".join(f"{k} {r['tips'][k]:.5f}" for k in KEYS), flush=True)
    ref, orders = {}, {}
    for k in KEYS:
        h = [r["h"] for r in mesh_rows[-3:]]
        T_mesh, p_mesh = richardson_nonuniform(h, [r["tips"][k] for r in mesh_rows[-3:]])
        if T_mesh is None or not ORDER_RANGE[0] <= p_mesh <= ORDER_RANGE[1]:
            T_mesh = mesh_rows[-1]["tips"][k]     # not asymptotic: the finest mesh is the mesh reference
        Ts = [r["tips"][k] for r in step_rows]
        p_s = math.log2(abs(Ts[0] - Ts[1]) / abs(Ts[1] - Ts[2])) if Ts[1] != Ts[2] and Ts[0] != Ts[1] else math.nan
        T_steps = Ts[2] + (Ts[2] - Ts[1]) / (2.0 ** p_s - 1.0) if math.isfinite(p_s) and p_s > 0.2 else Ts[2]
        n_index = list(d["step_counts"]).index(d["steps"]) if d["steps"] in d["step_counts"] else None
        T_at_steps = Ts[n_index] if n_index is not None else run_case(d["step_mesh"], d["steps"])["tips"][k]
        ref[k] = T_mesh + (T_steps - T_at_steps)
        orders[k] = {"mesh": p_mesh, "steps": p_s, "mesh_limit": T_mesh, "step_correction": T_steps - T_at_steps}
    for r in mesh_rows + step_rows:
        r["error"] = max(abs(r["tips"][k] / ref[k] - 1.0) for k in KEYS)
    return {"benchmark": "gripper-twin bench accuracy --dim 3", "quick": quick,
            "design": {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()},
            "program": f"paper program, w = 2 h, h_N = 0.1, H0 = 0.1, hex20r; {d['steps']} cooling steps, 2 per field ramp",
            "mesh_rows": mesh_rows, "step_rows": step_rows, "reference": ref, "orders": orders,
            "total_wall_s": time.perf_counter() - t0, "load_average": os.getloadavg()}


def format_report(res: dict) -> str:
    L = [f"gripper-twin bench accuracy --dim 3: {res['program']}",
         "reference (mesh Richardson + step correction): " + ", ".join(f"{k} {v:.5f} h" for k, v in res["reference"].items()),
         "observed orders: " + "; ".join(
             f"{k}: mesh {o['mesh'] if o['mesh'] is None else round(o['mesh'], 2)}"
             + ("" if o["mesh"] is not None and ORDER_RANGE[0] <= o["mesh"] <= ORDER_RANGE[1]
                else " (not asymptotic: finest mesh used)") + f", steps {o['steps']:.2f}" for k, o in res["orders"].items()),
         f"{'study':<7}{'mesh':<16}{'steps':>6}{'dofs':>8}{'Newton':>8}{'cuts':>6}{'wall s':>9}{'error':>9}"]
    for name, rows in (("mesh", res["mesh_rows"]), ("steps", res["step_rows"])):
        for r in rows:
            L.append(f"{name:<7}{str(r['mesh']):<16}{r['steps']:>6}{r['dofs']:>8}{r['newton']:>8}{r['cuts']:>6}"
                     f"{r['wall_s']:>9.1f}{100 * r['error']:>8.2f}%")
    la = res["load_average"]
    L.append(f"total {res['total_wall_s']:.0f} s; load average at the end {la[0]:.1f} (2 cores; timings are pessimistic under load)")
    return "\n".join(L)
