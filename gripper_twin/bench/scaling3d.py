"""``gripper-twin bench scaling --dim 3``: time per Newton iteration of the 3-D finger vs the number of dofs.

Meshes: (10, 1, 2, 1) scaled by s in every direction, (round(10 s), round(s), round(2 s), round(s)), hex20r,
w = 2 h; each runs the paper's program with few steps (``steps`` cooling steps, one per field ramp) through
:func:`.fe3d_profile.profile_run` with the direct and the lagged Krylov linear solve, and reports the
per-iteration split (assembly, constitutive, factorisation, solve, overhead). Exponents b of t = a·N^b are
log-log least-squares fits (:func:`.scaling.fit_exponent`). A benchmark, not a test.
"""
from __future__ import annotations

import os
import time

from .fe3d_profile import profile_run
from .scaling import fit_exponent

BASE3 = (10, 1, 2, 1)
SCALES_FULL3 = (1.0, 1.5, 2.0, 3.0, 4.0)
SCALES_QUICK3 = (1.0, 1.5, 2.0)
PARTS = ("assembly", "constitutive", "factorisation", "solve", "overhead")


def scaled_mesh3(s: float) -> tuple[int, int, int, int]:
    return tuple(max(1, int(round(v * s))) for v in BASE3)


def run_scaling3d(scales, linears=("direct", "krylov"), steps: int = 2, threads: int = 1, log=print) -> dict:
    t0 = time.perf_counter()
    rows = []
    for lin in linears:
        for s in scales:
            mesh = scaled_mesh3(s)
            r = profile_run(mesh, lin, threads=threads, steps=steps)
            r["scale"] = s
            rows.append(r)
            sp = r["split_per_iteration_s"]
            log(f"  {lin:<7} {str(mesh):<16} {r['dofs']:>7} dofs {r['newton']:>4} it {1e3 * r['per_iteration_s']:>9.1f} ms/it "
                f"(assembly {1e3 * sp['assembly']:.1f}, factorisation {1e3 * sp['factorisation']:.1f}, solve {1e3 * sp['solve']:.1f})",
                flush=True)
    fits = {}
    for lin in linears:
        ok = [r for r in rows if r["linear"] == lin]
        N = [r["dofs"] for r in ok]
        f = {"dof_range": [min(N), max(N)] if N else None}
        for key in ("per_iteration_s",) + PARTS:
            vals = [r["per_iteration_s"] if key == "per_iteration_s" else r["split_per_iteration_s"][key] for r in ok]
            b, a, r2 = fit_exponent(N, vals)
            f[key] = {"exponent": b, "prefactor": a, "r2": r2}
        fits[lin] = f
    return {"benchmark": "gripper-twin bench scaling --dim 3", "base_mesh": list(BASE3), "scales": list(scales),
            "program": f"paper program, w = 2 h, hex20r, {steps} cooling steps, 1 per field ramp", "threads": threads,
            "rows": rows, "fits": fits, "total_wall_s": time.perf_counter() - t0, "load_average": os.getloadavg()}


def format_report(res: dict) -> str:
    L = [f"gripper-twin bench scaling --dim 3: meshes {tuple(res['base_mesh'])} x s, s = {res['scales']}; {res['program']}; "
         f"{res['threads']} thread(s)",
         f"{'linear':<8}{'mesh':<17}{'dofs':>7}{'Newton':>7}{'ms/it':>9}" + "".join(f"{p[:9] + ' ms':>14}" for p in PARTS)]
    for r in res["rows"]:
        sp = r["split_per_iteration_s"]
        L.append(f"{r['linear']:<8}{str(tuple(r['mesh'])):<17}{r['dofs']:>7}{r['newton']:>7}{1e3 * r['per_iteration_s']:>9.1f}"
                 + "".join(f"{1e3 * sp[p]:>14.1f}" for p in PARTS))
    for lin, f in res["fits"].items():
        if not f["dof_range"]:
            continue
        L.append(f"{lin}: dofs {f['dof_range'][0]}..{f['dof_range'][1]}; fitted b in t ~ N^b: per iteration "
                 f"{f['per_iteration_s']['exponent']:.2f} (r² {f['per_iteration_s']['r2']:.3f}), assembly "
                 f"{f['assembly']['exponent']:.2f}, factorisation {f['factorisation']['exponent']:.2f}, solve {f['solve']['exponent']:.2f}")
    L.append(f"total {res['total_wall_s']:.0f} s; load average at the end {res['load_average'][0]:.1f} (2 cores, shared)")
    return "\n".join(L)
