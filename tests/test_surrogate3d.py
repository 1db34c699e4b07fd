"""The 3-D surrogate of the paper's finger at its 10 mm width (``models/paper_finger_3d``): units and refusals,
agreement with a fresh 3-D FE solve, and the width effect against plane strain (2-D table) within the bound of
elasticity."""
from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from gripper_twin.cli import main
from gripper_twin.errors import ParameterError
from gripper_twin.io import data_path
from gripper_twin.model_file import load_model_file
from gripper_twin.surrogate import Surrogate, SurrogateSpec, default_table_path, load
from gripper_twin.surrogate import build as build_mod
from gripper_twin.surrogate.spec import FingerDesign
from gripper_twin.units import PAPER_SCALES

MODEL_3D = str(data_path("models", "paper_finger_3d", "model.toml"))
MODEL_2D = str(data_path("models", "paper_finger", "model.toml"))


@pytest.fixture(scope="module")
def sur3():
    return Surrogate(load(default_table_path(3)))


@pytest.fixture(scope="module")
def sur2():
    return Surrogate(load(default_table_path(2)))


# ------------------------------------------------------------------ the design and its units


def test_a_3d_design_has_a_width_and_a_2d_one_none():
    with pytest.raises(ParameterError, match="width"):
        FingerDesign(dimension=3)
    with pytest.raises(ParameterError, match="width"):
        FingerDesign(width=2.0)
    d2 = FingerDesign()
    assert "dimension" not in d2.to_dict() and "width" not in d2.to_dict()    # 2-D keys and hashes unchanged
    d3 = FingerDesign(dimension=3, width=2.0, mesh=(16, 1, 3, 1))
    assert FingerDesign.from_dict(d3.to_dict()) == d3
    assert (d2.stiffness_basis, d3.stiffness_basis) == ("per_width", "total")


def test_width_factor_per_width_table_needs_a_width_whole_finger_table_refuses_another():
    h = 0.005
    d2, d3 = FingerDesign(), FingerDesign(dimension=3, width=2.0)
    assert d2.width_factor(0.012, h) == pytest.approx(2.4)
    with pytest.raises(ParameterError, match="per unit width"):
        d2.width_factor(None, h)
    assert d3.width_factor(None, h) == 1.0 and d3.width_factor(0.010, h) == 1.0
    with pytest.raises(ParameterError, match="10 mm wide"):
        d3.width_factor(0.012, h)


def test_si_stiffness_of_a_3d_table_has_no_width_factor():
    """k_SI = K̄·G·h^(1+a_i+a_j) for the whole-finger table; the per-width table needs × w/h: the same K̄ numbers
    mean the same SI stiffness when the 2-D finger is h wide."""
    from gripper_twin.cli.surrogate import stiffness_si

    S, K = PAPER_SCALES, np.arange(1.0, 10.0).reshape(3, 3)
    G, h = S.G_MAE_Pa, S.h_m
    d3 = FingerDesign(dimension=3, width=2.0)
    K3 = stiffness_si(K, S, None, d3)
    a = np.array([0, 0, 1])
    assert np.allclose(K3, K * G * h ** (1 + a[:, None] + a[None, :]), rtol=1e-14)
    assert np.allclose(stiffness_si(K, S, 0.010, d3), K3, rtol=0)
    assert np.allclose(stiffness_si(K, S, h, FingerDesign()), K3, rtol=1e-14)
    with pytest.raises(ParameterError):
        stiffness_si(K, S, 0.012, d3)


# ------------------------------------------------------------------ the shipped table


def test_shipped_3d_table_is_the_model_files_finger_with_provenance(sur3):
    t = sur3.table
    d = t.spec.design
    mf = load_model_file(MODEL_3D)
    assert sur3.dimension == 3 and sur3.stiffness_basis == "total" and t.meta["stiffness_basis"] == "total"
    assert d.width == mf.model.geometry.width == pytest.approx(2.0)          # 10 mm = 2 h
    assert "K = K_per_width·w" in t.meta["units"]
    from gripper_twin.model_file import finger_mismatch

    assert finger_mismatch(mf.model, d.h_N, d.length, d.niti, d.mae) is None
    assert (d.mesh, d.steps, d.field_steps) == (mf.model.solver.mesh, mf.steps, mf.field_steps)
    # the model file it was built from, by content
    src = data_path("models", *t.meta["model_file"].split("/")[1:])
    assert hashlib.sha256(src.read_bytes()).hexdigest() == t.meta["model_file_sha256"]
    assert default_table_path(3).stat().st_size < 2e6


def test_loader_refuses_metadata_that_mixes_the_bases(tmp_path):
    import json
    import shutil

    src = default_table_path(3)
    shutil.copy(src, tmp_path / "surrogate.npz")
    meta = json.loads(src.with_suffix(".json").read_text())
    meta["stiffness_basis"] = "per_width"
    (tmp_path / "surrogate.json").write_text(json.dumps(meta))
    with pytest.raises(ParameterError, match="mixes a per-width and a whole-finger table"):
        load(tmp_path)


def test_mujoco_refuses_the_3d_table_for_another_width(sur3):
    from gripper_twin.sim.design import FingerSpec, GripperDesign
    from gripper_twin.sim.mjcf import build_scene

    with pytest.raises(ParameterError, match="10 mm wide"):
        build_scene(GripperDesign(finger=FingerSpec(width_m=0.012)), sur3)


@pytest.mark.parametrize("argv, needle", [
    (["grasp", "--quiet", "--model", MODEL_2D, "--table", "{t3}"], "solver.dimension = 2"),
    (["grasp", "--quiet", "--model", MODEL_3D, "--table", "{t2}"], "solver.dimension = 3"),
    (["grasp", "--quiet", "--model", MODEL_3D, "--width-mm", "12"], "geometry.width_mm = 12"),
    (["surrogate", "query", "--table", "{t3}", "--width-mm", "12"], "10 mm wide"),
    (["sim", "validate", "--model", MODEL_3D, "--table", "{t2}"], "solver.dimension = 3"),
])
def test_cli_refuses_mixing_2d_and_3d_in_one_line(capsys, argv, needle):
    argv = [a.format(t2=default_table_path(2), t3=default_table_path(3)) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_surrogate_query_of_the_3d_model_file_uses_the_3d_table(tmp_path, capsys):
    import json

    out = tmp_path / "q.json"
    assert main(["surrogate", "query", "--model", MODEL_3D, "--H", "0.05", "--json", str(out)]) == 0
    q = json.loads(out.read_text())
    assert q["stiffness_basis"] == "total" and q["inputs"]["width_mm"] == pytest.approx(10.0)
    G, h = PAPER_SCALES.G_MAE_Pa, PAPER_SCALES.h_m
    assert q["stiffness_SI"][1][1] == pytest.approx(q["stiffness"][1][1] * G * h, rel=1e-12)   # N/m, no width


# ------------------------------------------------------------------ physics


def test_finite_width_is_more_compliant_than_plane_strain_within_the_poisson_bound(sur2, sur3):
    """At the straight, unloaded finger (not programmed, H = 0; austenite r = 0 and martensite r = 1) the tip
    compliance per unit width of the 3-D finger lies between plane strain's (u_z = 0 on the sides is a constraint:
    it can only stiffen, so C_3D ≥ C_2D) and the narrow beam's, whose moduli are E instead of E/(1 − ν²): at most
    1/(1 − ν²) with the larger Poisson ratio of the two layers (the MAE's, ν = λ/(2(λ + G)) = 0.495). 1 % is
    allowed below 1 for the two tables' own discretisation errors (2-D `default` 0.9 %, 3-D `medium` 0.37 %)."""
    m = sur3.table.spec.design.mae
    nu = m.lam / (2 * (m.lam + m.G))
    upper = 1.0 / (1.0 - nu ** 2)
    w = sur3.table.spec.design.width
    for r in (0.0, 1.0):
        C2 = np.linalg.inv(sur2.query(0.0, r, 0.0).stiffness)              # per unit width
        C3 = np.linalg.inv(sur3.query(0.0, r, 0.0).stiffness / w)          # whole finger -> per unit width
        for i, name in ((1, "C_yy"), (2, "C_tt")):
            ratio = C3[i, i] / C2[i, i]
            assert 0.99 <= ratio <= upper, (r, name, ratio, upper)


# the README's held-out accuracy of the shipped 3-D table (Surrogate section), to its last printed digit
README_HELD_OUT_3D = {"tip_error": 0.0111, "stiffness_error": 0.0178, "centreline_error_h": 0.0103}


@pytest.mark.slow
def test_shipped_3d_table_agrees_with_a_fresh_3d_fe_solve(sur3):
    """One held-out point of the table's JSON (the cheapest column, two field values) recomputed with today's 3-D
    FE (≈ 5–10 s): within the README's held-out bounds, and the stored errors are today's."""
    t = sur3.table
    acc, spec = t.meta["accuracy"], t.spec
    assert all(acc[f"max_{k}"] <= v for k, v in README_HELD_OUT_3D.items()), acc
    rows = sorted(acc["rows"], key=lambda x: (x["H_program"], x["H"]))
    hp, r = rows[0]["H_program"], rows[0]["retention"]
    picks = [x for x in rows if x["H_program"] == hp][:2]
    hs = [x["H"] for x in picks]
    col = SurrogateSpec(design=spec.design, H_program=(0.0, hp), retention=(0.0, r), H=spec.H,
                        n_centreline=spec.n_centreline)
    fe = build_mod.compute_column(col.to_dict(), 1, 1, H_values=np.array(hs))
    assert fe["dofs"] > 1000                                 # the 3-D finger, not the plane-strain one
    q = sur3.query(hp, r, np.array(hs))
    for k, row in enumerate(picks):
        uy = fe["tip"][k, 1]
        err = {"tip_error": np.max(np.abs(q.tip[k, :2] - fe["tip"][k, :2])) / max(abs(uy), 0.2),
               "stiffness_error": np.max(np.abs(q.stiffness[k] - fe["stiffness"][k])) / np.linalg.norm(fe["stiffness"][k]),
               "centreline_error_h": np.max(np.abs(q.centreline[k] - fe["centreline"][k]))}
        for name, bound in README_HELD_OUT_3D.items():
            assert err[name] <= bound, (hp, r, row["H"], name, err[name])
            assert abs(err[name] - row[name]) <= 2e-4, (hp, r, row["H"], name, err[name], row[name])
        assert uy == pytest.approx(row["tip_uy_fe"], rel=1e-5, abs=1e-6)
    assert math.isfinite(fe["wall_s"])


# the README's smallest width effect on the paper finger's deflection, 3-D vs plane strain (`field_on`: +10 %)
WIDTH_EFFECT_ON_DEFLECTION = 0.10


@pytest.mark.slow
def test_mujoco_grasp_on_the_3d_table_holds_and_its_force_per_width_is_plane_strains(sur2, sur3):
    """The grasp of the 20 mm / 10 g box at 90 kA/m, driven by the 3-D table (force in N from the finite-width
    finger, no width factor) and by the 2-D table (per width × 10 mm): both hold. A held tip's reaction to the
    magnetic couple does not scale with the bending stiffness (clamped–clamped beam under a distributed couple:
    the same end force for any uniform EI), so although the 10 mm finger is 10–24 % more compliant than plane
    strain, its grip force must differ from plane strain's by less than the smallest of those width effects."""
    from gripper_twin.sim.contact import grasp
    from gripper_twin.sim.design import GripperDesign
    from gripper_twin.sim.mjcf import build_scene
    from gripper_twin.sim.simulator import GripperSim

    res = {}
    for dim, sur in ((2, sur2), (3, sur3)):
        d = GripperDesign()
        sim = GripperSim(build_scene(d, sur), sur)
        res[dim] = grasp(sim=sim, H_grip_kA_m=90.0, ramp_s=0.2, hold_s=0.3, log=None)
        assert res[dim].held, (dim, res[dim].slip_m)
    ratio = res[3].grip_force_N / res[2].grip_force_N
    assert abs(ratio - 1.0) < WIDTH_EFFECT_ON_DEFLECTION, ratio
    # the 3-D coupling's joint stiffness is the table's whole-finger value × G h³ (no width), the 2-D one × G h² w
    c3 = GripperSim(build_scene(GripperDesign(), sur3), sur3).coupling
    assert c3.k_scale == pytest.approx(1e6 * 0.005 ** 3, rel=1e-12)


def test_scene_run_with_the_3d_model_file_runs_on_the_3d_table(tmp_path):
    """The paper's gripper scene with the 3-D model file runs on the 3-D table (a different grip force from the
    2-D file's) and holds, its force within the width effect of plane strain's (see the grasp test)."""
    import json

    g = {}
    for name, model in (("2d", MODEL_2D), ("3d", MODEL_3D)):
        out = tmp_path / f"{name}.json"
        assert main(["scene", "run", "--no-rerun", "--model", model, "--json", str(out)]) == 0
        res = json.loads(out.read_text())
        assert res["held"], name
        g[name] = res["grip_force_N"]
    assert g["3d"] != g["2d"] and abs(g["3d"] / g["2d"] - 1.0) < WIDTH_EFFECT_ON_DEFLECTION, g
