"""The sparse direct solver of the 3-D finger's tangent: :mod:`.linsolve`'s, with the fill-reducing ordering
that suits a 3-D solid.

:class:`.linsolve.PardisoSolver` orders its Cholesky factorisation by minimum degree (AMD, iparm(2) = 0),
measured the cheaper one on the 2-D strip. On the 3-D finger nested dissection (METIS, iparm(2) = 2) needs
far fewer operations, and the gap grows with the mesh (PARDISO's own counts on the paper finger's tangent,
w = 2 h, hex20r, README "Speed" of the 3-D finger): 2.43 vs 2.20 Gflop at 14 680 free dofs, 57.0 vs
20.9 Gflop (40.0 vs 26.9 million nonzeros in L) at 47 503. The indefinite (Bunch–Kaufman) handle already
uses METIS. Everything else (Cholesky first, LDLᵀ with the exact inertia when it fails, the symbolic
analysis reused per pattern) is :class:`.linsolve.PardisoSolver`'s.
"""
from __future__ import annotations

from .linsolve import PardisoSolver, make_solver

#: iparm(2) of the Cholesky handle in 3-D: 2 = nested dissection (METIS)
ORDERING_3D = 2


def make_solver3d(name: str = "auto"):
    """:func:`.linsolve.make_solver` for a 3-D tangent: PARDISO with nested-dissection ordering (module doc);
    SuperLU unchanged."""
    solver = make_solver(name)
    if isinstance(solver, PardisoSolver):
        solver._chol.iparm[1] = ORDERING_3D
    return solver
