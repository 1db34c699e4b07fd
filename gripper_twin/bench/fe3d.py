"""Measurements of the 3-D finger (:class:`gripper_twin.fe.finger3d.Finger3D`); not tests, they take minutes.

``python -m gripper_twin.bench.fe3d PART [--json OUT]`` with PART one of

* ``elements``: the accuracy-vs-time front of the 27-node hexahedron, the 20-node serendipity hexahedron and
  the P2 tetrahedron on the paper's program at width 2 h (the paper finger: 10 mm = 2 h), tip error against a
  refined 27-node reference;
* ``paper``: the paper's program at w = 2 h with the default 3-D settings, time and error vs that reference;
* ``iteration``: time per Newton iteration (assembly / linear solve) near 50 000 dofs and at smaller meshes;
* ``sweep``: a 12-point field sweep of a pure-MAE beam (L/t = 20, w/t = 6, λ/G = 10³);
* ``sweep_lambda``: the same sweep on a coarse mesh at λ/G = 10, 100, 1000 (Newton iterations and cuts vs λ/G),
  displacement and mixed (u, p) formulation;
* ``sweep_formulations``: the sweep with the displacement and the mixed formulation back to back;
* ``width``: tip deflection per width vs width/t = 0.25 … 20 (pure MAE, small field), against the narrow
  (E) and plane-strain (E/(1 − ν²)) beams; writes docs/width_sweep.png;
* ``wide``: the paper's program at w/t = 20 (default 3-D settings) against the 2-D model;
* ``planestrain``: the paper's program with u_z = 0 on both side faces vs the 2-D model (converged meshes).

All with one BLAS thread (SolverSettings.threads = 1). Timings depend on the machine's load: compare ratios.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time


from ..fe import Cantilever, Geometry, MAEParams, Model, Program, Segment, SolverSettings, paper_program
from ..fe.analytic import mae_young_poisson
from ..fe.finger3d import Finger3D
from ..fe.program import LoadState
from .parts import run_part


def _paper(mesh, element="hex2", steps=10, field_steps=2, width=2.0, side_uz=False):
    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=width), solver=SolverSettings(dimension=3, mesh=mesh))
    t0 = time.perf_counter()
    f = Finger3D(m, element=element, side_uz=side_uz)
    res = f.run(paper_program(H=0.1, steps=steps, field_steps=field_steps))
    wall = time.perf_counter() - t0
    return {"element": element, "mesh": list(mesh) if not isinstance(mesh, str) else mesh, "steps": steps,
            "dofs": f.ndof, "wall_s": wall, "newton": res.newton_iterations, "timing": res.timing,
            "cooled": res.stages["cooled"].tip_uy, "field_off": res.stages["field_off"].tip_uy,
            "field_on": res.stages["field_on"].tip_uy}


def elements(log=print, which=("hex2", "hex20", "tet2")) -> dict:
    ref = dict(_paper((40, 3, 5, 3), "hex2", steps=10)) if which != ("hex20r",) else dict(REFERENCE_PAPER_W2)
    log(f"reference {ref}")
    rows = []
    for el in which:
        for mesh in ((10, 1, 2, 1), (16, 1, 3, 1), (20, 2, 3, 2), (28, 2, 4, 2)):
            r = _paper(mesh, el, steps=10)
            r["error"] = max(abs(r[k] / ref[k] - 1.0) for k in ("cooled", "field_off"))
            rows.append(r)
            log(f"{el:6s} {str(mesh):16s} dofs {r['dofs']:6d} newton {r['newton']:4d} wall {r['wall_s']:7.1f} s "
                f"error {100 * r['error']:.2f} %")
    return {"reference": ref, "rows": rows}


#: the reference of :func:`elements`: 27-node hexahedra (40, 3, 5, 3), 28 917 dofs, 10 + 2 steps, w = 2 h
REFERENCE_PAPER_W2 = {"field_on": 1.0010522672428892, "cooled": 6.244141917504619, "field_off": 5.314567275814713}


def paper(log=print) -> dict:
    """The paper's program at w = 2 h with the default 3-D settings (make_finger, SolverSettings(dimension=3)):
    wall time and tip error against :data:`REFERENCE_PAPER_W2`."""
    from ..fe import make_finger
    rows = []
    for steps in (10, 5):
        m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3))
        t0 = time.perf_counter()
        f = make_finger(m)
        res = f.run(paper_program(H=0.1, steps=steps, field_steps=2))
        wall = time.perf_counter() - t0
        err = max(abs(res.stages[k].tip_uy / REFERENCE_PAPER_W2[k] - 1.0) for k in ("cooled", "field_off"))
        rows.append({"steps": steps, "element": f.element, "mesh": dataclasses.astuple(f.mesh_spec)[:4], "dofs": int(f.ndof), "wall_s": wall,
                     "newton": res.newton_iterations, "timing": res.timing, "error": err,
                     "tips": {k: v.tip_uy for k, v in res.stages.items()}})
        log(rows[-1])
    m2 = Model(geometry=Geometry(length=10.0, h_N=0.1))
    t0 = time.perf_counter()
    res2 = make_finger(m2).run(paper_program(H=0.1, steps=10, field_steps=2))
    two_d = {"wall_s": time.perf_counter() - t0, "newton": res2.newton_iterations}
    log("2-D default, same process:", two_d)
    return {"rows": rows, "2d_default": two_d}


def iteration(log=print, element="hex20") -> dict:
    from ..fe.linsolve import thread_limit
    out = []
    meshes = {"hex2": ((20, 2, 3, 2), (32, 3, 4, 3), (44, 3, 5, 5)),
              "hex20": ((28, 2, 4, 2), (40, 3, 5, 3), (56, 4, 6, 5))}[element]
    for mesh in meshes:
        m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh=mesh))
        f = Finger3D(m, element=element)
        st = f.initial_state()
        from ..fe import niti
        with thread_limit(1):
            coeffs = niti.step_coefficients(m.niti, st.niti, 300.0)
            laws = f.laws(coeffs, LoadState(H=0.1))
            fext = f.external_force(LoadState(H=0.1))
            c = f.constraints(None, st.u)
            sc = f.scatter(c)
            solver = f.linear_solver(c)
            ta, ts = [], []
            u = st.u.copy()
            for _ in range(3):
                t0 = time.perf_counter()
                r, K, _ = f.residual_and_tangent(u, laws, fext, sc, want_noise=False)
                t1 = time.perf_counter()
                solver.factor(K, upper=sc.upper)
                du = solver.solve(-r[sc.free])
                t2 = time.perf_counter()
                ta.append(t1 - t0)
                ts.append(t2 - t1)
                u[sc.free] += 0.0 * du
        row = {"mesh": mesh, "dofs": f.ndof, "nnz_upper": int(K.nnz), "assembly_s": min(ta), "solve_s": min(ts[1:]),
               "first_solve_s": ts[0], "solver": type(solver).__name__}
        out.append(row)
        log(row)
    return {"rows": out}


def sweep(log=print, law="neohooke", magnetization="zhao", mesh=(40, 1, 2, 3), points=12, lam=1000.0,
          formulation=None) -> dict:
    """12 field values 0 → H(α = 5) in one continuation (each a recorded load step), neo-Hookean MAE, zhao;
    formulation: SolverSettings.formulation (None: its default)."""
    E, _ = mae_young_poisson(lam)
    L, w = 20.0, 6.0
    EI = E / 12.0
    H_max = 5.0 * EI / L ** 2                      # α = 5 (zhao: tip-load elastica, θ_tip ≈ 70°)
    m = Model(geometry=Geometry(length=L, h_N=0.0, width=w), mae=MAEParams(lam=lam, Mr=1.0, law=law,
              magnetization=magnetization), solver=SolverSettings(dimension=3, mesh=mesh))
    if formulation is not None:
        m = dataclasses.replace(m, solver=dataclasses.replace(m.solver, formulation=formulation))
    t0 = time.perf_counter()
    f = Finger3D(m)
    histories = []     # Newton's residual history of every converged (sub)step: where the iterations go
    res = f.run(Program((Segment("sweep", points, H=H_max),), LoadState(H=0.0, field_angle=90.0)),
                on_step=lambda st, info: histories.append([st.load.H / H_max] + list(info["history"])))
    wall = time.perf_counter() - t0
    out = {"newton_histories": histories, "dofs": f.ndof, "wall_s": wall, "newton": res.newton_iterations, "cuts": res.cuts, "lam": lam, "timing": res.timing,
           "H": [r.H for r in res.history], "tip_uy": [r.tip_uy for r in res.history],
           "tip_rotation": [r.tip_rotation for r in res.history], "mesh": mesh, "law": law,
           "magnetization": magnetization, "formulation": f.formulation}
    log(f"field sweep ({f.formulation}): λ/G = {lam:g}, {points} points, {f.ndof} dofs, {res.newton_iterations} Newton, {res.cuts} cuts, "
        f"{wall:.1f} s")
    return out


def sweep_lambda(log=print, mesh=(20, 1, 2, 2), formulations=("displacement", "mixed")) -> dict:
    """The 12-point sweep (same α = 5 path) on a coarse mesh at λ/G = 10, 100, 1000 with each formulation
    (SolverSettings.formulation): Newton's work vs λ/G."""
    return {"rows": [sweep(log, mesh=mesh, lam=lam, formulation=fm) for lam in (10.0, 100.0, 1000.0)
                     for fm in formulations]}


def sweep_formulations(log=print, meshes=((40, 1, 2, 3),), formulations=("displacement", "mixed")) -> dict:
    """The 12-point sweep at λ/G = 10³ with each formulation, back to back (ratios within one run); with more
    meshes, e.g. ``meshes=((40, 1, 2, 3), (60, 2, 3, 4), (80, 2, 4, 6))``, a mesh-convergence reference."""
    return {"rows": [sweep(log, mesh=mesh, formulation=fm) for mesh in meshes for fm in formulations]}


def width_sweep(log=print, widths=(0.25, 0.5, 1.0, 2.0, 4.0, 6.0, 10.0, 20.0), plot="docs/width_sweep.png") -> dict:
    """Pure-MAE beam, L/t = 20, λ/G = 10³, zhao magnet, at a small field (α = 10⁻⁴, linear) and at α = 2 (tip
    rotation ≈ 45°): tip deflection vs width against the beam values with E (narrow) and E/(1 − ν²)."""
    from ..fe.analytic import magnetic_elastica
    lam = 1000.0
    E, nu = mae_young_poisson(lam)
    L = 20.0
    EI = E / 12.0
    cases = {"small": (1e-4, 1), "large": (2.0, 4)}
    ref = {}
    for name, (alpha, _) in cases.items():
        ref[name] = {"narrow": magnetic_elastica(alpha)[1] * L,
                     "plane_strain": magnetic_elastica(alpha * (1.0 - nu * nu))[1] * L}

    def run(w, alpha, steps, side_uz=False):
        nz = max(1, min(8, int(math.ceil(0.5 * w / 0.75))))
        m = Model(geometry=Geometry(length=L, h_N=0.0, width=w), mae=MAEParams(lam=lam, Mr=1.0, magnetization="zhao"),
                  solver=SolverSettings(dimension=3, mesh=(40, 1, 2, nz)))
        t0 = time.perf_counter()
        f = Finger3D(m, side_uz=side_uz)
        res = f.run(Program((Segment("on", steps, H=alpha * EI / L ** 2),), LoadState(H=0.0)))
        return {"width": w, "nz": nz, "dofs": int(f.ndof), "tip_uy": res.stages["on"].tip_uy,
                "newton": res.newton_iterations, "wall_s": time.perf_counter() - t0}

    out = {"L": L, "lam": lam, "E": E, "nu": nu, "beam": ref, "rows": {}, "side_uz": {}}
    for name, (alpha, steps) in cases.items():
        out["side_uz"][name] = run(1.0, alpha, steps, side_uz=True)
        rows = []
        for w in widths:
            r = run(w, alpha, steps)
            r["ratio_narrow"] = r["tip_uy"] / ref[name]["narrow"]
            r["ratio_plane_strain"] = r["tip_uy"] / ref[name]["plane_strain"]
            rows.append(r)
            log(name, r)
        out["rows"][name] = rows
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from ..io import save_figure
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for (name, rows), col in zip(out["rows"].items(), ("C0", "C1")):
            n = ref[name]["narrow"]
            lab = "small field (α = 1e-4)" if name == "small" else "large field (α = 2, θ ≈ 45°)"
            ax.semilogx([r["width"] for r in rows], [r["tip_uy"] / n for r in rows], "o-", color=col, label=f"3-D FE, {lab}")
            ax.axhline(ref[name]["plane_strain"] / n, color=col, ls="--", lw=0.8)
            ax.axhline(out["side_uz"][name]["tip_uy"] / n, color=col, ls=":", lw=0.8)
        ax.axhline(1.0, color="k", ls="--", lw=0.8, label="beam with E (narrow)")
        ax.plot([], [], "k:", lw=0.8, label="3-D FE, u_z = 0 on the sides (plane strain)")
        ax.plot([], [], "k--", lw=0.5, label="dashed colour: beam with E/(1−ν²)")
        ax.set_xlabel("width / thickness")
        ax.set_ylabel("tip deflection / narrow-beam value")
        ax.set_title("Pure-MAE cantilever, L/t = 20, λ/G = 10³, zhao magnet", fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        save_figure(fig, plot)
        plt.close(fig)
    return out


def plane_strain(log=print) -> dict:
    out = {}
    for mesh in ("fine", "xfine"):
        r = Cantilever(Model(geometry=Geometry(length=10.0, h_N=0.1), solver=SolverSettings(mesh=mesh))).run(
            paper_program(H=0.1, steps=10, field_steps=2))
        out[f"2d_{mesh}"] = {k: v.tip_uy for k, v in r.stages.items()}
        log(mesh, out[f"2d_{mesh}"])
    for mesh in ((28, 2, 4, 1), (40, 3, 5, 1), (56, 4, 6, 1)):
        r = _paper(mesh, "hex2", steps=10, width=1.0, side_uz=True)
        out[f"3d_{mesh}"] = r
        log(r)
    return out


def wide(log=print, width=20.0) -> dict:
    """The paper's program on a wide finger (w/t = 20, default 3-D settings) against the 2-D model."""
    from ..fe import make_finger
    out = {}
    for dim in (2, 3):
        m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=width if dim == 3 else None),
                  solver=SolverSettings(dimension=dim))
        t0 = time.perf_counter()
        f = make_finger(m)
        res = f.run(paper_program(H=0.1, steps=10, field_steps=2))
        out[f"{dim}d"] = {"dofs": int(f.ndof), "wall_s": time.perf_counter() - t0, "newton": res.newton_iterations,
                          "tips": {k: v.tip_uy for k, v in res.stages.items()}}
        log(dim, out[f"{dim}d"])
    out["ratio_3d_2d"] = {k: out["3d"]["tips"][k] / out["2d"]["tips"][k] for k in out["2d"]["tips"]}
    log(out["ratio_3d_2d"])
    return out


def iteration_both(log=print) -> dict:
    return {"hex20": iteration(log, "hex20"), "hex2": iteration(log, "hex2")}


PARTS = {"paper": paper, "elements": elements, "elements_reduced": lambda log=print: elements(log, ("hex20r",)), "iteration": iteration_both, "sweep": sweep,
         "sweep_lambda": sweep_lambda, "sweep_formulations": sweep_formulations, "width": width_sweep,
         "planestrain": plane_strain, "wide": wide}


def main(argv=None):
    out = run_part("python -m gripper_twin.bench.fe3d", PARTS, argv)
    print(json.dumps({k: v for k, v in out.items() if k != "rows"}, default=str)[:2000])


if __name__ == "__main__":
    main()
