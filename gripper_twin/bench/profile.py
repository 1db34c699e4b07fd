"""Profile of one Newton iteration of the 2-D solver, split into its parts (a benchmark, not a test).

:func:`profile_iteration` builds the cantilever on a mesh, brings it to a deformed state (the field-on
stage of the paper's program in ``prepare_steps`` steps), freezes the laws there and then times, ``repeats`` times each and interleaved (so that a load change on a shared machine hits every part
alike), the pieces of one Newton iteration at that state:

* ``constitutive``: :func:`~gripper_twin.fe.niti.step_coefficients` (the NiTi law frozen for the step)
* ``kinematics``: F, E, det F at all quadrature points
* ``element``: element residuals and tangents (stress, Bᵀ D B, geometric part)
* ``scatter``: element matrices → CSR (upper triangle for PARDISO) and the residual vector
* ``factor``: numeric factorisation (the symbolic analysis is reused, as in Newton)
* ``solve``: forward/back substitution
* ``rotation``: the finite-rotation completion of the increment (:mod:`~gripper_twin.fe.rotation_update`;
  Newton applies it to increments above ``COMPLETE_MIN``, so the last one or two of a step skip it)
* ``iteration``: one full Newton iteration as :func:`~gripper_twin.fe.solver.newton` does it
  (``Cantilever.residual_and_tangent`` + factor + solve + update); ``overhead`` = iteration − the parts.
* ``chord``: one chord iteration (``newton(chord_max=...)``, after an increment below
  :data:`~gripper_twin.fe.solver.CHORD_MAX`): residual only + solve with the last factorisation + update.

Times in seconds: the minimum over the repeats (the least disturbed by other processes on a shared
machine), and under ``"median"`` the medians.
"""
from __future__ import annotations

import statistics
import time

import numpy as np


CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}


def _elapsed(fn, clock=time.perf_counter) -> float:
    t0 = clock()
    fn()
    return clock() - t0


def profile_iteration(mesh=(100, 4, 8), order: int = 2, linear_solver: str = "auto", repeats: int = 15,
                      prepare_steps: int = 2, clock: str = "wall") -> dict:
    """Split of one Newton iteration (minima and medians of ``repeats`` interleaved rounds, s); module doc.
    ``clock``: "wall" (perf_counter) or "cpu" (this thread's CPU time: on a loaded machine the wall time
    measures the share of a core the process got, the CPU time the work; one BLAS/MKL thread runs in the
    calling thread)."""
    from ..fe import Cantilever, Model, SolverSettings, paper_program
    from ..fe import forms, niti
    from ..fe.assembly import assemble_vector
    from ..fe.linsolve import thread_limit
    from ..fe.program import Program

    model = Model(solver=SolverSettings(order=order, mesh=tuple(mesh) if not isinstance(mesh, str) else mesh,
                                        linear_solver=linear_solver))
    cant = Cantilever(model)
    prog = paper_program(steps=1, field_steps=prepare_steps)
    with thread_limit(model.solver.threads):
        res = cant.run(Program(prog.segments[:1], prog.initial), keep_states=True)
        state = res.final_state
        seg = prog.segments[0]
        load = state.load          # the converged state's own load: its tangent is the one Newton factorises
        cons = cant.constraints(seg, state.u)
        sc = cant.scatter(cons)
        solver = cant.linear_solver(cons)
        coeffs = niti.step_coefficients(model.niti, state.niti, load.Theta, model.solver.integrator)
        laws = cant.laws(coeffs, load)
        f_ext = cant.external_force(load)
        u = state.u.copy()
        ks = [forms.group_kinematics(g, u) for g, _, _ in laws]
        mats = [forms.element_residual_tangent(g, k, law, mag, want_abs=False) for (g, law, mag), k in zip(laws, ks)]
        K = sc.matrix([m[1] for m in mats])
        solver.factor(K, upper=sc.upper)
        b = -(assemble_vector(cant.groups, [m[0][0] for m in mats], cant.ndof) - f_ext)[sc.free]
        complete = cant.rotation_corrector(cons)
        du = np.zeros(cant.ndof)
        du[sc.free] = solver.solve(b)

        def iteration():
            v = u.copy()
            r, Kt, _ = cant.residual_and_tangent(v, laws, f_ext, sc, want_noise=False)
            solver.factor(Kt, upper=sc.upper)
            d = np.zeros_like(v)
            d[sc.free] = solver.solve(-r[sc.free])
            if complete is not None:
                d += complete(v, d)
            v += d

        def chord():
            v = u.copy()
            r, _, _ = cant.residual_and_tangent(v, laws, f_ext, None, want_noise=False)
            v[sc.free] += solver.solve(-r[sc.free])

        parts = {
            "constitutive": lambda: niti.step_coefficients(model.niti, state.niti, load.Theta, model.solver.integrator),
            "kinematics": lambda: [forms.group_kinematics(g, u) for g, _, _ in laws],
            "element": lambda: [forms.element_residual_tangent(g, k, law, mag, want_abs=False)
                                for (g, law, mag), k in zip(laws, ks)],
            "scatter": lambda: (sc.matrix([m[1] for m in mats]),
                                assemble_vector(cant.groups, [m[0][0] for m in mats], cant.ndof)),
            "factor": lambda: solver.factor(K, upper=sc.upper),
            "solve": lambda: solver.solve(b),
            "rotation": (lambda: complete(u, du)) if complete is not None else (lambda: None),
            "iteration": iteration,
            "chord": chord,
        }
        samples = {k: [] for k in parts}
        for _ in range(repeats):
            for k, fn in parts.items():
                samples[k].append(_elapsed(fn, CLOCKS[clock]))
    out = {k: min(v) for k, v in samples.items()}
    out["median"] = {k: statistics.median(v) for k, v in samples.items()}
    parts_sum = ("kinematics", "element", "scatter", "factor", "solve", "rotation")
    out["overhead"] = out["iteration"] - sum(out[k] for k in parts_sum)
    out["median"]["overhead"] = out["median"]["iteration"] - sum(out["median"][k] for k in parts_sum)
    if hasattr(solver, "factor_stats"):
        nnz_l, mflop = solver.factor_stats()
        out.update(nnz_L=nnz_l, mflop=mflop, gflops=mflop / 1e3 / out["factor"])
    out.update(dofs=int(cant.ndof), free_dofs=int(sc.nfree), nnz_upper=int(K.nnz), mesh=str(cant.mesh_spec),
               linear_solver=solver.name, repeats=repeats, clock=clock,
               negative_pivots=int(solver.negative_pivots()),
               factorisation=getattr(solver, "last_type", solver.name))
    cant.close()
    return out


def format_profile(p: dict) -> str:
    keys = ("constitutive", "kinematics", "element", "scatter", "factor", "solve", "rotation", "overhead", "iteration",
            "chord")
    head = f"{p['dofs']} dofs ({p['linear_solver']} {p['factorisation']}, {p.get('clock', 'wall')} time, min / median of {p['repeats']}): "
    tail = (f"; factor: {p['nnz_L']} nonzeros in L, {p['mflop']} Mflop, {p['gflops']:.2f} Gflop/s (at the minimum)"
            if "nnz_L" in p else "")
    return head + ", ".join(f"{k} {p[k] * 1e3:.1f} / {p['median'][k] * 1e3:.1f} ms" for k in keys) + tail


def main(argv=None) -> int:
    """``python -m gripper_twin.bench.profile [--mesh 100,4,8] [--repeats 15] [--linear-solver auto]``: print
    the split of one Newton iteration (:func:`profile_iteration`) and the load average it ran under."""
    import argparse
    import os

    ap = argparse.ArgumentParser(prog="python -m gripper_twin.bench.profile", description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default="100,4,8", help="nx,nN,nM or a level name (default 100,4,8: 10 050 dofs)")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--linear-solver", default="auto", choices=("auto", "pardiso", "superlu"))
    ap.add_argument("--clock", default="wall", choices=tuple(CLOCKS))
    a = ap.parse_args(argv)
    mesh = tuple(int(v) for v in a.mesh.split(",")) if "," in a.mesh else a.mesh
    p = profile_iteration(mesh, linear_solver=a.linear_solver, repeats=a.repeats, clock=a.clock)
    print(format_profile(p))
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


def compare_kernels(mesh=(100, 4, 8), repeats: int = 15, prepare_steps: int = 2) -> dict:
    """The element kernels of the 2-D solver on affine groups (:func:`~gripper_twin.fe.forms._hooke_affine`,
    component-first) against the general path (per-point products, taken when a group is not affine), in one
    process and interleaved, at the converged field-on state of the paper's program. Per group: minimum times
    (s) of kinematics and residual + tangent for both, and the largest differences (tangent relative to its
    largest entry, residual relative to the largest summed term |r_e|)."""
    from ..fe import Cantilever, Model, SolverSettings, paper_program
    from ..fe import forms, niti
    from ..fe.linsolve import thread_limit
    from ..fe.program import Program

    model = Model(solver=SolverSettings(mesh=tuple(mesh) if not isinstance(mesh, str) else mesh))
    cant = Cantilever(model)
    prog = paper_program(steps=1, field_steps=prepare_steps)
    out = {"dofs": int(cant.ndof), "groups": []}
    with thread_limit(model.solver.threads):
        state = cant.run(Program(prog.segments[:1], prog.initial)).final_state
        coeffs = niti.step_coefficients(model.niti, state.niti, state.load.Theta, model.solver.integrator)
        for g, law, mag in cant.laws(coeffs, state.load):
            affine = g.affine
            samples = {"kinematics_affine": [], "element_affine": [], "kinematics_general": [], "element_general": []}
            res = {}
            for _ in range(repeats):
                for name, am in (("affine", affine), ("general", None)):
                    g._cache["affine"] = am
                    t0 = time.perf_counter()
                    k = forms.group_kinematics(g, state.u)
                    t1 = time.perf_counter()
                    (re, re_abs), ke = forms.element_residual_tangent(g, k, law, mag)
                    t2 = time.perf_counter()
                    samples[f"kinematics_{name}"].append(t1 - t0)
                    samples[f"element_{name}"].append(t2 - t1)
                    res[name] = (re, re_abs, np.reshape(ke, (g.n_elements, re.shape[1], re.shape[1])))
            g._cache["affine"] = affine
            (ra, _, ka), (rg, rg_abs, kg) = res["affine"], res["general"]
            out["groups"].append({"elements": int(g.n_elements), **{k: min(v) for k, v in samples.items()},
                                  "tangent_rel_diff": float(np.abs(ka - kg).max() / np.abs(kg).max()),
                                  "residual_rel_diff": float(np.abs(ra - rg).max() / np.abs(rg_abs).max())})
    cant.close()
    return out
