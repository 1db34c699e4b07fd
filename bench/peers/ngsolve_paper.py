"""NGSolve peer of the 2-D solver for issue 17's speed comparison (a stand-alone script, not part of the package).

The paper's model at the solver's settings: plane strain, P2 on a structured mesh of nx × (nN + nM) cells split
into triangles (NiTi 0 ≤ y ≤ h_N, MAE above), St Venant–Kirchhoff in both layers (MAE λ = 100, G = 1; NiTi with
the Reuss moduli of eq. (5) at the step's martensite fraction), the paper's magnetic term (the dead body couple
M_r·H_y on the infinitesimal rotation, eq. (7)/(8) with R = g + skew ∇u), the NiTi phase strain as an
eigenstrain updated explicitly after each converged step (eq. (3) integrated over the step with the
deviatoric stress of the step start; κ = 0, so φ depends on Θ only). Program: field 0 → 0.1 at 313 K, cooling
to 293 K, field off, ``--steps`` steps per stage. Newton with the exact tangent (NGSolve's symbolic
linearisation of the compiled energy), sparse Cholesky, stopping as in ``gripper_twin.fe.solver.converged``
(increment ≤ 1e-9·(1 + max|u|) and residual ≤ 1e-9 × the step's largest residual: without a predictor the
first residual is the load increment, below the round-off floor × 1e9). One thread.

Differences from the package's solver (they change the numbers, not the work per iteration): uniform cells in
x (the package grades them toward the clamp), the phase strain stored in an L2 space of order 2 (projected)
instead of at quadrature points, the explicit instead of the exponential-trapezoid integrator of eq. (3).

Run (NGSolve from its wheel in its own venv)::

    python3 -m venv /work/venv-ngs && /work/venv-ngs/bin/pip install ngsolve
    PATH=/work/venv-ngs/bin:$PATH /work/venv-ngs/bin/python bench/peers/ngsolve_paper.py --mesh 100,4,8 --steps 20

(``ngscxx``, NGSolve's compiler wrapper, is in the venv's bin; the energy is compiled to C++ once, ``compile_s``.)

Prints one JSON line: dofs, Newton iterations, wall times (process, compile, run) and per-iteration means of
assembly (linearisation + residual) and factorisation + solve.
"""
from __future__ import annotations

import argparse
import json
import math
import time

T_START = time.perf_counter()

import ngsolve as ng  # noqa: E402
from ngsolve.meshes import MakeStructured2DMesh  # noqa: E402

# paper parameters, dimensionless (h = 1, G_MAE = 1): gripper_twin.fe.params defaults
L, H_N = 10.0, 0.1
LAM_MAE, G_MAE, MR = 100.0, 1.0, 0.275
E_A, E_M, NU = 8.4e4, 2.8e4, 0.3
MS, MF = 313.0, 293.0
BETA, A0, C0 = 1.17e-3, 0.718, 0.283e-3
DEBUG = False
H_FIELD, THETA_HOT, THETA_COLD = 0.1, 313.0, 293.0


def reuss(phi):
    g_a, g_m = E_A / (2 * (1 + NU)), E_M / (2 * (1 + NU))
    e = 1.0 / (phi / E_M + (1 - phi) / E_A)
    g = 1.0 / (phi / g_m + (1 - phi) / g_a)
    return (e - 2 * g) * g / (3 * g - e), g


def phi_forward(theta):
    z = min(max((MS - theta) / (MS - MF), 0.0), 1.0)
    return 0.5 * (1 - math.cos(math.pi * z))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default="100,4,8", help="nx,nN,nM cells (default 100,4,8: 10 050 dofs)")
    ap.add_argument("--steps", type=int, default=20, help="load steps per stage")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--H", type=float, default=H_FIELD, help="field of the program (dimensionless, default 0.1)")
    ap.add_argument("--no-realcompile", action="store_true",
                    help="interpret the compiled energy instead of compiling it to C++ (needs ngscxx on PATH)")
    args = ap.parse_args()
    nx, nn, nm = (int(v) for v in args.mesh.split(","))
    ng.SetNumThreads(args.threads)
    ny = nn + nm

    def ymap(s):  # s ∈ [0, 1] of the structured mesh → nN cells in the NiTi layer, nM in the MAE
        t = s * ny
        return t / nn * H_N if t <= nn else H_N + (t - nn) / nm * (1 - H_N)

    mesh = MakeStructured2DMesh(quads=False, nx=nx, ny=ny, mapping=lambda x, y: (L * x, ymap(y)))
    fes = ng.VectorH1(mesh, order=2, dirichlet="left")
    u, v = fes.TnT()
    gfu = ng.GridFunction(fes)
    # phase strain (xx, yy, zz, xy) and its update, in a discontinuous space
    fe_e = ng.L2(mesh, order=2) ** 4
    e_ph = ng.GridFunction(fe_e)
    niti = ng.IfPos(H_N - ng.y, 1.0, 0.0)
    lam_n, g_n = ng.Parameter(0.0), ng.Parameter(0.0)
    lam0, g0 = reuss(0.0)
    lam_n.Set(lam0)
    g_n.Set(g0)
    hy = ng.Parameter(0.0)

    I2 = ng.Id(2)
    ein = ng.CoefficientFunction((e_ph[0], e_ph[3], e_ph[3], e_ph[1]), dims=(2, 2))

    def elastic_strain(w):
        """Green–Lagrange strain of w (E_zz = 0) minus the in-plane phase strain, and the elastic trace."""
        F = I2 + ng.Grad(w)
        Ee = 0.5 * (F.trans * F - I2) - ein
        return Ee, Ee[0, 0] + Ee[1, 1] - e_ph[2]

    F = I2 + ng.Grad(u)
    E = 0.5 * (F.trans * F - I2)
    Ee, tr_e = elastic_strain(u)
    psi_niti = 0.5 * lam_n * tr_e ** 2 + g_n * (ng.InnerProduct(Ee, Ee) + e_ph[2] ** 2)
    psi_mae = 0.5 * LAM_MAE * ng.Trace(E) ** 2 + G_MAE * ng.InnerProduct(E, E)
    psi = niti * psi_niti + (1 - niti) * psi_mae
    # the paper's magnetic term: −H·(R M_r), R = g + skew ∇u, M_r = (Mr, 0), H = (0, H_y): −Mr·H_y·ω(u)
    omega = 0.5 * (ng.Grad(u)[1, 0] - ng.Grad(u)[0, 1])
    t_compile = time.perf_counter()
    energy = (psi - (1 - niti) * MR * hy * omega).Compile(realcompile=not args.no_realcompile, wait=True)
    a = ng.BilinearForm(fes, symmetric=True)
    # bonus_intorder=2: order-4 rule (6 points, as the package's intorder 4); NGSolve's default order 2 under-
    # integrates the stiff NiTi layer (tip 31 % too compliant at 20 × (2 + 4), linear regime)
    a += ng.Variation(energy * ng.dx(bonus_intorder=2))
    a.AssembleLinearization(gfu.vec)
    t_compile = time.perf_counter() - t_compile
    res = gfu.vec.CreateVector()
    du = gfu.vec.CreateVector()
    free = fes.FreeDofs()
    timing = {"assembly": 0.0, "solve": 0.0}
    newton = 0

    def solve_step():
        nonlocal newton
        ref = None
        small = False
        for _ in range(26):
            t0 = time.perf_counter()
            a.Apply(gfu.vec, res)
            a.AssembleLinearization(gfu.vec)
            timing["assembly"] += time.perf_counter() - t0
            nr = _masked(res, free)
            ref = max(nr, 1e-30) if ref is None else max(ref, nr)   # the step's largest residual
            if DEBUG:
                print(newton, nr, small)
            if small and nr <= 1e-9 * ref:
                return
            t0 = time.perf_counter()
            inv = a.mat.Inverse(free, inverse="sparsecholesky")
            du.data = inv * res
            timing["solve"] += time.perf_counter() - t0
            gfu.vec.data -= du
            newton += 1
            un = gfu.vec.FV().NumPy()
            small = float(abs(du.FV().NumPy()).max()) <= 1e-9 * (1.0 + float(abs(un).max()))
        raise RuntimeError("Newton did not converge")

    def phase_update(theta, phi_old, phi_new):
        """Eq. (3) over the step, explicit in the stress: e ← A e + (A − 1)/a0 (β g + c0 dev T_n)."""
        dphi = phi_new - phi_old
        if dphi <= 0.0:
            return
        A = math.exp(A0 * dphi)
        B = (A - 1) / A0
        lam, g = lam_n.Get(), g_n.Get()
        # stress of the converged step (in-plane S and S_zz) and its deviator
        Eg, tr = elastic_strain(gfu)
        s = [lam * tr + 2 * g * Eg[0, 0], lam * tr + 2 * g * Eg[1, 1], lam * tr - 2 * g * e_ph[2], 2 * g * Eg[0, 1]]
        mean = (s[0] + s[1] + s[2]) / 3
        dev = [s[0] - mean, s[1] - mean, s[2] - mean, s[3]]
        gamma = [1.0, 1.0, 1.0, 0.0]
        new = ng.CoefficientFunction(tuple(A * e_ph[i] + B * (BETA * gamma[i] + C0 * dev[i]) for i in range(4)))
        tmp = ng.GridFunction(fe_e)
        tmp.Set(new)
        e_ph.vec.data = tmp.vec

    t_run = time.perf_counter()
    n = int(args.steps)
    phi = 0.0
    tip = {}
    for k in range(1, n + 1):          # field on at 313 K
        hy.Set(args.H * k / n)
        solve_step()
    tip["field_on"] = _tip(gfu, mesh)
    for k in range(1, n + 1):          # cooling in field
        theta = THETA_HOT + (THETA_COLD - THETA_HOT) * k / n
        phi_new = phi_forward(theta)
        lam, g = reuss(phi_new)
        phase_update(theta, phi, phi_new)   # explicit: with the stress of the converged step start
        lam_n.Set(lam)
        g_n.Set(g)
        phi = phi_new
        solve_step()
    tip["cooled"] = _tip(gfu, mesh)
    for k in range(1, n + 1):          # field off
        hy.Set(args.H * (1 - k / n))
        solve_step()
    tip["field_off"] = _tip(gfu, mesh)
    t_end = time.perf_counter()
    print(json.dumps({"peer": "ngsolve", "version": ng.__version__, "dofs": fes.ndof, "steps_per_stage": n,
                      "newton_iterations": newton, "process_s": round(t_end - T_START, 3),
                      "compile_s": round(t_compile, 3), "run_s": round(t_end - t_run, 3),
                      "assembly_ms_per_iteration": round(1e3 * timing["assembly"] / max(newton, 1), 2),
                      "solve_ms_per_iteration": round(1e3 * timing["solve"] / max(newton, 1), 2),
                      "tip_uy": {k: v for k, v in tip.items()}}))


def _masked(vec, free):
    import numpy as np

    return float(np.linalg.norm(vec.FV().NumPy()[np.asarray(free, dtype=bool)]))


def _tip(gfu, mesh) -> float:
    return float(gfu(mesh(L, 0.5))[1])


if __name__ == "__main__":
    main()
