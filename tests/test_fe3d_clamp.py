"""The 3-D finger's clamped corner on fine meshes (README "The 3-D finger", clamped corner).

At the end of the paper's cooling the SVK MAE at the clamped top corner is compressed to principal stretches of
0.3–0.5 in the cells nearest the clamp. Thin 20-node cells with 2×2×2 Gauss points ("hex20r") invert there
(measured on the 50k mesh (67, 4, 6, 5), clamp cell 0.044 h, and on (16, 1, 3, 1) with the same clamp cell),
while 3×3×3 points on the same mesh converge with a positive definite tangent. Finger3D therefore integrates the
MAE cells shorter than FULL_CLAMP_BELOW along x fully; the mesh levels (longer cells) are unchanged.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.fe.finger3d import FULL_CLAMP_BELOW, Finger3D
from gripper_twin.fe.mesh3d import MESH_LEVELS_3D, MeshSpec3D, make_mesh3d
from gripper_twin.fe.params import Geometry, Model, SolverSettings
from gripper_twin.fe.program import paper_program

# the 50k mesh's clamp cell (0.044 h) on the default level's cross-section: clamp grading 53.79 on nx = 16
THIN_CLAMP = MeshSpec3D(16, 1, 3, 1, clamp_grading=53.79)


def _model(mesh) -> Model:
    return Model(geometry=Geometry(width=2.0), solver=SolverSettings(dimension=3, mesh=mesh))


def test_every_mesh_level_keeps_reduced_integration_at_the_clamp():
    for level in MESH_LEVELS_3D:
        mesh, _ = make_mesh3d(Geometry(width=2.0), level)
        assert np.unique(mesh.p[0])[1] >= FULL_CLAMP_BELOW, level
    f = Finger3D(_model("medium"))
    assert f.g_mae_clamp is None and f.g_mae.W.shape[1] == 8


def test_a_thin_clamp_cell_gets_a_fully_integrated_mae_column():
    f = Finger3D(_model(THIN_CLAMP))
    x = f.mesh.p[0]
    assert np.unique(x)[1] == pytest.approx(0.044, abs=5e-4)
    g = f.g_mae_clamp
    xs = np.unique(x)
    thin = int(np.sum(np.diff(xs) < FULL_CLAMP_BELOW))                                # 2 columns: 0.044, 0.057 h
    assert thin == 2 and np.all(np.diff(xs)[:thin] < FULL_CLAMP_BELOW)               # the ones at the clamp
    assert g.n_elements == 3 * thin and g.W.shape[1] == 27 and f.g_mae.W.shape[1] == 8  # nM · nz per column
    assert np.all(x[f.mesh.t[:, g.elements]].max(axis=0) <= xs[thin])
    assert f.g_mae.n_elements + g.n_elements == 16 * 3                                # every MAE cell once
    assert Finger3D(_model(THIN_CLAMP), clamp_integration="reduced").g_mae_clamp is None
    assert Finger3D(_model("medium"), clamp_integration="full").g_mae_clamp.n_elements == 3
    with pytest.raises(ParameterError, match="clamp_integration"):
        Finger3D(_model("medium"), clamp_integration="gauss")


def test_the_paper_program_runs_on_a_thin_clamp_cell_and_agrees_with_the_mesh_limit():
    # with 2×2×2 points everywhere (clamp_integration="reduced") this program is refused at cooling step 5
    # (inverted cell at (0.035, 0.881, 0.211) h, 30 s of step cuts), the same at step 10 of 10 cooling steps
    r = Finger3D(_model(THIN_CLAMP)).run(paper_program(steps=5, field_steps=1))
    # Richardson mesh limit of `bench accuracy --dim 3 --quick` (5 cooling + 2 field steps; README): 6.2406 / 5.3164 h
    # measured +0.37 % / +0.57 % (6.2639 / 5.3466 h; this mesh is coarse away from the clamp)
    assert r.stages["cooled"].tip_uy == pytest.approx(6.2406, rel=0.01)
    assert r.stages["field_off"].tip_uy == pytest.approx(5.3164, rel=0.01)
    assert r.stages["cooled"].min_stretch_mae < 0.8                     # the corner is compressed, and resolved
    assert all(rec.negative_pivots == 0 for rec in r.history)


def test_a_finer_mesh_does_not_refine_the_clamp_cell_below_the_floor():
    from gripper_twin.fe.mesh import graded_coordinates
    from gripper_twin.fe.mesh3d import MIN_CLAMP_CELL

    geo = Geometry(width=2.0)
    for level in ("medium", "xxfine", (67, 4, 6, 5)):        # above the floor: the grading as asked (8)
        mesh, spec = make_mesh3d(geo, level)
        assert spec.clamp_grading == 8.0
        assert np.unique(mesh.p[0])[1] == pytest.approx(graded_coordinates(10.0, spec.nx, 8.0)[1], rel=1e-12)
    mesh, spec = make_mesh3d(geo, (100, 6, 9, 7))            # 8 would give 0.029 h: graded to the floor instead
    x = np.unique(mesh.p[0])
    assert x.size == 101 and x[1] == pytest.approx(MIN_CLAMP_CELL, rel=1e-9) and 1.0 < spec.clamp_grading < 8.0
    assert np.all(np.diff(np.diff(x)) > 0)                    # still graded toward the clamp
    mesh, _ = make_mesh3d(geo, MeshSpec3D(100, 6, 9, 7, min_clamp_cell=0.0))
    assert np.unique(mesh.p[0])[1] < 0.03                     # the floor can be switched off
