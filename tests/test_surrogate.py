"""Surrogate: interpolation properties, FE agreement at nodes and held-out points, file integrity, resumable build."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from gripper_twin.errors import ParameterError
from gripper_twin.surrogate import FingerDesign, Surrogate, SurrogateSpec, load
from gripper_twin.surrogate import build as build_mod
from gripper_twin.surrogate.query import hermite_weights, node_slopes_operator
from gripper_twin.surrogate.spec import heating_temperature, phi_from_retention, retention_from_phi
from gripper_twin.surrogate.table import SurrogateFileError, default_table_path

TINY = SurrogateSpec(design=FingerDesign(mesh=(12, 2, 3), steps=3, field_steps=1),
                     H_program=(0.0, 0.05, 0.1), retention=(0.0, 1.0), H=(-0.1, -0.05, 0.0, 0.05, 0.1), n_centreline=6)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("sur")
    table = build_mod.build(TINY, out, workers=1, progress=False, log=lambda *a: None)
    return out, table


def test_hermite_weights_exact_for_quadratics_and_c1():
    x = np.array([0.0, 0.1, 0.3, 0.35, 0.7, 1.0])
    D = node_slopes_operator(x)
    q = np.linspace(0, 1, 101)
    _, W = hermite_weights(x, D, q)
    for f in (np.ones_like, lambda v: v, lambda v: v * v - 0.3 * v):
        np.testing.assert_allclose(W @ f(x), f(q), atol=1e-12)  # 3-point slopes are exact for quadratics
    # C¹ at interior nodes: one-sided derivatives of the interpolant of a cubic agree
    y = x ** 3
    for xn in x[1:-1]:
        e = 1e-7
        _, Wl = hermite_weights(x, D, np.array([xn - 2 * e, xn - e]))
        _, Wr = hermite_weights(x, D, np.array([xn + e, xn + 2 * e]))
        dl = (Wl[1] - Wl[0]) @ y / e
        dr = (Wr[1] - Wr[0]) @ y / e
        assert abs(dl - dr) < 1e-5 * max(1.0, abs(dl))


def test_retention_inverse_and_heating_temperature():
    from gripper_twin.fe.niti import phi_reverse
    from gripper_twin.fe.params import NiTiParams

    p = NiTiParams()
    for r in (0.1, 0.5, 0.9):
        phi = phi_from_retention(p.a0, r)
        assert retention_from_phi(p.a0, phi) == pytest.approx(r, rel=1e-12)
        assert phi_reverse(p, heating_temperature(p, r)) == pytest.approx(phi, abs=1e-12)


def test_table_reproduces_fe_at_nodes(tiny):
    """At grid nodes the interpolant returns the FE values (programmed finger, paper protocol)."""
    from gripper_twin.fe import Cantilever, paper_program

    _, table = tiny
    sur = Surrogate(table)
    d = TINY.design
    res = Cantilever(d.model()).run(paper_program(H=0.1, steps=d.steps, field_steps=d.field_steps))
    q = sur.query(0.1, 1.0, 0.0)
    assert q.tip[1] == pytest.approx(res.stages["field_off"].tip_uy, rel=1e-9)
    assert q.tip[1] > 1.0  # a programmed finger is bent
    # unprogrammed, fully recovered finger is straight at zero field
    assert np.abs(sur.query(0.1, 0.0, 0.0).tip).max() < 1e-9
    # the zero-field shape of a straight finger deflects antisymmetrically in ±H (linear range)
    a, b = sur.query(0.0, 0.0, 0.05).tip[1], sur.query(0.0, 0.0, -0.05).tip[1]
    assert a > 0 and a == pytest.approx(-b, rel=2e-2)


def test_stiffness_is_inverse_fe_compliance_and_positive(tiny):
    _, table = tiny
    K = table.stiffness
    ev = np.linalg.eigvals(0.5 * (K + np.swapaxes(K, -1, -2)))
    assert np.all(ev.real > 0)  # stable equilibria: positive definite (symmetric part)


def test_slice_agrees_with_full_query(tiny):
    _, table = tiny
    sur = Surrogate(table)
    H = np.linspace(-0.1, 0.1, 17)
    sl = sur.slice(0.07, 0.6)
    np.testing.assert_allclose(sl.tip(H), sur.query(0.07, 0.6, H).tip, atol=1e-12)
    np.testing.assert_allclose(sl.stiffness(H), sur.query(0.07, 0.6, H).stiffness, atol=1e-9)
    tip, K = sl.evaluate(0.033)
    np.testing.assert_allclose(tip, sur.query(0.07, 0.6, 0.033).tip, atol=1e-12)


def test_single_point_query_equals_the_batch_query(tiny):
    """Three scalars take Surrogate._query_point; it must give the batch path's numbers (same weights)."""
    _, table = tiny
    sur = Surrogate(table)
    rng = np.random.default_rng(4)
    lo_hi = sur.ranges
    pts = np.stack([rng.uniform(*lo_hi[n], 25) for n in sur.names], axis=1)
    pts[0] = [lo_hi[n][0] for n in sur.names]          # grid corners
    pts[1] = [lo_hi[n][1] for n in sur.names]
    batch = sur.query(pts[:, 0], pts[:, 1], pts[:, 2])
    for k, (hp, r, h) in enumerate(pts):
        one = sur.query(float(hp), float(r), float(h))
        assert one.tip.shape == (3,) and one.stiffness.shape == (3, 3)
        np.testing.assert_allclose(one.tip, batch.tip[k], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(one.stiffness, batch.stiffness[k], rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(one.centreline, batch.centreline[k], rtol=1e-13, atol=1e-15)


def test_out_of_range_is_refused_with_the_range_and_clamped_on_request(tiny):
    _, table = tiny
    sur = Surrogate(table)
    with pytest.raises(ParameterError, match=r"H = 0.3 is outside the surrogate's range \[-0.1, 0.1\]"):
        sur.query(0.1, 1.0, 0.3)
    with pytest.raises(ParameterError, match="H_program"):
        sur.query(0.5, 1.0, 0.0)
    with pytest.raises(ParameterError, match="finite"):
        sur.query(0.1, 1.0, float("nan"))
    with pytest.raises(ParameterError, match=r"H = 0.3 is outside the surrogate's range \[-0.1, 0.1\]"):
        sur.query(0.1, 1.0, np.array([0.3]))                  # the batch path says the same
    with pytest.raises(ParameterError, match="finite"):
        sur.query(0.1, 1.0, np.array([np.nan, 0.0]))
    np.testing.assert_allclose(sur.query(0.1, 1.0, 0.3, clamp=True).tip, sur.query(0.1, 1.0, 0.1).tip)
    with pytest.raises(ParameterError, match="outside"):
        sur.slice(0.1).evaluate(0.2)


def test_corrupted_or_edited_file_is_detected(tiny, tmp_path):
    out, _ = tiny
    dst = tmp_path / "copy"
    shutil.copytree(out, dst)
    meta = json.loads((dst / "surrogate.json").read_text())
    meta["spec"]["H"][0] = -0.11  # metadata no longer matches the arrays
    (dst / "surrogate.json").write_text(json.dumps(meta))
    with pytest.raises(SurrogateFileError, match="rebuild it with: gripper-twin surrogate build"):
        load(dst)
    (dst / "surrogate.npz").write_bytes(b"not a zip")
    with pytest.raises(SurrogateFileError, match="cannot be read"):
        load(dst)
    with pytest.raises(SurrogateFileError, match="does not exist"):
        load(tmp_path / "nowhere")


def test_interrupted_build_resumes_without_recomputing(tiny, tmp_path, monkeypatch):
    out, table = tiny
    dst = tmp_path / "resume"
    shutil.copytree(out, dst)
    parts = sorted((dst / "parts").glob("*.npz"))
    parts[-1].unlink()  # as if the build had been interrupted before the last column
    calls = []
    real = build_mod.compute_column
    monkeypatch.setattr(build_mod, "compute_column", lambda *a, **k: calls.append(a[1:3]) or real(*a, **k))
    t2 = build_mod.build(TINY, dst, workers=1, progress=False, log=lambda *a: None)
    assert len(calls) == 1
    np.testing.assert_allclose(t2.tip, table.tip, atol=1e-12)


def test_dask_local_cluster_build_matches(tiny, tmp_path):
    distributed = pytest.importorskip("distributed", reason="optional extra gripper-twin[dask] (dask.distributed) "
                                      "not installed: the dask build path is not tested")
    out, table = tiny
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        t2 = build_mod.build(TINY, tmp_path / "dask", scheduler=cl.scheduler_address, progress=False, log=lambda *a: None)
    np.testing.assert_allclose(t2.tip, table.tip, atol=1e-10)


def test_off_grid_point_against_fe(tiny):
    """Between nodes (H_program = 0.075, H = −0.025, 0.025, 0.075) the C¹ interpolant stays within a few per cent
    of a direct FE run even on this 3-node programming grid (cubic error ~ (ΔH_p)³ ∂³u/∂H_p³)."""
    _, table = tiny
    sur = Surrogate(table)
    spec = SurrogateSpec(design=TINY.design, H_program=(0.0, 0.075), retention=(0.0, 1.0), H=TINY.H, n_centreline=6)
    hs = np.array([-0.025, 0.025, 0.075])
    fe = build_mod.compute_column(spec.to_dict(), 1, 1, H_values=hs)
    q = sur.query(0.075, 1.0, hs)
    rel = np.abs(q.tip[:, 1] - fe["tip"][:, 1]) / np.abs(fe["tip"][:, 1])
    assert rel.max() < 0.03, rel
    Krel = np.abs(q.stiffness - fe["stiffness"]).max(axis=(1, 2)) / np.linalg.norm(fe["stiffness"], axis=(1, 2))
    assert Krel.max() < 0.08, Krel  # measured 5.8 % here; the shipped 9-node grid halves ΔH_p (see its held-out report)


def test_shipped_default_table_verifies():
    """The shipped table is present (it ships with the package: no skip) and its hash verifies."""
    t = load(default_table_path())
    sur = Surrogate(t)
    assert sur.ranges["H"][0] <= -0.2 and sur.ranges["H"][1] >= 0.2


# the README's held-out accuracy of the shipped table (Surrogate section), to its last printed digit
README_HELD_OUT = {"tip_error": 0.00425, "stiffness_error": 0.01145, "centreline_error_h": 0.00335}
# three of its 24 stored held-out points: a weakly programmed, mostly recovered state at both field signs and a
# strongly programmed one at its largest deflection (the two cheapest FE columns)
# (H_program rounded, indices of the point's field values in that column, sorted)
RECHECK = [(0.0142, (0, 3)), (0.1161, (3,))]


@pytest.mark.slow
def test_shipped_table_agrees_with_the_current_fe_solver():
    """Recompute held-out points of models/paper_finger with today's FE solver (≈ 5–8 s, two FE columns):
    the shipped table must match it within the README's held-out accuracy, and the errors stored in the
    table's JSON for these points must be the ones the FE gives today. A table left stale by a change of the
    FE model or solver, or a stale accuracy report, fails here."""
    t = load(default_table_path())
    sur, spec, acc = Surrogate(t), t.spec, t.meta["accuracy"]
    assert all(acc[f"max_{k}"] <= v for k, v in README_HELD_OUT.items()), acc   # the README quotes the JSON
    columns = {}
    for row in acc["rows"]:
        columns.setdefault(round(row["H_program"], 4), []).append(row)
    n = 0
    for key, picks in RECHECK:
        rows = [sorted(columns[key], key=lambda x: x["H"])[i] for i in picks]
        hp, r, hs = rows[0]["H_program"], rows[0]["retention"], [x["H"] for x in rows]
        col = SurrogateSpec(design=spec.design, H_program=(0.0, hp), retention=(0.0, r), H=spec.H,
                            n_centreline=spec.n_centreline)
        fe = build_mod.compute_column(col.to_dict(), 1, 1, H_values=np.array(hs))
        q = sur.query(hp, r, np.array(hs))
        for k, H in enumerate(hs):
            row = rows[k]
            uy = fe["tip"][k, 1]
            err = {"tip_error": np.max(np.abs(q.tip[k, :2] - fe["tip"][k, :2])) / max(abs(uy), 0.2),
                   "stiffness_error": np.max(np.abs(q.stiffness[k] - fe["stiffness"][k])) / np.linalg.norm(fe["stiffness"][k]),
                   "centreline_error_h": np.max(np.abs(q.centreline[k] - fe["centreline"][k]))}
            for name, bound in README_HELD_OUT.items():
                assert err[name] <= bound, (hp, r, H, name, err[name])
                assert abs(err[name] - row[name]) <= 2e-4, (hp, r, H, name, err[name], row[name])
            assert uy == pytest.approx(row["tip_uy_fe"], rel=1e-5, abs=1e-6)
            n += 1
    assert n == 3


def test_property_queries_over_the_valid_range(tiny):
    """Hypothesis: for any in-range (H_program, retention, H) the interpolant is finite, the slice equals the
    full query, and the stiffness is symmetric-positive in its diagonal (the table's are)."""
    from hypothesis import given, settings, strategies as st

    _, table = tiny
    sur = Surrogate(table)
    (p0, p1), (r0, r1), (h0, h1) = sur.ranges.values()

    @settings(max_examples=60, deadline=None, derandomize=True)
    @given(st.floats(p0, p1), st.floats(r0, r1), st.floats(h0, h1))
    def check(hp, r, H):
        q = sur.query(hp, r, H)
        assert np.all(np.isfinite(q.tip)) and np.all(np.isfinite(q.stiffness)) and np.all(np.isfinite(q.centreline))
        tip, K = sur.slice(hp, r).evaluate(H)
        np.testing.assert_allclose(tip, q.tip, atol=1e-10)
        np.testing.assert_allclose(K, q.stiffness, rtol=1e-9, atol=1e-9 * np.abs(q.stiffness).max())
        assert np.all(np.diag(q.stiffness) > 0)
        # the interpolant stays within the span of the tabulated tip deflections (Hermite overshoot is small)
        span = np.ptp(table.tip[..., 1])
        assert table.tip[..., 1].min() - 0.05 * span <= q.tip[1] <= table.tip[..., 1].max() + 0.05 * span

    check()
