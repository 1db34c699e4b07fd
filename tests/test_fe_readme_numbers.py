"""FE numbers the README reports, checked against independent oracles (the paper's values, a closed form).

Fig. 7 (paper: in-field maximum 5.5 h at h_N = 0.088, field-off maximum 4.6 h at h_N = 0.106): a scan of
h_N = 0.07 … 0.12 in steps of 0.01 on the cheap ``coarse`` mesh with the ``draft`` preset's steps (4 per
temperature stage, 1 per field ramp; its tip error is below 2.2 % against the converged reference, see
fe/presets.py) and a parabola through the three points around each maximum.

* In-field maximum within 4 % of 5.5: the README's reproduction (mesh default) is +1.0 %, plus ≤ 2.2 % for
  the coarse mesh and steps and < 0.5 % for the parabola.
* h_N of both maxima within 0.005 of the paper's: the README's runs differ by 0.0016 and 0.0008; the
  parabola through points 0.01 apart adds ≤ 0.002.
* Field-off maximum: ours is 6.2 % *below* the paper's 4.6 (mesh default, README; unexplained: the paper's
  P1 mesh and steps are not given) and 7–8 % below on this coarse mesh. The test accepts −10 % … +3 %: it
  guards against the gap growing, it does not claim agreement.

Measured: in field 5.501 h at h_N = 0.0856, field off 4.248 h at 0.1064 (−7.7 %); the six runs take 2.5 s
of CPU, 7–8 s of wall time on 2 cores shared with other jobs (hence marked slow).
"""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.fe import Cantilever, Geometry, MAEParams, Model, SolverSettings, paper_program
from gripper_twin.fe.analytic import mae_young_poisson, plane_strain_modulus
from gripper_twin.fe.grip import grip_force

H_N = np.round(np.arange(0.07, 0.1201, 0.01), 3)


def _peak(x, y):
    """Vertex of the parabola through the three samples around the largest one."""
    i = int(np.clip(np.argmax(y), 1, len(y) - 2))
    c = np.polyfit(x[i - 1:i + 2], y[i - 1:i + 2], 2)
    assert c[0] < 0.0
    xm = -c[1] / (2.0 * c[0])
    assert x[i - 1] <= xm <= x[i + 1]
    return float(xm), float(np.polyval(c, xm))


@pytest.fixture(scope="module")
def fig7():
    on, off = [], []
    for h in H_N:
        res = Cantilever(Model(geometry=Geometry(h_N=float(h)), solver=SolverSettings(mesh="coarse"))).run(
            paper_program(H=0.1, steps=4, field_steps=1))
        on.append(res.stages["cooled"].tip_uy)
        off.append(res.stages["field_off"].tip_uy)
    return _peak(H_N, np.array(on)), _peak(H_N, np.array(off))


@pytest.mark.slow
def test_fig7_in_field_maximum_matches_the_paper(fig7):
    (h, u), _ = fig7
    assert abs(u - 5.5) / 5.5 < 0.04
    assert abs(h - 0.088) < 0.005


@pytest.mark.slow
def test_fig7_field_off_maximum_against_the_paper(fig7):
    _, (h, u) = fig7
    assert -0.10 < (u - 4.6) / 4.6 < 0.03  # known gap −6.2 % (README), see the module doc
    assert abs(h - 0.106) < 0.005


@pytest.mark.parametrize("length", [10.0, 20.0])
def test_blocked_force_of_a_straight_mae_finger(length):
    """§4's blocked-force machinery (fe/grip.py: hold the end face, ramp the field, integrate the reaction)
    against a closed form. A straight pure-MAE finger (h_N = 0; programming does nothing without NiTi) under
    the linearised couple c = M̄r·H̄ is an Euler–Bernoulli beam clamped at both ends under a uniform
    distributed couple m = c·h per unit length. Its energy ∫½EI w''² − ∫ m w' = ∫½EI w''² − m[w(L) − w(0)]
    has the couple doing no work when both ends are held, so w ≡ 0, M ≡ 0, and moment balance needs a
    uniform shear V = −m: each end carries a transverse force of magnitude m, independent of L and EI.
    Shear flexibility (Timoshenko, Φ = 12EI/(κGA L²) = E'h²/(κ G L²), κ = 5/6) lowers it to m/(1 + Φ). The
    2-D solution must lie between the two and approach m as (h/L)²."""
    H = 0.01  # linear regime: tip rotations of the free finger would be ~ α/2 = 0.02 rad
    g = grip_force(Model(geometry=Geometry(length=length, h_N=0.0), solver=SolverSettings(mesh="coarse")),
                   H_program=0.0, H_grip=H, steps=1)
    m = MAEParams().Mr * H
    E, nu = mae_young_poisson(MAEParams().lam)
    phi = plane_strain_modulus(E, nu) / (5.0 / 6.0 * length ** 2)
    assert m / (1.0 + phi) < g.fy < m        # f_y > 0: toward the MAE side, the side the finger closes to
    assert abs(g.fx) < 1e-2 * m
    assert 1.0 - g.fy / m < 2.5 * (10.0 / length) ** 2 * 1e-2  # O((h/L)²): 2.0 % at l = 10 h, 0.5 % at 20 h
