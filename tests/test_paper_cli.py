"""`gripper-twin paper`: the reproduction of the paper's Figs. 3–9 (quick mode) and its helpers."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gripper_twin.cli import main
from gripper_twin.errors import ParameterError

FIGURES = ["fig3_loading.png", "fig4_configurations.png", "fig5_stress_phase_strain.png", "fig6_tip_vs_step.png",
           "fig7_deflection_vs_hN.png", "fig8_deflection_vs_H.png", "fig9_convergence.png"]


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    rc = main(["paper", "--quick", "--out", str(out), "--no-progress"])
    return rc, out


def test_quick_run_writes_figures_and_tables(quick_run):
    rc, out = quick_run
    assert rc == 0
    for name in FIGURES + ["paper_table.md", "paper_table.json"]:
        f = out / name
        assert f.is_file() and f.stat().st_size > 0, name
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    md = (out / "paper_table.md").read_text()
    assert "Fig. 7" in md and "Fig. 5" in md and "5.5" in md and "1.6 %" in md


def test_quick_run_json_has_fig7_maxima(quick_run):
    _, out = quick_run
    d = json.loads((out / "paper_table.json").read_text())
    f7 = d["fig7"]
    for tag, paper_max, paper_h in (("in_field", 5.5, 0.088), ("field_off", 4.6, 0.106)):
        m = f7[tag]
        assert m["ok"], m
        assert math.isfinite(m["max"]) and math.isfinite(m["h_N"])
        assert m["paper_max"] == paper_max and m["paper_h_N"] == paper_h
        assert m["bracket"][0] <= m["h_N"] <= m["bracket"][1]
        # the maximum is a maximum: no evaluated or swept point lies above it
        others = [p["tip_uy"] for p in m["points"] if p["tip_uy"] is not None]
        others += [r[tag] for r in f7["sweep"] if r[tag] is not None]
        assert m["max"] >= max(others) - 1e-9
    # Why 15 %: the quick mode's coarse P2 mesh (20 x 6 cells) and 5 steps per stage change the in-field
    # deflection by ~2 % (coarse 5.40 vs 5.51 on the 'fine' mesh at h_N = 0.1; 5 vs 20 steps +0.4 %), and
    # the full model is within ~1 % of the paper's 5.5. 15 % leaves room for discretisation and solver
    # changes but fails on the errors that matter: P1 locking (a fraction of the deflection), a wrong
    # reading of c0 (phase strain off by orders of magnitude), or a lost cooling stage (deflection ~1).
    assert abs(f7["in_field"]["max"] - 5.5) / 5.5 < 0.15
    assert 0.05 < f7["in_field"]["h_N"] < 0.15
    # Fig. 5 by three mesh levels, Fig. 9 norms all finite and positive
    rows = d["fig5"]["by_mesh"]
    assert len(rows) == 3 and all(r["ok"] and 0.0 < r["max_phase_strain_xx"] < 0.1 for r in rows)
    assert all(r["norm_u"] > 0 for r in d["fig9"] if r["ok"])
    assert d["reference_case"]["stages"]["cooled"]["tip_uy"] > d["reference_case"]["stages"]["field_off"]["tip_uy"] > 0


def test_displacement_norm_of_a_translation():
    from gripper_twin.fe import Cantilever, Geometry, Model, SolverSettings
    from gripper_twin.paper import displacement_norm

    cant = Cantilever(Model(geometry=Geometry(length=4.0, h_N=0.2), solver=SolverSettings(mesh="coarse")))
    u = np.zeros(cant.ndof)
    u[0::2], u[1::2] = 0.3, -0.4          # rigid translation of length 0.5 over an area of 4 × 1
    assert displacement_norm(cant, u) == pytest.approx(0.5 * math.sqrt(4.0), rel=1e-12)
    x, y = cant.basis.doflocs
    u[0::2], u[1::2] = 0.0, x             # u_y = x: ∫ x² dA = L³/3 (P2 represents it exactly)
    assert displacement_norm(cant, u) == pytest.approx(math.sqrt(4.0 ** 3 / 3.0), rel=1e-12)


def test_loading_diagram_matches_fig3():
    from gripper_twin.paper import loading_diagram

    k, H, T, bounds = loading_diagram(0.1, 4)
    assert list(k) == list(range(13))
    assert H[0] == 0.0 and H[4] == pytest.approx(0.1) and H[8] == pytest.approx(0.1) and H[12] == 0.0
    assert T[4] == 313.0 and T[8] == pytest.approx(293.0) and T[12] == pytest.approx(293.0)
    assert [b[0] for b in bounds] == ["field_on", "cooled", "field_off"]


def test_config_validation():
    from gripper_twin.paper import make_config

    cfg = make_config(mesh="medium", steps=7, jobs=1)
    assert cfg.mesh == "medium" and cfg.steps == 7 and cfg.fig5_meshes == ("medium", "fine", "xfine")
    assert make_config(mesh="30,3,6").mesh == (30, 3, 6)
    with pytest.raises(ParameterError):
        make_config(mesh="nonsense")
    with pytest.raises(ParameterError):
        make_config(steps=0)


def test_cli_reports_bad_mesh(tmp_path, capsys):
    assert main(["paper", "--quick", "--mesh", "nonsense", "--out", str(tmp_path)]) == 2
    assert "mesh" in capsys.readouterr().err


def test_serial_path_tiny_study(tmp_path):
    """jobs = 1 runs in-process (no worker pool); a tiny study still yields both maxima and all files."""
    from gripper_twin.paper import PaperConfig, reproduce

    cfg = PaperConfig(mesh="coarse", steps=2, fig6_h_N=(0.1,), sweep_h_N=(0.06, 0.1, 0.14), sweep_H=(0.1,),
                      fig5_meshes=("coarse",), fig9_meshes=("coarse",), xatol=0.02, jobs=1, quick=True)
    s = reproduce(cfg, tmp_path, progress=False)
    assert all(s["fig7"][t]["ok"] and 0.06 <= s["fig7"][t]["h_N"] <= 0.14 for t in ("in_field", "field_off"))
    assert sorted(p.name for p in tmp_path.glob("*.png")) == sorted(FIGURES)
    assert json.loads((tmp_path / "paper_table.json").read_text())["config"]["jobs"] == 1
