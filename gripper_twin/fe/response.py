"""Static response of a converged state: centreline and tangent tip stiffness (from the FE tangent).

The tip stiffness is the inverse of the compliance C (3×3) that maps small end-face loads
(f_x, f_y per unit width, moment m per unit width; the same distributions as program tip loads) to the
end-face kinematics (u_x, u_y of the midpoint, rotation). C comes from solving the FE tangent at the
converged state with the three load vectors — one factorisation, three solves — not from finite
differences of FE runs. Works for the 2-D :class:`~.solver.Cantilever` and the 3-D :class:`~.finger3d.Finger3D`. Dimensionless: force per width in G_MAE·h, lengths in h.
"""
from __future__ import annotations

import numpy as np

from . import niti
from .solver import Cantilever, SolverState


def centreline_probe(c: Cantilever, n_points: int):
    """Probe matrix for the mid-thickness line y = 1/2 (in 3-D at mid-width) at ``n_points`` equally spaced x
    in [0, l]."""
    L = c.model.geometry.length
    x = np.linspace(0.0, L, n_points)
    x[-1] -= 1e-10
    x[0] += 1e-10
    pts = [x, np.full_like(x, 0.5)]
    if c.dim == 3:   # the mid-width plane z = 0 (the half model's boundary: nudged inside)
        pts.append(np.full_like(x, 1e-10 if getattr(c, "half", True) else 0.0))
    return x, c.basis.probes(np.stack(pts)).tocsr()


def centreline(c: Cantilever, state: SolverState, probe) -> np.ndarray:
    """(n, 2) x–y displacement of the mid-thickness line at the probe points."""
    d = c.dim
    return np.stack([probe @ state.u[0::d], probe @ state.u[1::d]], axis=1)


def tip_kinematics_jacobian(c: Cantilever, u: np.ndarray) -> np.ndarray:
    """3×ndof derivative of (tip u_x, tip u_y, rotation) of :meth:`Cantilever.tip_kinematics` w.r.t. the dofs.

    Exact: u_x, u_y are linear in the dofs, and the rotation θ = atan2(−dx, dy) of the end-face chord is
    differentiated analytically, ∂θ/∂dx = −dy/r², ∂θ/∂dy = dx/r² (r² = dx² + dy²)."""
    P = c.tip_probe  # rows: midpoint, bottom, top
    d = c.dim
    J = np.zeros((3, c.ndof))
    J[0, 0::d] = P[0].toarray().ravel()
    J[1, 1::d] = P[0].toarray().ravel()
    # rotation θ = atan2(−dx, dy), dx = ux_top − ux_bot, dy = 1 + uy_top − uy_bot
    ux = P @ u[0::d]
    uy = P @ u[1::d]
    dx = ux[2] - ux[1]
    dy = 1.0 + uy[2] - uy[1]
    r2 = dx * dx + dy * dy
    dth_ddx = -dy / r2
    dth_ddy = dx / r2
    top = P[2].toarray().ravel()
    bot = P[1].toarray().ravel()
    J[2, 0::d] = dth_ddx * (top - bot)
    J[2, 1::d] = dth_ddy * (top - bot)
    return J


def tip_compliance(c: Cantilever, state: SolverState) -> np.ndarray:
    """3×3 tangent compliance of the free end at a converged state (no transformation during the probe)."""
    coeffs = None
    if c.g_niti.n_elements:
        coeffs = niti.step_coefficients(c.model.niti, state.niti, state.load.Theta, c.model.solver.integrator)
        if np.any(coeffs.forward | coeffs.reverse):
            # probing a state that is mid-transformation: freeze it (elastic tangent at the current φ)
            frozen = state.niti.copy()
            coeffs = niti.step_coefficients(c.model.niti, frozen, _neutral_temperature(c, state), c.model.solver.integrator)
    cons = c.constraints(None, state.u)
    solver, sc = c.factor_tangent(state.u, c.laws(coeffs, state.load), cons)
    loads = np.stack([c.tip_force_vectors[0], c.tip_force_vectors[1], c.tip_moment_vector])
    J = tip_kinematics_jacobian(c, state.u)
    C = np.zeros((3, 3))
    for j in range(3):
        x = np.zeros(c.ndof)
        x[sc.free] = solver.solve(loads[j][sc.free])
        C[:, j] = J @ x
    return C


def _neutral_temperature(c: Cantilever, state: SolverState) -> float:
    """A temperature at which no point transforms from the current state (between the branches)."""
    p = c.model.niti
    return 0.5 * (p.Ms + p.As) if p.As > p.Ms else state.load.Theta
