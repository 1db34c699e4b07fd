"""fe/response.py through the solver's public tangent operations: the tip compliance of a straight pure-MAE
cantilever against Euler–Bernoulli, C = [[L³/3EI, L²/2EI], [L²/2EI, L/EI]] for (f_y, m) → (u_y, θ).

EI = E'h³/12 (plane strain). On the coarse mesh the FE is 1–3 % stiffer than the beam (the draft preset's
discretisation error is ≤ 2.2 %, fe/presets.py); shear flexibility would make it softer, by ≈ 1 % at l = 10 h.
Hence 4 %. Both linear solvers must give the same compliance.
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.fe import Cantilever, Geometry, Model, SolverSettings
from gripper_twin.fe.analytic import bilayer_bending_stiffness, mae_young_poisson
from gripper_twin.fe.linsolve import pardiso_available
from gripper_twin.fe.response import tip_compliance


def _compliance(solver, L=10.0):
    c = Cantilever(Model(geometry=Geometry(length=L, h_N=0.0), solver=SolverSettings(mesh="coarse", linear_solver=solver)))
    return tip_compliance(c, c.initial_state())


def test_tip_compliance_of_a_straight_mae_beam():
    L = 10.0
    E, nu = mae_young_poisson(100.0)
    EI, _ = bilayer_bending_stiffness(0.0, 1.0, 0.3, E, nu)
    C = _compliance("superlu", L)
    eb = {(1, 1): L ** 3 / (3 * EI), (2, 2): L / EI, (1, 2): L ** 2 / (2 * EI), (2, 1): L ** 2 / (2 * EI)}
    for (i, j), ref in eb.items():
        assert C[i, j] == pytest.approx(ref, rel=0.04), (i, j)
    assert C[1, 2] == pytest.approx(C[2, 1], rel=5e-3)  # reciprocity (up to the chord definition of θ)


@pytest.mark.skipif(not pardiso_available(), reason="MKL (mkl_rt) not found: PARDISO not compared")
def test_both_solvers_give_the_same_compliance():
    np.testing.assert_allclose(_compliance("pardiso"), _compliance("superlu"), rtol=1e-7, atol=1e-12)
