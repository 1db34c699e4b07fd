"""``gripper-twin bench scaling``: time and memory per Newton iteration vs the number of dofs (P2).

Meshes: the ``coarse`` level (20, 2, 4) scaled by s in every direction, (round(20 s), round(2 s), round(4 s)),
so the dofs grow ~ s² over a > 16× range. Each mesh runs the paper's program with few steps (cooling: 3,
field ramps: 2) in a fresh forked process. Per Newton iteration: wall time of the run, and its split from
``Cantilever.counters.timing`` into assembly (residual + tangent), constitutive (NiTi update) and linear solve
(factorisation + back-substitution). Exponents b of t = a·N^b are log-log least-squares fits.
"""
from __future__ import annotations

import math
import time

BASE = (20, 2, 4)
SCALES_FULL = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0)
SCALES_QUICK = (1.0, 2.0, 4.0)


def scaled_mesh(s: float) -> tuple[int, int, int]:
    return tuple(max(1, int(round(v * s))) for v in BASE)


def fit_exponent(x, y):
    """Least-squares slope and prefactor of log y = log a + b log x; returns (b, a, r²)."""
    pts = [(math.log(a), math.log(b)) for a, b in zip(x, y) if a > 0 and b > 0]
    if len(pts) < 2:
        return math.nan, math.nan, math.nan
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    sxy = sum((p[0] - mx) * (p[1] - my) for p in pts)
    syy = sum((p[1] - my) ** 2 for p in pts)
    b = sxy / sxx
    r2 = (sxy * sxy) / (sxx * syy) if syy > 0 else 1.0
    return b, math.exp(my - b * mx), r2


def run_scaling(scales, solvers, steps=3, field_steps=2, timeout=1800.0, isolate=True, log=print) -> dict:
    from ._runner import MEMORY_METHOD, fe_run, machine_info, run_isolated

    t0 = time.perf_counter()
    info = machine_info()
    rows = []
    for solver in solvers:
        for s in scales:
            mesh = scaled_mesh(s)
            r = run_isolated(fe_run, dict(order=2, mesh=list(mesh), steps=steps, field_steps=field_steps,
                                          linear_solver=solver), timeout=timeout, isolate=isolate)
            row = {"linear_solver": solver, "scale": s, "mesh_cells": list(mesh), "status": r["status"]}
            if r["status"] == "ok":
                n_it = max(r["newton_iterations"], 1)
                t = r["timing"]
                row.update(dofs=r["dofs"], newton_iterations=r["newton_iterations"], assemblies=r["assemblies"],
                           run_s=r["run_s"], setup_s=r["setup_s"], cpu_s=r["cpu_s"], peak_rss_mib=r["peak_rss_mib"],
                           per_iteration_s=r["run_s"] / n_it, assembly_per_iteration_s=t["assembly"] / n_it,
                           constitutive_per_iteration_s=t.get("constitutive", 0.0) / n_it,
                           solve_per_iteration_s=t["solve"] / n_it, timing=t)
                log(f"  {solver:<8} {str(mesh):<14} {r['dofs']:>7} dofs {n_it:>4} it  {row['per_iteration_s'] * 1e3:>9.1f} ms/it "
                    f"(assembly {row['assembly_per_iteration_s'] * 1e3:>8.1f}, solve {row['solve_per_iteration_s'] * 1e3:>8.1f}) "
                    f"{r['peak_rss_mib']:>7.1f} MiB", flush=True)
            else:
                row.update(reason=r.get("reason"), stage=r.get("stage"))
                log(f"  {solver:<8} {str(mesh):<14} FAILED: {r.get('reason')}", flush=True)
            rows.append(row)
    fits = {}
    for solver in solvers:
        ok = [r for r in rows if r["linear_solver"] == solver and r["status"] == "ok"]
        N = [r["dofs"] for r in ok]
        f = {"dof_range": [min(N), max(N)] if N else None,
             "dof_ratio": (max(N) / min(N)) if N else None}
        for k in ("per_iteration_s", "assembly_per_iteration_s", "solve_per_iteration_s", "peak_rss_mib"):
            b, a, r2 = fit_exponent(N, [r[k] for r in ok])
            f[k] = {"exponent": b, "prefactor": a, "r2": r2}
        # local exponent over the upper half of the range (asymptotics of the solve)
        if len(ok) >= 3:
            up = ok[len(ok) // 2:]
            b, _, _ = fit_exponent([r["dofs"] for r in up], [r["per_iteration_s"] for r in up])
            f["per_iteration_s_upper_half_exponent"] = b
        fits[solver] = f
    info["loadavg_end"] = list(__import__("os").getloadavg())
    return {"benchmark": "gripper-twin bench scaling", "order": 2, "base_mesh": list(BASE), "scales": list(scales),
            "program": f"paper program, {steps} cooling steps, {field_steps} steps per field ramp, h_N = 0.1, H0 = 0.1",
            "timing_split": "Cantilever.counters.timing: assembly = residual + tangent, solve = factorisation + solve; "
                            "per iteration = seconds / Newton iterations",
            "fit": "log-log least squares t = a N^b over all converged meshes",
            "memory_method": MEMORY_METHOD, "rows": rows, "fits": fits, "machine": info,
            "total_wall_s": time.perf_counter() - t0}


def format_report(res: dict) -> str:
    L = [f"gripper-twin bench scaling: P2, meshes {tuple(res['base_mesh'])} x s, s = {res['scales']}; {res['program']}",
         f"{'solver':<9}{'mesh':<15}{'dofs':>7}{'Newton':>7}{'ms/it':>10}{'asm ms/it':>11}{'solve ms/it':>12}"
         f"{'const ms/it':>12}{'mem/MiB':>9}"]
    for r in res["rows"]:
        if r["status"] != "ok":
            L.append(f"{r['linear_solver']:<9}{str(tuple(r['mesh_cells'])):<15} FAILED: {r.get('reason')}")
            continue
        L.append(f"{r['linear_solver']:<9}{str(tuple(r['mesh_cells'])):<15}{r['dofs']:>7}{r['newton_iterations']:>7}"
                 f"{r['per_iteration_s'] * 1e3:>10.1f}{r['assembly_per_iteration_s'] * 1e3:>11.1f}"
                 f"{r['solve_per_iteration_s'] * 1e3:>12.1f}{r['constitutive_per_iteration_s'] * 1e3:>12.2f}"
                 f"{r['peak_rss_mib']:>9.1f}")
    for solver, f in res["fits"].items():
        if not f["dof_range"]:
            continue
        L.append(f"{solver}: dofs {f['dof_range'][0]}..{f['dof_range'][1]} ({f['dof_ratio']:.1f}x); fitted exponent b in t ~ N^b: "
                 f"per iteration {f['per_iteration_s']['exponent']:.2f} (r² {f['per_iteration_s']['r2']:.3f}), "
                 f"assembly {f['assembly_per_iteration_s']['exponent']:.2f}, "
                 f"linear solve {f['solve_per_iteration_s']['exponent']:.2f}, memory {f['peak_rss_mib']['exponent']:.2f}"
                 + (f"; upper half per iteration {f['per_iteration_s_upper_half_exponent']:.2f}"
                    if "per_iteration_s_upper_half_exponent" in f else ""))
    L.append(f"memory: {res['memory_method']}")
    L.append(f"total {res['total_wall_s']:.0f} s; load average start {res['machine'].get('loadavg_start')}, "
             f"end {res['machine'].get('loadavg_end')}")
    return "\n".join(L)
