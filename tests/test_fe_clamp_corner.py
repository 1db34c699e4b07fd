"""The clamped top corner of the finger is a singular point: a 90° clamped–free wedge (README "The 3-D finger",
clamped corner). Its strains grow like r^(λ − 1) with λ Williams' (1952) smallest eigenvalue of the clamped–free
wedge (0.7112 for ν = 0.3, 0.597 for ν = 0.495), so the strain at the quadrature point nearest the corner grows
like d^(λ − 1) as the corner cell d shrinks (geometrically similar corner cells): no mesh limit, which is why the
SVK MAE's compression there eventually passes any stability limit.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripper_twin.bench.clamp_corner import williams_exponent
from gripper_twin.fe.mesh import MeshSpec, grading_for_first_cell
from gripper_twin.fe.params import Geometry, MAEParams, Model, SolverSettings
from gripper_twin.fe.program import LoadState, Program, Segment
from gripper_twin.fe.solver import Cantilever


def _corner_strain(n: int, lam: float) -> tuple[float, float]:
    """|E| at the quadrature point nearest the top clamped corner of a pure-MAE finger with square corner cells of
    side 1/n (n uniform rows, clamp grading chosen for dx0 = 1/n), under a small field (linear regime); and that
    point's distance from the corner / the cell side."""
    spec = MeshSpec(40, 1, n - 1, size_ratio=1.0, clamp_grading=grading_for_first_cell(10.0, 40, 1.0 / n))
    model = Model(geometry=Geometry(h_N=0.0), mae=dataclasses.replace(MAEParams(), lam=lam),
                  solver=SolverSettings(mesh=spec))
    f = Cantilever(model)
    prog = Program((Segment("field_on", 1, H=0.002, field_angle=90.0),), LoadState(H=0.0, field_angle=90.0, Theta=313.0))
    u = f.run(prog).final_state.u
    k = f.group_kinematics(f.g_mae, u)
    xq = f.g_mae.xq.reshape(-1, 2)
    r = np.hypot(xq[:, 0], xq[:, 1] - 1.0)
    i = int(np.argmin(r))
    return float(np.sqrt((k.E.reshape(-1, 4) ** 2).sum(axis=1))[i]), float(r[i] * n)


def test_williams_exponent_of_the_clamped_free_right_angle():
    assert williams_exponent(0.3) == pytest.approx(0.7112, abs=2e-4)     # Williams (1952), clamped–free, 90°
    assert 0.5 < williams_exponent(0.495) < williams_exponent(0.3) < 1.0   # singular, stronger when incompressible


def test_the_corner_strain_grows_with_the_williams_exponent():
    # ν = 0.3 (λ = 1.5 G): measured slopes −0.282 (n 8 → 16), −0.293 (16 → 32) against λ − 1 = −0.289
    (e1, r1), (e2, r2) = _corner_strain(16, 1.5), _corner_strain(32, 1.5)
    assert r1 == pytest.approx(r2, rel=1e-9)                               # the same point of a similar cell
    slope = np.log(e2 / e1) / np.log(0.5)
    assert slope == pytest.approx(williams_exponent(0.3) - 1.0, abs=0.03)


def test_the_nearly_incompressible_corner_is_more_singular():
    # the paper's MAE (λ = 100 G, ν = 0.495): slopes −0.524, −0.476, −0.438 (n 8 → 16 → 32 → 64), approaching
    # λ − 1 = −0.403 from the steep side (P2's pre-asymptotic range at near incompressibility)
    e1, e2 = _corner_strain(16, 100.0)[0], _corner_strain(32, 100.0)[0]
    slope = np.log(e2 / e1) / np.log(0.5)
    assert williams_exponent(0.495) - 1.0 - 0.12 < slope < williams_exponent(0.3) - 1.0
