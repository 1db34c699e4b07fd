"""The 3-D finger's fast paths against plain references: the gather-matrix scatter (fe/scatter3d.py) against a
dense element loop, the box-element tangent (fe/forms3d.py) against finite differences of the residual on a
sheared mesh (the general path) and against that path, the 3-D PARDISO solver (fe/linsolve3d.py) against dense
solves and dense eigenvalue counts."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from skfem import CellBasis

from gripper_twin.fe import Geometry, Model, SolverSettings, forms3d, niti, paper_program
from gripper_twin.fe.assembly import assemble_vector
from gripper_twin.fe.finger3d import ELEMENT_CLASSES, INTORDER, Finger3D
from gripper_twin.fe.linsolve import HAVE_PARDISO
from gripper_twin.fe.mesh3d import make_mesh3d
from gripper_twin.fe.program import LoadState
from gripper_twin.fe.scatter3d import GatherScatter

GEO = Geometry(length=2.0, h_N=0.25, width=1.0)


def _group(element="hex20r", shear=0.0):
    mesh, _ = make_mesh3d(GEO, (2, 1, 1, 1), element)
    if shear:
        mesh = type(mesh)(mesh.p + shear * np.array([[0.0], [0.0], [1.0]]) * mesh.p[[0]], mesh.t)
    basis = CellBasis(mesh, ELEMENT_CLASSES[element](), intorder=INTORDER[element])
    return basis, forms3d.make_group3(basis, np.arange(mesh.t.shape[1]))


@pytest.mark.parametrize("upper", [False, True])
def test_gather_scatter_equals_a_dense_element_loop_for_contiguous_and_permuted_arrays(upper):
    rng = np.random.default_rng(0)
    basis, g = _group()
    ndof = 3 * basis.N
    ne, m = g.edofs.shape
    free = rng.random(ndof) > 0.2
    dense = np.zeros((ndof, ndof))
    A = rng.standard_normal((ne, m, m))
    A = A + A.transpose(0, 2, 1)
    for e in range(ne):                                   # the reference: one element at a time
        dense[np.ix_(g.edofs[e], g.edofs[e])] += A[e]
    ref = dense[np.ix_(free, free)]
    if upper:
        ref = np.triu(ref)
    sc = GatherScatter([g], free, upper=upper)
    # the same entries stored in another memory order, read through a permuted view (as the box kernel returns)
    nb = m // 3
    stored = np.ascontiguousarray(A.reshape(ne, 3, nb, 3, nb).transpose(2, 4, 1, 3, 0))
    view = stored.transpose(4, 2, 0, 3, 1)
    for ke in (A, view):
        np.testing.assert_allclose(sc.matrix([ke]).toarray(), ref, rtol=0, atol=1e-12)
    with pytest.raises(ValueError):
        sc.matrix([A[:, :, ::2]])


def test_box_map_recognises_box_elements_only_and_both_tangent_paths_agree():
    rng = np.random.default_rng(1)
    basis, g = _group()
    assert forms3d.box_map(g) is not None
    basis_s, g_s = _group(shear=0.2)                      # sheared cells: not boxes
    assert forms3d.box_map(g_s) is None
    for law in (forms3d.Hooke3(100.0, 1.0), forms3d.NeoHooke3(100.0, 1.0)):
        u = 0.02 * rng.standard_normal(3 * basis.N)
        k = forms3d.group_kinematics3(g, u)
        _, K_box = forms3d.element_residual_tangent3(g, k, law, scale=0.5)
        g._cache["box_map"] = None                        # force the general path on the same elements
        _, K_gen = forms3d.element_residual_tangent3(g, k, law, scale=0.5)
        del g._cache["box_map"]
        np.testing.assert_allclose(np.asarray(K_box), K_gen, rtol=0, atol=1e-12 * np.abs(K_gen).max())

    # the general path on the sheared hexahedra: the tangent is the derivative of the residual
    ndof = 3 * basis_s.N
    law = forms3d.NeoHooke3(100.0, 1.0)
    u, du = 0.02 * rng.standard_normal(ndof), rng.standard_normal(ndof)

    def residual(v):
        (re, _), _ = forms3d.element_residual_tangent3(g_s, forms3d.group_kinematics3(g_s, v), law, want_tangent=False)
        return assemble_vector([g_s], [re], ndof)

    _, ke = forms3d.element_residual_tangent3(g_s, forms3d.group_kinematics3(g_s, u), law)
    ke = ke.reshape(g_s.n_elements, g_s.edofs.shape[1], -1)
    Kdu = assemble_vector([g_s], [np.einsum("emn,en->em", ke, du[g_s.edofs])], ndof)
    h = 1e-6
    fd = (residual(u + h * du) - residual(u - h * du)) / (2 * h)
    np.testing.assert_allclose(Kdu, fd, rtol=0, atol=1e-6 * np.abs(Kdu).max())


@pytest.mark.skipif(not HAVE_PARDISO, reason="no MKL")
def test_3d_pardiso_solves_the_finger_tangent_and_counts_negative_eigenvalues_exactly():
    from gripper_twin.fe.linsolve3d import ORDERING_3D, make_solver3d
    m = Model(geometry=Geometry(length=2.0, h_N=0.1, width=1.0), solver=SolverSettings(dimension=3, mesh=(3, 1, 1, 1)))
    f = Finger3D(m)
    st = f.initial_state()
    load = LoadState(H=0.1)
    laws = f.laws(niti.step_coefficients(m.niti, st.niti, paper_program().initial.Theta), load)
    c = f.constraints(paper_program().segments[0], st.u)
    sc = f.scatter(c)
    _, K, _ = f.residual_and_tangent(st.u, laws, f.external_force(load), sc, want_noise=False)
    Kd = K.toarray()
    Kd = np.triu(Kd) + np.triu(Kd, 1).T                   # the full matrix of the stored upper triangle
    ev = np.linalg.eigvalsh(Kd)
    solver = make_solver3d("pardiso")
    assert solver._chol.iparm[1] == ORDERING_3D
    b = np.random.default_rng(2).standard_normal(K.shape[0])
    for shift in (0.0, 0.5 * (ev[5] + ev[6])):           # positive definite; then 6 negative eigenvalues
        Ks = (K - shift * sp.eye(K.shape[0], format="csr")).tocsr()
        Ks = sp.triu(Ks, format="csr")
        solver.factor(Ks, upper=True)
        assert solver.negative_pivots() == int(np.count_nonzero(ev - shift < 0))
        assert solver.last_type == ("cholesky" if shift == 0.0 else "ldlt")
        x = solver.solve(b)
        np.testing.assert_allclose(x, np.linalg.solve(Kd - shift * np.eye(len(b)), b), rtol=1e-7,
                                   atol=1e-9 * np.abs(x).max())
    solver.close()
