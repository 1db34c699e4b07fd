"""Benchmarks of FE contact (issue 18): convergence of the contact force in mesh and tolerance, and its cost.

* :func:`mesh_convergence`: a pure-MAE cantilever (l = 20 h) pushed by a rigid flat at the tip (gap δ), the
  force against Euler–Bernoulli F = P − 3E'I δ/L³, on meshes refined by 2; observed order from three.
* :func:`tolerance_convergence`: the same force against the penetration tolerance (augmented Lagrangian);
  :func:`penalty_convergence`: against the penalty without augmentation (error O(1/ε)).
* :func:`speed`: the paper's finger programmed and gripping a mirror-plane box at the tip by contact, against
  the held-patch :func:`~..fe.grip.grip_force` at the same mesh and steps (time ratio).
* :func:`linear_solvers`: that contact grip with PARDISO and with SuperLU, alternating (time ratio, forces).
* :func:`edge_convergence`: the box edge at mid-finger of ``sim validate-contact`` (the surrogate table's finger,
  programmed) against a local mesh refinement k (the cells within 1.5 h of mid-finger along x and the MAE cells
  above y = 0.6 h split k times; k = 1 is the table's mesh), sharp and with a rounded edge; observed order.

Run: ``python -m gripper_twin.bench.contact`` (JSON on stdout). Timings depend on the machine and its load.
"""
from __future__ import annotations

import json
import math
import time

from ..fe.contact import ContactSettings
from ..fe.contact_solver import ContactCantilever
from ..fe.obstacles import Rectangle
from ..fe.params import Geometry, Model, SolverSettings
from ..fe.program import LoadState, Program, Segment

L = 20.0
MR = 0.275


def _eb():
    Ep = 4.0 * 101.0 / 102.0
    k = 3.0 * Ep / 12.0 / L ** 3
    P = k            # free tip deflection 1 h
    delta = 0.25     # flat 0.25 h above the tip
    return k, P, delta, P - k * delta


def flat_push_force(mesh, settings: ContactSettings | None = None) -> dict:
    k, P, delta, F_eb = _eb()
    m = Model(geometry=Geometry(length=L, h_N=0.0), solver=SolverSettings(mesh=mesh))
    c = ContactCantilever(m, Rectangle(cx=L, cy=1.0 + delta + 5.0, a=3.0, b=5.0), settings or ContactSettings())
    t0 = time.perf_counter()
    c.run(Program((Segment("grip", 4, H=P / MR),), LoadState(H=0.0)))
    e = c.contact_log[-1]
    return {"mesh": list(mesh) if not isinstance(mesh, str) else mesh, "dofs": c.ndof, "force": float(e["force_normal"][1]),
            "force_eb": F_eb, "rel_error_vs_eb": float(e["force_normal"][1] / F_eb - 1.0),
            "penetration_h": e["penetration"], "wall_s": time.perf_counter() - t0}


def observed_order(f1, f2, f3, ratio=2.0):
    """Order p from three values on meshes refined by ``ratio``: p = log((f1 − f2)/(f2 − f3)) / log(ratio)."""
    d1, d2 = f1 - f2, f2 - f3
    if d1 == 0.0 or d2 == 0.0 or d1 / d2 <= 0.0:
        return float("nan")
    return math.log(d1 / d2) / math.log(ratio)


def mesh_convergence(meshes=((10, 1, 2), (20, 1, 4), (40, 1, 8), (80, 1, 16))) -> dict:
    rows = [flat_push_force(m) for m in meshes]
    f = [r["force"] for r in rows]
    orders = [observed_order(*f[i:i + 3]) for i in range(len(f) - 2)]
    return {"rows": rows, "observed_order": orders}


def tolerance_convergence(tols=(1e-3, 1e-4, 1e-5, 1e-6), mesh=(20, 1, 4)) -> dict:
    """Augmented Lagrangian (default penalty) at decreasing penetration tolerances."""
    rows = [dict(flat_push_force(mesh, ContactSettings(tol=t)), tol=t) for t in tols]
    return {"rows": rows}


def penalty_convergence(penalties=(0.05, 0.2, 0.8, 3.2), mesh=(20, 1, 4)) -> dict:
    """Pure penalty (one solve per step, no augmentation): force and penetration against ε (refined by 4);
    observed order of the force from three, and the reference from the augmented Lagrangian at tol 1e-8."""
    ref = flat_push_force(mesh, ContactSettings(tol=1e-8))["force"]
    rows = [dict(flat_push_force(mesh, ContactSettings(penalty=e, tol=1.0, max_uzawa=1)), penalty=e) for e in penalties]
    for r in rows:
        r["rel_error_vs_augmented"] = r["force"] / ref - 1.0
    f = [r["force"] for r in rows]
    ratio = penalties[1] / penalties[0]
    return {"rows": rows, "reference_force": ref,
            "observed_order": [observed_order(*f[i:i + 3], ratio=ratio) for i in range(len(f) - 2)]}


def _contact_grip_once(mesh, steps, linear_solver) -> tuple[float, float, int]:
    from ..fe.grip_contact import contact_grip

    m = Model(solver=SolverSettings(mesh=mesh, linear_solver=linear_solver))
    box = Rectangle(cx=m.geometry.length, cy=30.0, a=5.0, b=25.0)
    t0 = time.perf_counter()
    r = contact_grip(m, box, H_grip=0.1, H_program=0.1, steps=steps, grip_steps=steps, gap=0.0)
    return time.perf_counter() - t0, r.force_N, r.newton_iterations


def linear_solvers(mesh="medium", steps=10, pairs=2) -> dict:
    """The contact grip of :func:`speed` with PARDISO and SuperLU, alternating ``pairs`` times (one process)."""
    out = {"pardiso_s": [], "superlu_s": [], "force_N": {}, "newton": {}}
    for _ in range(pairs):
        for ls in ("pardiso", "superlu"):
            t, f, n = _contact_grip_once(mesh, steps, ls)
            out[f"{ls}_s"].append(t)
            out["force_N"][ls] = f
            out["newton"][ls] = n
    out["ratio"] = [a / b for a, b in zip(out["pardiso_s"], out["superlu_s"])]
    out["force_rel_diff"] = abs(out["force_N"]["pardiso"] / out["force_N"]["superlu"] - 1.0)
    return out


def speed(mesh="medium", steps=10, width_m=0.01) -> dict:
    """Contact grip of the paper's finger on a mirror-plane box over the last h of the top face, vs the
    held-patch grip force (patch='contact', l_c = h) at the same mesh and steps."""
    from ..fe.grip import grip_force
    from ..fe.grip_contact import contact_grip

    m = Model(solver=SolverSettings(mesh=mesh))
    t0 = time.perf_counter()
    held = grip_force(m, 0.1, 0.1, contact_length=1.0, patch="contact", steps=steps)
    t_held = time.perf_counter() - t0
    t0 = time.perf_counter()
    box = Rectangle(cx=m.geometry.length, cy=30.0, a=5.0, b=25.0)  # its lower face (the mirror plane) placed by gap
    r = contact_grip(m, box, H_grip=0.1, H_program=0.1, steps=steps, grip_steps=steps, gap=0.0, width_m=width_m)
    t_contact = time.perf_counter() - t0
    return {"held_patch_force_N": held.newtons(width_m), "contact_force_N": r.force_N,
            "contact_tangential_N": r.tangential_N, "patch_mm": r.patch_mm, "held_s": t_held,
            "contact_s": t_contact, "ratio": t_contact / t_held, "contact_newton": r.newton_iterations,
            "contact_cuts": r.cuts}


def _refined_mesh(x0: float, y_lo: float, k: int):
    """A mesh generator like :func:`~..fe.mesh.make_mesh` ("diag" pattern) whose cells within 1.5 h of x0 along x
    and above y_lo are split k times (tensor mesh: the y split runs along the whole finger)."""
    import numpy as np
    from skfem import MeshTri

    from ..fe import mesh as M

    def split(c, lo, hi):
        out = [c[0]]
        for a, b in zip(c[:-1], c[1:]):
            out.extend(np.linspace(a, b, k + 1)[1:] if (k > 1 and a >= lo - 1e-12 and b <= hi + 1e-12) else [b])
        return np.array(out)

    def make(geometry, level="default", pattern="diag"):
        spec = M.MeshSpec.from_level(level)
        x = split(M.graded_coordinates(geometry.length, spec.nx, spec.clamp_grading), x0 - 1.5, x0 + 1.5)
        y = split(M.y_coordinates(geometry.h_N, spec), y_lo, 1.0)
        return MeshTri.init_tensor(x, y), spec

    return make


def edge_convergence(levels=(1, 2, 4), edge_radii=(0.0, 0.2), fields_kA_m=(22.0, 45.0, 90.0, 134.0, 178.0),
                     size_mm: float = 10.0) -> dict:
    """Force per finger (N) of the box edge at mid-finger (validate-contact's ``box SIZE mm at mid``) per local
    refinement level and edge radius (h), with the observed order of the last three levels per field. A level
    whose run finds no state at a field reports None there (the reason in ``failure``)."""
    from dataclasses import replace
    from unittest import mock

    from ..fe import solver as fe_solver
    from ..fe.grip_contact import place_at_gap
    from ..sim import GripperDesign
    from ..sim.contact_validation import ContactCase, FEContactReference, place_object
    from ..surrogate import Surrogate, load
    from ..surrogate.table import default_table_path
    from ..units import Scales

    sur = Surrogate(load(default_table_path()))
    d = GripperDesign()
    sc = Scales(G_MAE_Pa=d.finger.G_MAE_Pa, h_m=d.finger.thickness_m)
    N_per = d.finger.G_MAE_Pa * d.finger.thickness_m * d.finger.width_m
    Hs = [sc.field_from_kA_m(f) for f in fields_kA_m]
    x0 = 0.5 * sur.table.spec.design.length
    out = {"fields_kA_m": list(fields_kA_m), "levels": list(levels), "cases": []}
    for er in edge_radii:
        rows = []
        for k in levels:
            t0 = time.perf_counter()
            with mock.patch.object(fe_solver, "make_mesh", _refined_mesh(x0, 0.6, k)):
                fe = FEContactReference(sur.table, d.H_program, d.retention)
            ob = place_object(fe.c, fe.programmed.u, ContactCase("box", size_mm, "mid"), sc)
            if er > 0.0:
                ob = place_at_gap(fe.c, replace(ob, edge_radius=er), fe.programmed.u, 0.0)
            res = fe.run(ob, Hs)
            rows.append({"k": k, "dofs": fe.c.ndof, "wall_s": time.perf_counter() - t0,
                         "force_N": [None if r.force is None else float(math.hypot(*r.force)) * N_per for r in res],
                         "force_vector_N": [None if r.force is None else [float(v) * N_per for v in r.force] for r in res],
                         "failure": next((r.failure for r in res if r.failure), "")})
        orders = []
        for j in range(len(Hs)):
            f = [r["force_N"][j] for r in rows[-3:]]
            orders.append(observed_order(*f) if len(f) == 3 and None not in f else None)
        out["cases"].append({"edge_radius_h": er, "rows": rows, "observed_order": orders})
    return out


if __name__ == "__main__":
    import sys

    what = sys.argv[1:] or ["mesh", "tol", "penalty", "speed"]
    out = {}
    if "mesh" in what:
        out["mesh"] = mesh_convergence()
    if "tol" in what:
        out["tol"] = tolerance_convergence()
    if "penalty" in what:
        out["penalty"] = penalty_convergence()
    if "speed" in what:
        out["speed"] = speed()
    if "pardiso" in what:
        out["pardiso"] = linear_solvers()
    if "edge" in what:
        out["edge"] = edge_convergence()
    print(json.dumps(out, indent=1, default=str))
