"""2-D magnetic options: ``zhao`` (Zhao et al. 2019's −B·(F M_r)) and the direction of M_r (``Mr_angle``).

References: the zhao load is the end-face traction M·B along B (NOTES, divergence theorem); with it the magnetic
cantilever is the tip-load elastica (Mattiasson) with the plane-strain modulus E' = E/(1 − ν²); the linear
term depends on M_r × H only, the polar one on the angle between M_r and H only.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from skfem import FacetBasis, LinearForm

from gripper_twin.fe import Cantilever, Geometry, MAEParams, Model, Program, Segment, SolverSettings
from gripper_twin.fe.analytic import mae_young_poisson, magnetic_elastica, plane_strain_modulus
from gripper_twin.fe.program import LoadState

E, NU = mae_young_poisson(100.0)
EI_PS = plane_strain_modulus(E, NU) / 12.0


def cantilever(length=30.0, mesh=(60, 1, 3), pattern="diag", **mae):
    return Cantilever(Model(geometry=Geometry(length=length, h_N=0.0), mae=MAEParams(**mae),
                            solver=SolverSettings(mesh=mesh, pattern=pattern)))


def field_on(cl, H, angle=90.0, steps=1):
    return cl.run(Program((Segment("on", steps, H=H, field_angle=angle),), LoadState(H=0.0, field_angle=angle))).stages["on"]


def test_zhao_load_is_the_end_face_traction():
    cl = cantilever(length=4.0, mesh=(8, 1, 3), magnetization="zhao")
    load = LoadState(H=0.3, field_angle=70.0)
    f = cl.external_force(load)
    fb = FacetBasis(cl.mesh, cl.basis.elem, facets=cl.mesh.facets_satisfying(lambda x: np.isclose(x[0], 4.0)), intorder=4)
    s = LinearForm(lambda v, w: v).assemble(fb)
    Mr = MAEParams().Mr
    free = ~np.isclose(np.repeat(cl.basis.doflocs[0], 2), 0.0)
    expected = np.zeros_like(f)
    expected[0::2], expected[1::2] = Mr * load.Hx * s, Mr * load.Hy * s
    np.testing.assert_allclose(f[free], expected[free], rtol=0, atol=1e-13)


def test_zhao_tip_load_gives_the_plane_strain_elastica():
    # α = M B h L²/EI' = 3 on L = 30 (as the linear-term elastica test of test_fe_physics; its bounds)
    alpha, L = 3.0, 30.0
    Mr = MAEParams().Mr
    rec = field_on(cantilever(magnetization="zhao"), alpha * EI_PS / (L ** 2 * Mr), steps=4)
    _, y_e, th_e = magnetic_elastica(alpha)
    assert rec.tip_uy / L == pytest.approx(y_e, rel=0.015)
    assert rec.tip_rotation == pytest.approx(th_e, rel=0.01)


def test_linear_and_zhao_agree_at_small_rotation():
    # same moment, different shear force: E h²/(8 κ G L²) ≈ 0.05 % at L = 30
    a = field_on(cantilever(magnetization="linear"), 1e-5)
    b = field_on(cantilever(magnetization="zhao"), 1e-5)
    assert b.tip_uy == pytest.approx(a.tip_uy, rel=0.003)


@pytest.mark.parametrize("magnetization", ["linear", "polar"])
def test_rotating_magnetization_and_field_together_changes_nothing(magnetization):
    # M_r along +y and H along −x: M_r × H and the angle from M_r to H are those of M_r along +x, H along +y
    H = 0.5 * EI_PS / (30.0 ** 2 * MAEParams().Mr)
    a = field_on(cantilever(magnetization=magnetization), H, steps=2)
    b = field_on(cantilever(magnetization=magnetization, Mr_angle=math.pi / 2), H, angle=180.0, steps=2)
    assert b.tip_uy == pytest.approx(a.tip_uy, rel=1e-8)
    assert b.tip_rotation == pytest.approx(a.tip_rotation, rel=1e-8)


def test_magnetization_along_the_field_gives_no_torque():
    # M_r parallel to H (both along y): no couple (linear), and for zhao tractions ±M B on the top and bottom
    # faces that stretch the strip through its thickness, symmetrically (mirror-symmetric mesh): no deflection
    for mag in ("linear", "zhao"):
        rec = field_on(cantilever(length=10.0, mesh=(20, 2, 2), pattern="x", magnetization=mag, Mr_angle=math.pi / 2), 0.1)
        assert abs(rec.tip_uy) < 1e-10
        assert (rec.tip_ux < -1e-3) == (mag == "zhao")   # the thickness stretch shortens the strip (ν ≈ ½)
