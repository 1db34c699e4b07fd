"""The clamped top corner of the paper's finger on fine meshes: the MAE's smallest principal stretch at the end of
every load step vs the clamp cell, in 2-D and 3-D; not tests, they take minutes (README "The 3-D finger").

``python -m gripper_twin.bench.clamp_corner PART [--json OUT]`` with PART one of

* ``levels2d``: the 2-D mesh levels default … xxfine (P2, 10 + 2 steps);
* ``grading2d``: 2-D mesh (60, 3, 8) with the clamp grading 1, 4, 8, 16 (only the clamp cell changes);
* ``grading3d``: 3-D (16, 1, 3, 1) with clamp cells 0.074, 0.044, 0.030, 0.020 h, hex20r with 2×2×2 points
  everywhere (``clamp_integration="reduced"``) and with the thin cells at the clamp fully integrated ("auto");
* ``fine3d``: the 50k mesh (67, 4, 6, 5), the default ("auto"): the whole program (≈ 5 min of CPU);
* ``williams``: the singular exponent of a clamped–free elastic wedge (plane strain, Williams 1952): the
  smallest root λ in (0, 1) of the 4 × 4 determinant of the Kolosov–Muskhelishvili eigenfunctions
  φ = A z^λ, ψ = B z^λ (u = 0 on θ = 0, traction-free θ = α); strains ~ r^(λ − 1).

Each row: mesh, clamp cell dx0 and top cell dy (in h), the smallest MAE principal stretch (quadrature point, its
position) at the end of ``field_on`` and over the program, the stage tips, Newton iterations, or the refusal.
"""
from __future__ import annotations

import json
import time

import numpy as np

from ..errors import ConvergenceError
from ..fe import Geometry, Model, SolverSettings, paper_program
from ..fe.finger3d import make_finger
from ..fe.mesh import MeshSpec
from ..fe.mesh3d import MeshSpec3D
from .parts import run_part


def _min_stretch(f, u):
    """(smallest principal stretch, its quadrature point) over the MAE groups of finger ``f`` at ``u``."""
    best = (np.inf, None)
    for g in (f.g_mae, getattr(f, "g_mae_clamp", None)):
        if g is None or not g.n_elements:
            continue
        lam = f.principal_stretch_min(f.group_kinematics(g, u).F).ravel()
        i = int(np.argmin(lam))
        if lam[i] < best[0]:
            best = (float(lam[i]), [round(float(v), 4) for v in g.xq.reshape(-1, f.dim)[i]])
    return best


def run_case(spec, dimension: int, log=print, steps: int = 10, field_steps: int = 2, **finger_kw) -> dict:
    """The paper's program on one mesh spec (2-D MeshSpec or 3-D MeshSpec3D, w = 2 h in 3-D)."""
    geo = Geometry(width=2.0) if dimension == 3 else Geometry()
    f = make_finger(Model(geometry=geo, solver=SolverSettings(dimension=dimension, mesh=spec)), **finger_kw)
    spec = getattr(f, "mesh_spec", spec)   # as meshed: make_mesh3d may lower the grading to the clamp-cell floor
    x, y = np.unique(f.mesh.p[0]), np.unique(f.mesh.p[1])
    rows = []

    def on_step(state, info):
        lam, xq = _min_stretch(f, state.u)
        rows.append({"H": state.load.H, "Theta": state.load.Theta, "min_stretch": lam, "at": xq,
                     "negative_pivots": info.get("negative_pivots")})

    t0 = time.perf_counter()
    out = {"mesh": [spec.nx, spec.nN, spec.nM] + ([spec.nz] if dimension == 3 else []),
           "clamp_grading": spec.clamp_grading, "dofs": int(f.ndof), "dx0": float(x[1]), "dy_top": float(y[-1] - y[-2]),
           **{k: v for k, v in finger_kw.items()}}
    try:
        r = f.run(paper_program(steps=steps, field_steps=field_steps), on_step=on_step)
        out.update(tips={k: v.tip_uy for k, v in r.stages.items()}, newton_iterations=r.newton_iterations, refusal=None)
    except ConvergenceError as e:
        out.update(tips=None, refusal=str(e))
    hot = [r_ for r_ in rows if r_["Theta"] > 312.9]
    out.update(wall_s=time.perf_counter() - t0, field_on=hot[-1] if hot else None,
               smallest=min(rows, key=lambda r_: r_["min_stretch"]) if rows else None,
               last=rows[-1] if rows else None, converged_steps=len(rows))
    sm = out["smallest"] or {}
    log(f"{out['mesh']} grading {spec.clamp_grading:g} dx0 {out['dx0']:.4f} dy {out['dy_top']:.4f} {finger_kw or ''}: "
        f"min stretch {sm.get('min_stretch', float('nan')):.3f} at {sm.get('at')} (T = {sm.get('Theta')}), "
        f"tips {out['tips']}, {out['wall_s']:.0f} s" + (f"; REFUSED: {out['refusal'][:160]}" if out["refusal"] else ""))
    return out


def levels2d(log=print) -> dict:
    from ..fe.mesh import MESH_LEVELS

    return {"rows": [run_case(MeshSpec(*MESH_LEVELS[n]), 2, log) for n in ("default", "medium", "fine", "xfine", "xxfine")]}


def grading2d(log=print) -> dict:
    return {"rows": [run_case(MeshSpec(60, 3, 8, clamp_grading=g), 2, log) for g in (1.0, 4.0, 8.0, 16.0)]}


def grading3d(log=print) -> dict:
    rows = []
    for g in (27.82, 53.79, 86.47, 141.27):          # clamp cell 0.0736, 0.044, 0.030, 0.020 h on nx = 16
        for mode in ("reduced", "auto"):
            spec = MeshSpec3D(16, 1, 3, 1, clamp_grading=g, min_clamp_cell=0.0)   # no floor: measure below it
            rows.append(run_case(spec, 3, log, clamp_integration=mode))
    return {"rows": rows}


def fine3d(log=print) -> dict:
    return {"rows": [run_case(MeshSpec3D(67, 4, 6, 5), 3, log)]}


def williams_exponent(nu: float, angle: float = 0.5 * np.pi) -> float:
    """Smallest real λ in (0, 1.5) of the clamped–free wedge of opening ``angle`` (rad), plane strain with
    Poisson's ratio ``nu`` (κ = 3 − 4ν); 2μ = 1. Displacement 2μ(u_x + i u_y) = κφ − z conj(φ') − conj(ψ),
    traction on a ray σ_θθ + iσ_rθ = φ' + conj(φ') + e^{2iθ}(conj(z) φ'' + ψ')."""
    from scipy.optimize import brentq

    kappa = 3.0 - 4.0 * nu

    def det(lam):
        cols = []
        for A, B in ((1, 0), (1j, 0), (0, 1), (0, 1j)):
            u = kappa * A - np.conj(A * lam) - np.conj(B)                       # at z = 1 (θ = 0)
            z = np.exp(1j * angle)
            d1, d2, p1 = A * lam * z ** (lam - 1), A * lam * (lam - 1) * z ** (lam - 2), B * lam * z ** (lam - 1)
            t = d1 + np.conj(d1) + np.exp(2j * angle) * (np.conj(z) * d2 + p1)
            cols.append([u.real, u.imag, t.real, t.imag])
        return np.linalg.det(np.array(cols).T)

    ls = np.linspace(0.05, 1.5, 146)
    d = [det(v) for v in ls]
    for a, b, da, db in zip(ls[:-1], ls[1:], d[:-1], d[1:]):
        if da * db < 0:
            return float(brentq(det, a, b))
    raise ValueError("no real root in (0.05, 1.5)")


def williams(log=print) -> dict:
    out = {f"nu={nu}": williams_exponent(nu) for nu in (0.3, 0.45, 0.495, 0.4999)}
    log(out)
    return out


PARTS = {"williams": williams, "levels2d": levels2d, "grading2d": grading2d, "grading3d": grading3d, "fine3d": fine3d}


def main(argv=None):
    out = run_part("python -m gripper_twin.bench.clamp_corner", PARTS, argv)
    print(json.dumps({k: v for k, v in out.items() if k != "rows"}, default=str)[:2000])


if __name__ == "__main__":
    main()
