"""Benchmarks of FE contact in the 3-D finger (issue 18): force convergence in mesh, tolerance and penalty, the
plane-strain limit against 2-D, and the cost of a contact grip against the held patch.

* :func:`mesh_convergence`: a pure-MAE cantilever (l = 20 h, width 1 h, u_z = 0 on both side faces: plane
  strain) pushed by a rigid cylinder (D = 4 h, spanning the width) centred 0.25 h above its tip, the force
  against Euler–Bernoulli F = P − 3E'I δ/L³, on meshes refined by 2 (along x and through the thickness); the
  2-D solver's force on the same problem for comparison; observed order from three.
* :func:`tolerance_convergence`, :func:`penalty_convergence`: that force against the penetration tolerance
  (augmented Lagrangian) and against the penalty without augmentation (error O(1/ε)).
* :func:`speed`: the paper's finger in 3-D (10 mm wide, half model) programmed and gripping a mirror-plane
  box over the tip by contact, against the held-patch :func:`~..fe.grip.grip_force` (patch = "contact",
  l_c = h) at the same mesh and steps (time ratio).

Run: ``python -m gripper_twin.bench.contact3d [mesh] [tol] [penalty] [speed] [mesh=LEVEL]`` (JSON on stdout;
``mesh=`` the 3-D mesh level of ``speed``, default draft). Timings depend on
the machine and its load.
"""
from __future__ import annotations

import json
import time

from ..fe.contact import ContactSettings
from ..fe.contact_solver import ContactCantilever
from ..fe.contact_solver3d import ContactFinger3D
from ..fe.obstacles import Circle, Rectangle
from ..fe.obstacles3d import Prism
from ..fe.params import Geometry, Model, SolverSettings
from ..fe.program import LoadState, Program, Segment
from .contact import MR, L, _eb, observed_order   # the 2-D benchmark's beam (l = 20 h) and its Euler–Bernoulli load

MESHES_3D = ((5, 1, 1, 1), (10, 1, 2, 1), (20, 1, 4, 1), (40, 1, 8, 1))


def _cylinder():
    _, _, delta, _ = _eb()
    return Circle(L, 1.0 + delta + 2.0, 2.0)


def cylinder_push_force(mesh, settings: ContactSettings | None = None, steps: int = 2) -> dict:
    """The plane-strain 3-D beam against the cylinder over its tip (module doc); force per unit width."""
    k, P, delta, F_eb = _eb()
    m = Model(geometry=Geometry(length=L, h_N=0.0, width=1.0), solver=SolverSettings(dimension=3, mesh=mesh))
    c = ContactFinger3D(m, Prism(_cylinder()), settings or ContactSettings(), side_uz=True)
    t0 = time.perf_counter()
    res = c.run(Program((Segment("grip", steps, H=P / MR),), LoadState(H=0.0)))
    e = c.contact_log[-1]
    F = float(e["force_normal"][1])
    return {"mesh": list(mesh), "dofs": int(c.ndof), "force": F, "force_eb": F_eb, "rel_error_vs_eb": F / F_eb - 1.0,
            "penetration_h": e["penetration"], "uzawa": e["uzawa"], "newton": res.newton_iterations,
            "wall_s": time.perf_counter() - t0}


def cylinder_push_force_2d(mesh) -> dict:
    k, P, delta, F_eb = _eb()
    c = ContactCantilever(Model(geometry=Geometry(length=L, h_N=0.0), solver=SolverSettings(mesh=mesh)), _cylinder(),
                          ContactSettings())
    c.run(Program((Segment("grip", 4, H=P / MR),), LoadState(H=0.0)))
    F = float(c.contact_log[-1]["force_normal"][1])
    return {"mesh": list(mesh), "dofs": int(c.ndof), "force": F, "rel_error_vs_eb": F / F_eb - 1.0}


def mesh_convergence(meshes=MESHES_3D) -> dict:
    rows = [cylinder_push_force(m) for m in meshes]
    f = [r["force"] for r in rows]
    rows2 = [cylinder_push_force_2d(m[:3]) for m in meshes]
    f2 = [r["force"] for r in rows2]
    return {"rows": rows, "observed_order": [observed_order(*f[i:i + 3]) for i in range(len(f) - 2)],
            "rows_2d": rows2, "observed_order_2d": [observed_order(*f2[i:i + 3]) for i in range(len(f2) - 2)]}


def tolerance_convergence(tols=(1e-3, 1e-4, 1e-5, 1e-6), mesh=(10, 1, 2, 1)) -> dict:
    rows = [dict(cylinder_push_force(mesh, ContactSettings(tol=t)), tol=t) for t in tols]
    f0 = rows[-1]["force"]
    for r in rows:
        r["rel_change_vs_tightest"] = r["force"] / f0 - 1.0
    return {"rows": rows}


def penalty_convergence(penalties=(0.05, 0.2, 0.8, 3.2), mesh=(10, 1, 2, 1)) -> dict:
    """Pure penalty (one solve per step): force against ε (refined by 4), against the augmented Lagrangian at
    tol 1e-8; observed order."""
    ref = cylinder_push_force(mesh, ContactSettings(tol=1e-8))["force"]
    rows = [dict(cylinder_push_force(mesh, ContactSettings(penalty=e, tol=1.0, max_uzawa=1)), penalty=e)
            for e in penalties]
    for r in rows:
        r["rel_error_vs_augmented"] = r["force"] / ref - 1.0
    f = [r["force"] for r in rows]
    ratio = penalties[1] / penalties[0]
    return {"rows": rows, "reference_force": ref,
            "observed_order": [observed_order(*f[i:i + 3], ratio=ratio) for i in range(len(f) - 2)]}


def speed(mesh="draft", steps=10) -> dict:
    """Contact grip of the 3-D paper finger (width 2 h = 10 mm) on a mirror-plane box over the tip, vs the held
    patch (patch='contact', l_c = h) at the same mesh and steps; forces for the whole finger (N)."""
    from ..fe.grip import grip_force
    from ..fe.grip_contact3d import contact_grip3d
    from ..units import PAPER_SCALES

    m = Model(geometry=Geometry(width=2.0), solver=SolverSettings(dimension=3, mesh=mesh))
    t0 = time.perf_counter()
    held = grip_force(m, 0.1, 0.1, contact_length=1.0, patch="contact", steps=steps)
    t_held = time.perf_counter() - t0
    t0 = time.perf_counter()
    box = Prism(Rectangle(cx=m.geometry.length, cy=30.0, a=5.0, b=25.0))  # lower face = the mirror plane
    r = contact_grip3d(m, box, H_grip=0.1, H_program=0.1, steps=steps, grip_steps=steps, gap=0.0)
    t_contact = time.perf_counter() - t0
    return {"mesh": mesh, "dofs": r.dofs, "held_patch_force_N": held.newtons(0.01, PAPER_SCALES),
            "contact_force_N": r.force_N, "contact_tangential_N": r.tangential_N, "patch_mm": r.patch_mm,
            "patch_z_mm": r.patch_z_mm, "held_s": t_held, "contact_s": t_contact, "ratio": t_contact / t_held,
            "contact_newton": r.newton_iterations, "contact_cuts": r.cuts}


if __name__ == "__main__":
    import sys

    args = sys.argv[1:]
    what = [a for a in args if "=" not in a] or ["mesh", "tol", "penalty", "speed"]
    opts = dict(a.split("=", 1) for a in args if "=" in a)      # speed: mesh=LEVEL (default draft)
    out = {}
    if "mesh" in what:
        out["mesh"] = mesh_convergence()
    if "tol" in what:
        out["tol"] = tolerance_convergence()
    if "penalty" in what:
        out["penalty"] = penalty_convergence()
    if "speed" in what:
        out["speed"] = speed(opts.get("mesh", "draft"))
    print(json.dumps(out, indent=1, default=str))
