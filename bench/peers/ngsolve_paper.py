"""NGSolve peer of the 2-D solver for issue 17's speed comparison (a stand-alone script, not part of the package).

The paper's model at the solver's settings: plane strain, P2 on a structured mesh of nx × (nN + nM) cells split
into triangles, two material regions (``niti``: 0 ≤ y ≤ h_N, ``mae`` above), St Venant–Kirchhoff in both
layers (MAE λ = 100, G = 1; NiTi with the Reuss moduli of eq. (5) at the step's martensite fraction), the
paper's magnetic term (the dead body couple M_r·H_y on the infinitesimal rotation, eq. (7)/(8) with
R = g + skew ∇u) on the MAE region, the NiTi phase strain as an eigenstrain updated explicitly after each
converged step (eq. (3) integrated over the step with the deviatoric stress of the step start; κ = 0, so φ
depends on Θ only). Program: field 0 → 0.1 at 313 K, cooling to 293 K, field off, ``--steps`` steps per stage.
Newton with the exact tangent (NGSolve's linearisation of the compiled energy), NGSolve's sparse Cholesky
factorised symbolically once and numerically per iteration (``Inverse`` once, then ``Update()``), stopping as
``gripper_twin.fe.solver.converged`` does (increment ≤ 1e-9·(1 + max|u|), or Hairer & Wanner's estimate
θ/(1 − θ)·|du| of the error left once Newton contracts, and residual ≤ 1e-9 × the step's largest residual:
without a predictor the first residual is the load increment, below the round-off floor × 1e9). One thread.

What a competent NGSolve user writes for these settings, and what the first version of this script
(commit 57a1279) did instead (measured in the README, "Speed"): one energy per material region
(``mesh.MaterialCF``: each element evaluates its own law, one C++ compile for both) instead of one energy
with an ``IfPos`` switch that evaluates both laws at every point; the factorisation reused (``Update()``) instead of a new ``Inverse`` (ordering, symbolic and
numeric factorisation) per Newton iteration; the phase strain only on the NiTi region. Kept: the energy
compiled to C++ (``--no-realcompile``: interpreted, no compile time, slower assembly), sparse Cholesky (the
wheel's UMFPACK is 6–8× slower on this matrix; the wheel has no PARDISO/MKL).

Differences from the package's solver (they change the numbers, not the work per iteration): uniform cells in
x (the package grades them toward the clamp), the phase strain stored in an L2 space of order 2 (projected)
instead of at quadrature points, the explicit instead of the exponential-trapezoid integrator of eq. (3), no
predictor and no finite-rotation completion (more Newton iterations).

Run (NGSolve from its wheel in its own venv)::

    python3 -m venv /work/venv-ngs && /work/venv-ngs/bin/pip install ngsolve
    PATH=/work/venv-ngs/bin:$PATH /work/venv-ngs/bin/python bench/peers/ngsolve_paper.py --mesh 100,4,8 --steps 20

(``ngscxx``, NGSolve's compiler wrapper, is in the venv's bin; the energies are compiled to C++ once, ``compile_s``.)

Prints one JSON line: dofs, Newton iterations, wall times (process, imports, set-up, compile, run), the
process's CPU time and its compiler's, and per Newton iteration the means of assembly (residual + linearisation), numeric
factorisation and solve (wall ms; ``cpu_ms`` the same in CPU time), and the phase-strain updates in all.
"""
from __future__ import annotations

import argparse
import json
import math
import resource
import time

T_START = time.perf_counter()

import ngsolve as ng  # noqa: E402
import numpy as np  # noqa: E402
from ngsolve.meshes import MakeStructured2DMesh  # noqa: E402

T_IMPORTED = time.perf_counter()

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


def two_layer_mesh(nx: int, nn: int, nm: int):
    """Structured triangles on [0, l] × [0, 1] (nx cells in x; nN in the NiTi layer, nM in the MAE), the
    regions ``niti`` (index 1) and ``mae`` (index 2), the boundary ``left`` the clamp."""
    ny = nn + nm

    def ymap(s):  # s ∈ [0, 1] of the structured mesh → nN cells in the NiTi layer, nM in the MAE
        t = s * ny
        return t / nn * H_N if t <= nn else H_N + (t - nn) / nm * (1 - H_N)

    ngm = MakeStructured2DMesh(quads=False, nx=nx, ny=ny, mapping=lambda x, y: (L * x, ymap(y))).ngmesh
    ngm.SetMaterial(1, "niti")
    ngm.SetMaterial(2, "mae")
    pts = ngm.Points()
    for el in ngm.Elements2D():
        if sum(pts[v][1] for v in el.vertices) / 3.0 > H_N:
            el.index = 2
    return ng.Mesh(ngm)


class Clock:
    """Accumulated wall and CPU seconds per named part."""

    def __init__(self):
        self.wall, self.cpu = {}, {}

    def __call__(self, name, fn, *a):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn(*a)
        self.wall[name] = self.wall.get(name, 0.0) + time.perf_counter() - t0
        self.cpu[name] = self.cpu.get(name, 0.0) + time.process_time() - c0
        return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mesh", default="100,4,8", help="nx,nN,nM cells (default 100,4,8: 10 050 dofs)")
    ap.add_argument("--steps", type=int, default=20, help="load steps per stage")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--H", type=float, default=H_FIELD, help="field of the program (dimensionless, default 0.1)")
    ap.add_argument("--inverse", default="sparsecholesky", help="NGSolve inverse type (default sparsecholesky)")
    ap.add_argument("--no-realcompile", action="store_true",
                    help="interpret the compiled energy instead of compiling it to C++ (needs ngscxx on PATH)")
    args = ap.parse_args()
    t_setup = time.perf_counter()
    nx, nn, nm = (int(v) for v in args.mesh.split(","))
    ng.SetNumThreads(args.threads)
    mesh = two_layer_mesh(nx, nn, nm)
    fes = ng.VectorH1(mesh, order=2, dirichlet="left")
    u, v = fes.TnT()
    gfu = ng.GridFunction(fes)
    # phase strain (xx, yy, zz, xy) on the NiTi region, discontinuous
    fe_e = ng.L2(mesh, order=2, definedon=mesh.Materials("niti")) ** 4
    e_ph = ng.GridFunction(fe_e)
    tmp = ng.GridFunction(fe_e)
    niti_region = mesh.Materials("niti")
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
    # the paper's magnetic term: −H·(R M_r), R = g + skew ∇u, M_r = (Mr, 0), H = (0, H_y): −Mr·H_y·ω(u)
    omega = 0.5 * (ng.Grad(u)[1, 0] - ng.Grad(u)[0, 1])
    t_setup = time.perf_counter() - t_setup
    t_compile = time.perf_counter()
    rc = not args.no_realcompile
    a = ng.BilinearForm(fes, symmetric=True)
    # bonus_intorder=2: order-4 rule (6 points, as the package's intorder 4); NGSolve's default order 2 under-
    # integrates the stiff NiTi layer (tip 31 % too compliant at 20 × (2 + 4), linear regime)
    # one energy, region by region (MaterialCF evaluates only its region's law; one C++ compile for both)
    energy = mesh.MaterialCF({"niti": psi_niti, "mae": psi_mae - MR * hy * omega})
    a += ng.Variation(energy.Compile(realcompile=rc, wait=True) * ng.dx(bonus_intorder=2))
    a.AssembleLinearization(gfu.vec)
    t_compile = time.perf_counter() - t_compile
    compile_children_cpu = _children_cpu()
    res = gfu.vec.CreateVector()
    du = gfu.vec.CreateVector()
    free = fes.FreeDofs()
    mask = np.asarray(free, dtype=bool)
    clock = Clock()
    newton = 0
    inv = None

    def assemble():
        a.Apply(gfu.vec, res)
        a.AssembleLinearization(gfu.vec)

    def factorise():
        nonlocal inv
        if inv is None:   # ordering and symbolic factorisation once (the pattern never changes)
            inv = a.mat.Inverse(free, inverse=args.inverse)
        else:
            inv.Update()

    def solve():
        du.data = inv * res

    def solve_step():
        nonlocal newton
        ref = None
        small = False
        du_prev = None
        for _ in range(26):
            clock("assembly", assemble)
            nr = float(np.linalg.norm(res.FV().NumPy()[mask]))
            ref = max(nr, 1e-30) if ref is None else max(ref, nr)   # the step's largest residual
            if DEBUG:
                print(newton, nr, small)
            if small and nr <= 1e-9 * ref:
                return
            clock("factorisation", factorise)
            clock("solve", solve)
            gfu.vec.data -= du
            newton += 1
            dn = float(np.abs(du.FV().NumPy()).max())
            tol = 1e-9 * (1.0 + float(np.abs(gfu.vec.FV().NumPy()).max()))
            small = dn <= tol
            if not small and du_prev:   # Hairer & Wanner, as gripper_twin.fe.solver.newton
                theta = dn / du_prev
                small = theta < 0.5 and theta / (1.0 - theta) * dn <= tol
            du_prev = dn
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
        tmp.Set(new.Compile(), definedon=niti_region)   # L2 projection, element by element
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
        clock("phase_update", phase_update, theta, phi, phi_new)   # explicit: with the stress of the step start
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
    per_it = lambda d, k: round(1e3 * d.get(k, 0.0) / max(newton, 1), 2)  # noqa: E731
    print(json.dumps({"peer": "ngsolve", "version": ng.__version__, "dofs": fes.ndof, "steps_per_stage": n,
                      "inverse": args.inverse, "realcompile": rc, "newton_iterations": newton,
                      "process_s": round(t_end - T_START, 3), "process_cpu_s": round(time.process_time(), 3),
                      "compiler_cpu_s": round(compile_children_cpu, 3),
                      "import_s": round(T_IMPORTED - T_START, 3), "setup_s": round(t_setup, 3),
                      "compile_s": round(t_compile, 3), "run_s": round(t_end - t_run, 3),
                      "assembly_ms_per_iteration": per_it(clock.wall, "assembly"),
                      "factorisation_ms_per_iteration": per_it(clock.wall, "factorisation"),
                      "solve_ms_per_iteration": per_it(clock.wall, "solve"),
                      "phase_update_s": round(clock.wall.get("phase_update", 0.0), 3),
                      "cpu_ms_per_iteration": {k: per_it(clock.cpu, k) for k in ("assembly", "factorisation", "solve")},
                      "tip_uy": {k: v for k, v in tip.items()}}))


def _children_cpu() -> float:
    """User + system CPU seconds of finished child processes (the C++ compiler of ``realcompile``)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _tip(gfu, mesh) -> float:
    return float(gfu(mesh(L, 0.5))[1])


if __name__ == "__main__":
    main()
