"""The lagged Krylov solver of the 3-D finger (fe/krylov.py) against direct solves and exact inertia counts."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from gripper_twin.fe import Geometry, Model, SolverSettings, paper_program
from gripper_twin.fe.finger3d import Finger3D
from gripper_twin.fe.krylov import LaggedKrylovSolver, pcg, symmetric_matvec


def _spd(n, seed, shift=0.0):
    """A sparse symmetric matrix (a 1-D Laplacian plus random symmetric couplings) + shift·I."""
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.02, random_state=rng)
    A = A + A.T
    L = sp.diags([-np.ones(n - 1), 4.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    return (L + 0.3 * A + abs(A).sum(axis=1).max() * 0.3 * sp.eye(n) + shift * sp.eye(n)).tocsr()


def test_pcg_solves_an_spd_system_and_detects_negative_curvature():
    K = _spd(200, 0)
    b = np.random.default_rng(1).standard_normal(200)
    d = K.diagonal()
    x, it, status = pcg(lambda v: K @ v, lambda r: r / d, b, 1e-12, 500)
    assert status == "converged" and it < 200
    np.testing.assert_allclose(x, spla.spsolve(K.tocsc(), b), rtol=0, atol=1e-9 * np.abs(x).max())
    # an indefinite matrix: CG meets pᵀKp ≤ 0 (here at once: b is an eigenvector of a negative eigenvalue)
    Kn = sp.diags(np.r_[-1.0, np.ones(9)]).tocsr()
    e0 = np.eye(10)[0]
    assert pcg(lambda v: Kn @ v, lambda r: r, e0, 1e-12, 50)[2] == "negative_curvature"


def test_pcg_gives_up_early_when_it_would_need_more_than_max_iter():
    # a 1-D Laplacian without preconditioning converges slowly (condition ~ n²): "slow" at the check
    n = 400
    K = sp.diags([-np.ones(n - 1), 2.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsr()
    b = np.random.default_rng(2).standard_normal(n)
    x, it, status = pcg(lambda v: K @ v, lambda r: r, b, 1e-10, 40, check_at=8)
    assert (status, it) == ("slow", 8)
    assert pcg(lambda v: K @ v, lambda r: r, b, 1e-10, 2000)[2] == "converged"


def test_symmetric_matvec_of_the_upper_triangle():
    K = _spd(50, 2)
    x = np.random.default_rng(3).standard_normal(50)
    np.testing.assert_allclose(symmetric_matvec(sp.triu(K, format="csr"))(x), K @ x, rtol=1e-14)


@pytest.mark.parametrize("direct", ["superlu", "pardiso"])
def test_lagged_solves_equal_direct_ones_and_inertia_is_exact_or_unknown(direct):
    if direct == "pardiso":
        from gripper_twin.fe.linsolve import HAVE_PARDISO
        if not HAVE_PARDISO:
            pytest.skip("no MKL")
    n = 300
    K0 = _spd(n, 4)
    rng = np.random.default_rng(5)
    K1 = K0.copy()
    K1.data *= 1.0 + 0.2 * rng.random(K1.nnz)           # same pattern, entries changed by up to 20 %
    K1 = ((K1 + K1.T) * 0.5).tocsr()
    K1 = (K1 + 0.0 * K0).tocsr()                          # (pattern of K0 ∪ K1 = K0's)
    K0 = (K0 + 0.0 * K1).tocsr()
    s = LaggedKrylovSolver(direct, rtol=1e-12)
    s.factor(sp.triu(K0, format="csr"), upper=True)
    assert s.negative_pivots() == 0 and s.stats["factorizations"] == 1
    s.factor(sp.triu(K1, format="csr"), upper=True)      # lagged: no factorisation, CG with K0's factors
    assert s.stats["factorizations"] == 1 and s.negative_pivots() == -1
    b = rng.standard_normal(n)
    x = s.solve(b)
    assert s.stats["cg_solves"] == 1 and s.stats["fallbacks"] == 0
    np.testing.assert_allclose(x, spla.spsolve(K1.tocsc(), b), rtol=0, atol=1e-9 * np.abs(x).max())
    # an indefinite matrix with the same pattern: CG gives up, the direct factorisation counts its
    # negative eigenvalues exactly (Sylvester), compared with a dense eigen-decomposition
    ev = np.linalg.eigvalsh(K1.toarray())
    K2 = (K1 - 0.5 * float(ev[3] + ev[4]) * sp.eye(n)).tocsr()     # 4 eigenvalues below 0
    K2 = (K2 + 0.0 * K0).tocsr()
    s.factor(sp.triu(K2, format="csr"), upper=True)
    x2 = s.solve(b)
    np.testing.assert_allclose(K2 @ x2, b, rtol=0, atol=1e-8 * np.abs(b).max())
    assert s.stats["fallbacks"] == 1
    assert s.negative_pivots() == int(np.sum(np.linalg.eigvalsh(K2.toarray()) < 0)) == 4


def test_finger3d_krylov_path_equals_the_direct_one():
    # the paper's program on the coarse mesh: same stage tips (Newton's test is on the true residual), every
    # record with the exact inertia of its converged tangent (0: stable)
    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh="coarse"))
    prog = paper_program(H=0.1, steps=10, field_steps=2)
    rd = Finger3D(m, linear="direct").run(prog)
    fk = Finger3D(m, linear="krylov")
    rk = fk.run(prog)
    assert rd.cuts == rk.cuts == 0       # (a cut step integrates the NiTi law on another path)
    for k in rd.stages:
        assert rk.stages[k].tip_uy == pytest.approx(rd.stages[k].tip_uy, rel=1e-7)
        assert rk.stages[k].tip_ux == pytest.approx(rd.stages[k].tip_ux, rel=1e-6, abs=1e-9)
    assert [r.negative_pivots for r in rk.history] == [0] * len(rk.history)
    st = next(iter(fk._linsolvers.values())).stats
    assert st["cg_solves"] > 0   # the lagged path was taken


def test_finger3d_rejects_unknown_linear_modes():
    from gripper_twin.errors import ParameterError
    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh="draft"))
    with pytest.raises(ParameterError, match="linear"):
        Finger3D(m, linear="amg")
    with pytest.raises(ParameterError, match="inertia"):
        Finger3D(m, inertia="never")


def _rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    Kx = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * Kx + (1 - np.cos(angle)) * Kx @ Kx      # Rodrigues


def test_element_tangents_turn_with_a_rigid_rotation_and_the_nodal_rotations_find_it():
    # the fact the co-rotated preconditioner rests on (fe/corotation.py): at F = Q (a rigid rotation of the
    # stress-free body) every element tangent is Q K_e(0) Qᵀ, Q acting on each node's components
    from gripper_twin.fe import forms3d
    from gripper_twin.fe.corotation import NodalRotations
    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh="draft"))
    f = Finger3D(m)
    Q = _rotation([0.3, -0.2, 1.0], 0.7)
    X = f.basis.doflocs
    u = ((Q - np.eye(3)) @ X).T.ravel()                    # interleaved dofs 3a + i
    g = f.g_mae
    law = forms3d.Hooke3(3.0, 1.0)
    k0 = forms3d.group_kinematics3(g, np.zeros(f.ndof))
    k1 = forms3d.group_kinematics3(g, u)
    nb = g.edofs.shape[1] // 3
    K0 = forms3d.element_residual_tangent3(g, k0, law)[1].reshape(g.n_elements, 3, nb, 3, nb)
    K1 = forms3d.element_residual_tangent3(g, k1, law)[1].reshape(g.n_elements, 3, nb, 3, nb)
    np.testing.assert_allclose(K1, np.einsum("ij,ejakb,lk->eialb", Q, K0, Q), rtol=0, atol=1e-12 * np.abs(K0).max())
    R = NodalRotations(f.groups, [1e3, 1.0], f.ndof // 3).rotations(
        [forms3d.group_kinematics3(gg, u).F.mean(axis=1) for gg in f.groups])
    np.testing.assert_allclose(R, np.broadcast_to(Q, R.shape), rtol=0, atol=1e-12)


def test_corotated_lagged_solves_equal_direct_ones():
    from gripper_twin.fe.corotation import rotate
    n = 300
    rng = np.random.default_rng(7)
    B = sp.block_diag([_rotation(rng.standard_normal(3), 1.0) for _ in range(n // 3)]).tocsr()
    K0 = (B @ _spd(n, 6) @ B.T).tocsr()        # (a pattern of full 3 × 3 blocks: K1 below has the same)
    R0 = np.stack([_rotation(rng.standard_normal(3), rng.random()) for _ in range(n // 3)])
    R1 = np.stack([_rotation(rng.standard_normal(3), rng.random()) for _ in range(n // 3)])
    free = np.arange(n)
    D = R1 @ np.swapaxes(R0, 1, 2)
    # K1 = D K0 Dᵀ: the co-rotated preconditioner is then exact (CG in one iteration)
    Dm = sp.block_diag(list(D)).tocsr()
    K1 = (Dm @ K0 @ Dm.T).tocsr()
    s = LaggedKrylovSolver("superlu", rtol=1e-12)
    s.set_frame(R0, free)
    s.factor(sp.triu(K0, format="csr"), upper=True)
    s.set_frame(R1)
    s.factor(sp.triu(K1, format="csr"), upper=True)
    b = rng.standard_normal(n)
    x = s.solve(b)
    assert s.stats["factorizations"] == 1 and s.stats["cg_iterations"] == 1
    np.testing.assert_allclose(x, spla.spsolve(K1.tocsc(), b), rtol=0, atol=1e-9 * np.abs(x).max())
    np.testing.assert_allclose(rotate(D, rotate(D, b, free, transpose=True), free), b, atol=1e-13)


class _Slow:
    """A direct solver whose factorisations and solves take ``factor_s`` / ``solve_s`` seconds more (to test
    the cost rule of LaggedKrylovSolver)."""

    def __init__(self, factor_s, solve_s):
        from gripper_twin.fe.linsolve import make_solver
        self.inner, self.factor_s, self.solve_s = make_solver("superlu"), factor_s, solve_s

    def factor(self, K, upper=False):
        import time
        time.sleep(self.factor_s)
        self.inner.factor(K, upper=upper)
        return self

    def solve(self, b):
        import time
        time.sleep(self.solve_s)
        return self.inner.solve(b)

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.mark.parametrize("factor_s, solve_s, refactorised", [(0.5, 0.0, False), (0.0, 0.02, True)])
def test_cost_rule_refactorises_once_cg_has_cost_more_than_a_factorisation(factor_s, solve_s, refactorised):
    n = 300
    K0 = _spd(n, 8)
    K1 = K0.copy()
    K1.data *= 1.0 + 0.2 * np.random.default_rng(9).random(K1.nnz)
    K1 = ((K1 + K1.T) * 0.5 + 0.0 * K0).tocsr()
    s = LaggedKrylovSolver(_Slow(factor_s, solve_s), rtol=1e-10)
    s.factor(sp.triu((K0 + 0.0 * K1).tocsr(), format="csr"), upper=True)
    b = np.random.default_rng(10).standard_normal(n)
    for _ in range(3):
        s.factor(sp.triu(K1, format="csr"), upper=True)
        s.solve(b)
    # a slow factorisation is worth many CG iterations: still the first one; an instant one is redone
    # once the CG iterations (here ≥ 2 solves of 20 ms each) have cost more
    assert (s.stats["factorizations"] > 1) == refactorised


def test_polar_rotation_equals_the_svd_one():
    from gripper_twin.fe.corotation import polar_rotation
    rng = np.random.default_rng(11)
    F = np.eye(3) + 0.4 * rng.standard_normal((500, 3, 3))
    F = F[np.linalg.det(F) > 0]
    U, _, Vt = np.linalg.svd(F)                  # R = U Vᵀ (independent method)
    np.testing.assert_allclose(polar_rotation(F), U @ Vt, rtol=0, atol=1e-12)


def test_auto_linear_mode_takes_krylov_from_the_measured_size_on(monkeypatch):
    from gripper_twin.fe import finger3d
    m = Model(geometry=Geometry(length=10.0, h_N=0.1, width=2.0), solver=SolverSettings(dimension=3, mesh="draft"))
    f = Finger3D(m)
    assert f.linear == "direct" and f.ndof < finger3d.AUTO_KRYLOV_DOFS
    monkeypatch.setattr(finger3d, "AUTO_KRYLOV_DOFS", f.ndof)
    assert Finger3D(m).uses_krylov() and not Finger3D(m, linear="direct").uses_krylov()


@pytest.mark.parametrize("linear, load, negative", [("direct", 3.0, [1, 1]), ("krylov", 3.0, [1, 1]),
                                                     ("krylov", 0.7, [0, 0]), ("krylov", 10.0, [1, 2])])
def test_an_unstable_straight_column_is_reported_by_both_linear_solves(linear, load, negative):
    # a pure-MAE cantilever under an axial tip compression of ``load`` × Euler's P = π² E I / (4 L²) (per unit
    # width, I = h³/12, E = G (3λ + 2G)/(λ + G)), in 2 steps: the straight state is an equilibrium with as many
    # unstable modes as Euler loads (2k − 1)² P below the load (the half model's symmetry plane excludes
    # bending in z): 0.7 → none, 3 → one (steps at 1.5 and 3), 10 → one at 5, two at 10 (> 9); the lagged
    # Krylov path's counts come from its exact factorisation of each converged tangent
    from gripper_twin.fe.program import Program, Segment
    m = Model(geometry=Geometry(length=10.0, h_N=0.0, width=2.0), solver=SolverSettings(dimension=3, mesh="draft"))
    f = Finger3D(m, linear=linear)
    lam, G = m.mae.lam, m.mae.G
    E = G * (3 * lam + 2 * G) / (lam + G)
    P = np.pi ** 2 * E / 12.0 / (4.0 * m.geometry.length ** 2)
    res = f.run(Program((Segment("push", steps=2, tip_force=(-load * P, 0.0)),)))
    assert abs(res.history[-1].tip_uy) < 1e-8                 # still straight
    assert [r.negative_pivots for r in res.history] == negative
    if linear == "krylov":
        assert f.uses_krylov()


def test_profile_bench_refuses_an_unknown_linear_variant(capsys):
    # a misspelt variant ("krylov-foo") was run as the plain lagged Krylov solve; now refused before any FE work
    from gripper_twin.bench.fe3d_profile import main
    with pytest.raises(SystemExit) as e:
        main(["--linear", "direct,krylov-foo"])
    assert e.value.code == 2 and "krylov-foo" in capsys.readouterr().err


def test_lagged_krylov_refuses_an_unknown_refresh_rule():
    from gripper_twin.errors import ParameterError
    from gripper_twin.fe.krylov import LaggedKrylovSolver

    with pytest.raises(ParameterError, match="refresh"):
        LaggedKrylovSolver(refresh="sometimes")
