"""Profile of the 3-D finger's Newton iterations: where the time of one iteration goes, direct vs lagged Krylov.

``python -m gripper_twin.bench.fe3d_profile [--mesh nx,nN,nM,nz] [--linear direct,krylov,krylov-plain]
[--threads 1] [--steps 2] [--field-steps 1] [--segments N] [--refresh cost|iterations] [--inertia step|lazy]
[--json OUT]`` runs the paper's program (h_N = 0.1, H0 = 0.1, w = 2 h, hex20r; ``steps`` cooling steps,
``field-steps`` steps per field ramp; only its first N segments with ``--segments``) with each linear
solve in turn ("krylov": the co-rotated lagged Krylov solve, "krylov-plain" without co-rotation, module
:mod:`gripper_twin.fe.krylov`) and splits the wall time per Newton iteration into

* assembly: element kernels and the scatter into the sparse tangent (``Counters.timing["assembly"]`` minus
  the constitutive part below),
* constitutive: the NiTi step law's coefficients and update (``timing["constitutive"]``),
* factorisation: the sparse factorisations (PARDISO/SuperLU),
* solve: back-substitutions and, for the Krylov solver, its CG iterations (matrix products + preconditioner
  solves),
* overhead: the rest of the run (Python, predictor bookkeeping, records, the round-off floor of the residual).

A benchmark, not a test: timings depend on the machine's load (the load average is printed; compare rows
of one run).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time

from ..fe import Geometry, Model, SolverSettings, paper_program
from ..fe.finger3d import Finger3D

DEFAULT_MESH = (56, 4, 6, 5)   # 42 039 dofs with hex20r (hex20 serendipity nodes)


class TimedSolver:
    """A :mod:`gripper_twin.fe.linsolve` solver that times its factorisations and solves."""

    def __init__(self, inner):
        self.inner = inner
        self.name, self.wants_upper = inner.name, inner.wants_upper
        self.stats = {"factorizations": 0, "factor_s": 0.0, "solve_s": 0.0}

    def factor(self, K, upper=False):
        t0 = time.perf_counter()
        self.inner.factor(K, upper=upper)
        self.stats["factor_s"] += time.perf_counter() - t0
        self.stats["factorizations"] += 1
        return self

    def solve(self, b):
        t0 = time.perf_counter()
        try:
            return self.inner.solve(b)
        finally:
            self.stats["solve_s"] += time.perf_counter() - t0

    def inertia(self):
        return self.inner.inertia()

    def negative_pivots(self):
        return self.inner.negative_pivots()

    def close(self):
        self.inner.close()


def profile_run(mesh=DEFAULT_MESH, linear="krylov", threads=1, steps=2, element="hex20r", inertia="step",
                segments: int | None = None, corotate: bool = True, refresh: str = "cost", field_steps: int = 1) -> dict:
    """One run of the paper's program on ``mesh`` (its first ``segments`` segments only, if given); the
    per-iteration split (module doc). The tangent's sparsity pattern and scatter map (built once per
    constraint set) are built before the run and reported as ``setup_s``."""
    from ..fe.krylov import LaggedKrylovSolver
    from ..fe.linsolve3d import make_solver3d

    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0),
              solver=SolverSettings(dimension=3, mesh=tuple(mesh), threads=threads))
    t0 = time.perf_counter()
    f = Finger3D(m, element=element, linear=linear, inertia=inertia, corotate=corotate)
    prog = paper_program(H=0.1, steps=steps, field_steps=field_steps)
    if segments is not None:
        prog = dataclasses.replace(prog, segments=prog.segments[:segments])
    c = f.constraints(prog.segments[0], f.initial_state().u)
    if not f.uses_krylov():
        f._linsolvers[c.key] = TimedSolver(make_solver3d(m.solver.linear_solver))
    else:
        f._linsolvers[c.key] = LaggedKrylovSolver(make_solver3d(m.solver.linear_solver), refresh=refresh)
    f.scatter(c)
    setup = time.perf_counter() - t0
    res = f.run(prog)
    solver = f._linsolvers[c.key]
    st = solver.stats
    n = max(res.newton_iterations, 1)
    t = res.timing
    factor_s = st["factor_s"]
    solve_s = st.get("solve_s", st.get("krylov_s", 0.0))
    split = {"assembly": t["assembly"], "constitutive": t["constitutive"], "factorisation": factor_s,
             "solve": solve_s}
    split["overhead"] = res.wall_s - sum(split.values())
    row = {"mesh": list(mesh), "element": element, "dofs": int(f.ndof),
           "linear": "krylov" if f.uses_krylov() else "direct",
           "variant": ("krylov" + ("+corot" if corotate else "") + f"/{refresh}") if f.uses_krylov() else "direct",
           "inertia": inertia, "field_steps": field_steps, "threads": threads, "steps": steps, "newton": res.newton_iterations,
           "wall_s": res.wall_s, "setup_s": setup, "per_iteration_s": res.wall_s / n,
           "split_per_iteration_s": {k: v / n for k, v in split.items()}, "solver_stats": dict(st),
           "tips": {k: v.tip_uy for k, v in res.stages.items()},
           "negative_pivots": [r.negative_pivots for r in res.history], "load_average": os.getloadavg()}
    f.close()
    return row


def format_row(r: dict) -> str:
    s = r["split_per_iteration_s"]
    extra = r["solver_stats"]
    cg = (f", CG {extra['cg_iterations']} it in {extra['cg_solves']} solves, {extra['factorizations']} factorisations"
          if "cg_iterations" in extra else f", {extra['factorizations']} factorisations")
    return (f"{r.get('variant', r['linear']):<21}{r['dofs']:>7} dofs {r['newton']:>4} Newton  {r['per_iteration_s']:7.3f} s/it = assembly "
            f"{s['assembly']:.3f} + constitutive {s['constitutive']:.4f} + factorisation {s['factorisation']:.3f} + solve "
            f"{s['solve']:.3f} + overhead {s['overhead']:.3f}{cg}; wall {r['wall_s']:.1f} s, load {r['load_average'][0]:.1f}")


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m gripper_twin.bench.fe3d_profile")
    p.add_argument("--mesh", default=",".join(map(str, DEFAULT_MESH)))
    p.add_argument("--linear", default="direct,krylov", help="comma-separated: direct, krylov (co-rotated unless --no-corotate), krylov-corot, krylov-plain (not co-rotated)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=2)
    p.add_argument("--inertia", default="step", choices=("step", "lazy"))
    p.add_argument("--segments", type=int, help="run only the program's first N segments (1: the field ramp)")
    p.add_argument("--field-steps", type=int, default=1, help="load steps of each field ramp")
    p.add_argument("--refresh", default="cost", choices=("cost", "iterations"), help="Krylov: when to refactorise")
    p.add_argument("--no-corotate", action="store_true", help="Krylov: the lagged factor without the nodal rotations")
    p.add_argument("--json")
    a = p.parse_args(argv)
    mesh = tuple(int(v) for v in a.mesh.split(","))
    variants = ("direct", "krylov", "krylov-corot", "krylov-plain")
    bad = [v for v in a.linear.split(",") if v not in variants]
    if bad:
        p.error(f"--linear {','.join(bad)}: allowed: {', '.join(variants)}")
    rows = []
    for lin in a.linear.split(","):
        corot = lin == "krylov-corot" or (lin == "krylov" and not a.no_corotate)
        rows.append(profile_run(mesh, "krylov" if lin.startswith("krylov") else lin, a.threads, a.steps, inertia=a.inertia,
                                segments=a.segments, corotate=corot, refresh=a.refresh, field_steps=a.field_steps))
        print(format_row(rows[-1]), flush=True)
    if len(rows) >= 2:
        d = max(abs(r["tips"][k] / rows[0]["tips"][k] - 1.0) for r in rows[1:] for k in rows[0]["tips"])
        print(f"largest relative difference of the stage tips from the first row's: {d:.2e}")
    if a.json:
        from pathlib import Path

        from ..io import atomic_write_text, json_default
        atomic_write_text(Path(a.json), json.dumps({"rows": rows}, indent=1, default=json_default))


if __name__ == "__main__":
    main()
