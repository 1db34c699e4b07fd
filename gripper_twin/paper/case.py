"""One FE case of the paper study (the Fig. 3 program at one h_N, H̄0 and mesh) and its loading diagram."""
from __future__ import annotations

import math
import time

import numpy as np

from ..errors import ConvergenceError
from .config import mesh_label


def displacement_norm(cantilever, u: np.ndarray) -> float:
    """||u|| = (∫ u·u dV)^(1/2) over the (unit-width) domain, with the mass matrix of the P2 (or P1) basis."""
    from skfem import BilinearForm

    @BilinearForm
    def mass(a, b, w):
        return a * b

    M = mass.assemble(cantilever.basis)
    ux, uy = u[0::2], u[1::2]
    return float(math.sqrt(ux @ (M @ ux) + uy @ (M @ uy)))


def run_case(h_N: float, H: float, mesh, steps: int, fields: bool = False) -> dict:
    """Run the paper's program (Fig. 3) for one case; a plain, picklable summary.

    Keys: ``ok``, ``error`` (first line of the ConvergenceError), ``stages`` {name: tip and maxima},
    ``history`` (per step), mesh sizes, ``norm_u`` (final ||u||), the location of the largest phase strain,
    and with ``fields`` the nodal fields at each stage plus element values after cooling (Figs. 4, 5).
    """
    from ..fe import Cantilever, Geometry, Model, SolverSettings, paper_program

    t0 = time.perf_counter()
    model = Model(geometry=Geometry(h_N=h_N), solver=SolverSettings(mesh=mesh))
    cant = Cantilever(model)
    spec = cant.mesh_spec
    out = {"h_N": float(h_N), "H": float(H), "mesh": mesh_label(mesh), "steps": int(steps), "ok": False,
           "error": None, "mesh_cells": [spec.nx, spec.nN, spec.nM], "dofs": int(cant.ndof),
           "nodes": int(cant.basis.N), "vertices": int(cant.mesh.p.shape[1]), "elements": int(cant.mesh.t.shape[1])}
    try:
        res = cant.run(paper_program(H=H, steps=steps), keep_states=fields)
    except ConvergenceError as e:
        out["error"] = str(e).splitlines()[0][:400]
        out["wall_s"] = time.perf_counter() - t0
        return out
    out["ok"] = True
    out["stages"] = {k: {"tip_ux": r.tip_ux, "tip_uy": r.tip_uy, "tip_rotation": r.tip_rotation,
                         "max_phase_strain_xx": r.max_phase_strain_xx, "max_stress_intensity": r.max_stress_intensity}
                     for k, r in res.stages.items()}
    out["history"] = [{"k": r.step, "stage": r.stage, "H": r.H, "Theta": r.Theta, "tip_ux": r.tip_ux, "tip_uy": r.tip_uy}
                      for r in res.history]
    stretches = [r.min_stretch_mae for r in res.history if r.min_stretch_mae is not None and math.isfinite(r.min_stretch_mae)]
    out["min_stretch_mae"] = min(stretches) if stretches else None
    out["min_detF"] = min(r.min_detF for r in res.history)
    out["max_phase_strain_xx"] = res.max_phase_strain_xx
    out["newton_iterations"] = res.newton_iterations
    out["cuts"] = res.cuts
    out["norm_u"] = displacement_norm(cant, res.final_state.u)
    sf = cant.stress_fields(res.final_state)  # phase strain is frozen after cooling (φ = 1 at 293 K)
    if "niti_e_xx" in sf:
        e = sf["niti_e_xx"]
        i = int(np.argmax(e))
        out["max_phase_strain_at"] = [float(v) for v in cant.g_niti.xq.reshape(-1, 2)[i]]
        out["max_phase_strain_xx_element_mean"] = float(e.mean(axis=1).max())
    if fields:
        ends = np.cumsum([s.steps for s in res.program.segments]) - 1
        stage_fields = {"initial": cant.nodal_fields(cant.initial_state())}
        for name, j in zip(res.stages, ends):
            stage_fields[name] = cant.nodal_fields(res.states[j])
        cooled = res.states[ends[1]]
        sfc = cant.stress_fields(cooled)
        ne = cant.mesh.t.shape[1]
        si = np.zeros(ne)
        exx = np.full(ne, np.nan)
        si[cant.g_niti.elements] = sfc["niti_sigma_i"].mean(axis=1)
        si[cant.g_mae.elements] = sfc["mae_sigma_i"].mean(axis=1)
        exx[cant.g_niti.elements] = sfc["niti_e_xx"].mean(axis=1)
        out["fields"] = stage_fields
        out["cooled_elements"] = {"stress_intensity": si, "phase_strain_xx": exx}
    out["wall_s"] = time.perf_counter() - t0
    return out


def run_case_task(args) -> dict:
    """:func:`run_case` of an argument tuple (for the process pool)."""
    return run_case(*args)


def loading_diagram(H: float, steps: int):
    """Fig. 3: arrays (k, H̄0, Θ) at the ends of the load steps k = 0 … 3·steps, and the stage boundaries."""
    from ..fe import paper_program
    from ..fe.program import ramp

    prog = paper_program(H=H, steps=steps)
    k, Hs, Ts, bounds = [0], [prog.initial.H], [prog.initial.Theta], []
    state = prog.initial
    for seg in prog.segments:
        for j in range(1, seg.steps + 1):
            ld = ramp(state, seg, j / seg.steps)
            k.append(k[-1] + 1)
            Hs.append(ld.H)
            Ts.append(ld.Theta)
        state = ramp(state, seg, 1.0)
        bounds.append((seg.name, k[-1]))
    return np.array(k), np.array(Hs), np.array(Ts), bounds


def case_key(h_N, H, mesh, steps):
    """A hashable key of one case (the study deduplicates its runs by it)."""
    m = mesh if isinstance(mesh, str) else tuple(int(v) for v in mesh)
    return (round(float(h_N), 12), round(float(H), 12), m, int(steps))

